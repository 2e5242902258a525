"""Node-count-preserving remeshing (issue 11, item 2 "Deep furrows"): cortex.remesh and its use in
the regularised 3D model (mesh.regularisation.remesh)."""

from __future__ import annotations

import numpy as np
import pytest

import cortex
from cortex import config, regularise, remesh
from cortex.fit import Geometry
from cortex.mesh import Mesh, icosphere, triangle_qualities


def hand_made(n_nodes=162):
    """An icosphere with one short edge (near +x: its node b moved 70 % of the way to a, edge ratio
    0.30) and one long edge (near −x: its nodes pushed apart by 45 % of their distance each, ratio
    1.63), projected back on the unit sphere; (mesh, (a, b), (u, v))."""
    m = icosphere(n_nodes)
    p = np.array(m.points)
    e = m.edges
    mid = 0.5 * (p[e[:, 0]] + p[e[:, 1]])
    a, b = e[np.argmax(mid[:, 0])]
    p[b] = p[b] + 0.7 * (p[a] - p[b])
    u, v = e[np.argmin(mid[:, 0])]
    d = p[v] - p[u]
    p[u], p[v] = p[u] - 0.45 * d, p[v] + 0.45 * d
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    return Mesh(p, m.faces), (int(a), int(b)), (int(u), int(v))


def smooth(x):
    return np.exp(x[:, 0]) * np.sin(2.0 * x[:, 1] + x[:, 2])


def test_a_pass_keeps_n_closes_the_mesh_and_improves_the_worst_triangle():
    m, (a, b), (u, v) = hand_made()
    new, w, pairs = remesh.remesh(m, Geometry(m), ratio=1.5, target="local")
    assert pairs == 1  # the short edge collapses, its freed node splits the long edge
    assert (new.n_nodes, new.n_faces) == (m.n_nodes, m.n_faces)  # Mesh() validated: closed, manifold, outward
    assert new.n_nodes - len(new.edges) + new.n_faces == 2  # Euler characteristic of the sphere
    # unfolded: on this convex mesh every face normal points away from the centre
    assert np.einsum("fi,fi->f", new.face_normals, new.points[new.faces].mean(axis=1)).min() > 0.95
    # measured: worst quality 0.4185 (the needles on the short edge) -> 0.6409
    assert triangle_qualities(m.points, m.faces).min() == pytest.approx(0.4185, abs=1e-4)
    assert triangle_qualities(new.points, new.faces).min() == pytest.approx(0.6409, abs=1e-4)
    # the edge (a, b) is gone, and b is the new node in the middle of (u, v), with valence 4
    edges = {tuple(e) for e in new.edges.tolist()}
    assert (min(a, b), max(a, b)) not in edges and (min(u, v), max(u, v)) not in edges
    assert {(min(u, b), max(u, b)), (min(v, b), max(v, b))} <= edges and new.valence[b] == 4
    # the merged node and the new node: the edges' midpoints lifted onto the fitted surface (measured
    # 3.4e-5 and 8.6e-3 from the sphere's points over them; the chords' midpoints lie 0.0009 and 0.033 inside)
    for node, (i, j), tol in ((a, (a, b), 1e-4), (b, (u, v), 0.01)):
        mid = 0.5 * (m.points[i] + m.points[j])
        assert np.linalg.norm(new.points[node] - mid / np.linalg.norm(mid)) < tol
    # every other node stays where it was; the remap has identity rows there
    rest = np.setdiff1d(np.arange(m.n_nodes), [a, b])
    assert np.array_equal(new.points[rest], m.points[rest])
    assert (w[rest] != sp_identity(m.n_nodes)[rest]).nnz == 0


def sp_identity(n):
    import scipy.sparse as sp

    return sp.identity(n, format="csr")


def test_the_remap_is_exact_for_linear_fields_and_third_order_for_smooth_ones():
    errors, sizes = [], []
    for n_nodes in (162, 642, 2562):
        m = hand_made(n_nodes)[0]
        new, w, pairs = remesh.remesh(m, Geometry(m), ratio=1.5, target="local")
        assert pairs == 1
        assert np.allclose(w @ m.points, new.points, rtol=0, atol=1e-15)  # W carries the positions
        c = np.array([0.3, -0.2, 0.7])
        assert np.abs(w @ (m.points @ c + 1.0) - (new.points @ c + 1.0)).max() < 1e-14
        assert np.allclose(w.sum(axis=1), 1.0, rtol=0, atol=1e-13)
        errors.append(np.abs(w @ smooth(m.points) - smooth(new.points)).max())
        sizes.append(m.mean_edge_length)
    # measured 2.0e-2, 2.7e-3, 3.4e-4: order log(e1/e2)/log(h1/h2) = 2.9, 3.0 (the quadratic fit)
    order = np.log(np.array(errors[:-1]) / errors[1:]) / np.log(np.array(sizes[:-1]) / sizes[1:])
    assert order.min() > 2.7 and errors[-1] < 5e-4


def test_nothing_to_do_on_an_icosphere_and_the_guards():
    m = icosphere(642)
    assert remesh.remesh(m, Geometry(m), ratio=1.5, target="local")[1] is None
    assert remesh.remesh(m, Geometry(m), ratio=1.5, target="curvature")[1] is None
    with pytest.raises(ValueError, match="remesh_ratio"):
        remesh.remesh(m, Geometry(m), ratio=1.0)
    with pytest.raises(ValueError, match="remesh_target"):
        remesh.remesh(m, Geometry(m), ratio=1.5, target="median")
    # the valence guard: with max_valence 6 the long edge's opposite nodes (valence 6) cannot gain one
    h = hand_made()[0]
    assert remesh.remesh(h, Geometry(h), ratio=1.5, target="local", max_valence=6)[2] == 0
    # the pairing: no split without a collapse (only the long edge is off)
    only_long = Mesh(np.where(np.arange(162)[:, None] == hand_made()[1][1], icosphere(162).points, h.points), h.faces)
    assert remesh.remesh(only_long, Geometry(only_long), ratio=1.5, target="local")[2] == 0


def test_curvature_target_grades_the_edges_with_the_node_count():
    """On a prolate ellipsoid (1, 1, 2.5): κ₁ = κ₂ = 2.5 at the poles, κ = 1 and 1/6.25 at the equator,
    so m = 1 + ½|C|² is 7.25 and 1.51, and L_pole/L_equator = (1.51/7.25)^½ = 0.457; the lattice of
    the targets has N nodes."""
    m0 = icosphere(2562)
    m = Mesh(m0.points * np.array([1.0, 1.0, 2.5]), m0.faces)
    length = remesh.curvature_lengths(m, Geometry(m))
    assert np.sum(m.node_areas / (0.5 * np.sqrt(3.0) * length**2)) == pytest.approx(2562, rel=1e-12)
    pole, equator = np.argmax(m.points[:, 2]), np.argmin(np.abs(m.points[:, 2]))
    assert length[pole] / length[equator] == pytest.approx(np.sqrt((1 + 0.5 * (1 + 0.16**2)) / 7.25), rel=0.03)


def test_config_keys():
    props = config.schema()["properties"]["mesh"]["properties"]["regularisation"]["properties"]
    assert props["remesh"]["default"] is False and props["remesh_ratio"]["default"] == 1.5
    assert tuple(props["remesh_target"]["enum"]) == remesh.TARGETS and props["remesh_target"]["default"] == "curvature"
    reg = config.resolve({})["mesh"]["regularisation"]
    assert (reg["remesh"], reg["remesh_ratio"], reg["remesh_target"]) == (False, 1.5, "curvature")
    with pytest.raises(config.ConfigError, match="remesh_ratio"):
        config.resolve({"mesh": {"regularisation": {"method": "isotropic", "remesh": True, "remesh_ratio": 1.0}}})
    with pytest.raises(config.ConfigError, match="remesh_target"):
        config.resolve({"mesh": {"regularisation": {"method": "isotropic", "remesh_target": "median"}}})
    with pytest.raises(ValueError, match="mesh.regularisation.remesh"):
        regularise.Regulariser(icosphere(42), "none", remesh=True, remesh_ratio=1.5)
    with pytest.raises(ValueError, match="remesh_ratio"):
        regularise.Regulariser(icosphere(42), "isotropic", remesh=True, remesh_ratio=None)


# ---------------------------------------------------------------------------------- runs
def hand_made_file(folder):
    import pyvista as pv

    path = folder / "hand.ply"
    m = hand_made()[0]
    pv.PolyData.from_regular_faces(m.points, m.faces).save(path)
    return path


def remesh_run_config(folder, **time):
    return config.resolve({"mesh": {"file": str(hand_made_file(folder)),
                                    "regularisation": {"method": "isotropic", "flips": True, "remesh": True,
                                                       "remesh_target": "local", "every": 2}},
                           "time": {"integrator": "bdf2", "dt": 0.02, "t_end": 0.3, "save_every": 4, **time},
                           "output": {"checkpoint_every": 5}})


@pytest.mark.parametrize("flow", [0.0, 0.3])
def test_resumed_run_after_a_remesh_repeats_the_uninterrupted_one(tmp_path, flow):
    """Bitwise, also with mesh.regularisation.tangential_flow (the drift carried by the remesh's
    remap, faded against the initial mesh's spacing: no state to checkpoint)."""
    from conftest import deterministic, interrupted_and_resumed

    from cortex.trajectory import faces_at

    resolved = remesh_run_config(tmp_path)
    resolved["mesh"]["regularisation"]["tangential_flow"] = flow
    full, resumed = interrupted_and_resumed(resolved, tmp_path, 12)
    assert full.attrs["status"] == "completed" and resumed.attrs["resumed_from_step"] == 10
    assert float(full.attrs["mesh_regularisation_tangential_flow"]) == flow
    assert "face_nodes_t" in full and not np.array_equal(faces_at(full, 1), faces_at(full, 0))  # remeshed at step 2
    assert deterministic(resumed).drop_attrs().identical(deterministic(full).drop_attrs())
    if flow:  # the flow moved the nodes
        plain = cortex.simulate(remesh_run_config(tmp_path))
        assert not np.array_equal(plain.position.values[-1], full.position.values[-1])


def test_remesh_that_never_fires_changes_nothing():
    """On an icosphere furrow that no edge reaches the ratio the run with remesh on is the run with
    it off, bitwise (and with it off the code path is the previous one: the remap is not touched)."""
    import cortex

    def furrow(on):
        return cortex.simulate({"scene": "furrow", "mesh": {"n_nodes": 162, "regularisation": {
            "method": "isotropic", "remesh": on, "remesh_target": "curvature"}},
            "time": {"integrator": "bdf2", "dt": 0.05, "t_end": 0.5}})

    off, on = furrow(False), furrow(True)
    assert "face_nodes_t" not in on
    for name in ("furrow_radius", "volume", "position", "zeta"):
        assert np.array_equal(on[name].values, off[name].values), name


def test_depth_table_names_the_remeshed_runs():
    from test_regularise import fake_run

    from cortex.depth import reachable_depth

    plain = fake_run("none", [1.0, 0.9, 0.8, 0.7], [3, 2, 1, 0.9])
    local = fake_run("isotropic", [1.0, 0.9, 0.8 * 1.01, 0.7], [3, 2, 1, 0.9])
    graded = fake_run("isotropic", [1.0, 0.9 * 1.002, 0.8, 0.7], [3, 2, 1, 0.9])
    for ds in (local, graded):
        ds.attrs.update(mesh_regularisation_flips=np.int64(1), mesh_regularisation_remesh=np.int64(1),
                        mesh_regularisation_remesh_target="local")
    graded.attrs["mesh_regularisation_remesh_target"] = "curvature"
    table = reachable_depth([plain, local, graded])
    assert table.regularisation.values.tolist() == ["none", "isotropic-flips-remesh", "isotropic-flips-remesh-curvature"]
    assert table.curve_difference.values[1:] == pytest.approx([0.01, 0.002], rel=1e-9)
