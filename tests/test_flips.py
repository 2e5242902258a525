"""Edge flips (issue 11, item 2 "Deep furrows"): cortex.flips and their use in the regularised 3D model."""

from __future__ import annotations

import numpy as np
import pytest

from cortex import config, flips, regularise
from cortex.mesh import Mesh, icosphere


def pyramid(min_height: float = 0.3):
    """A closed mesh: the planar quadrilateral a, d, b, c (diagonal a–b, long: the angles at c and d
    are 2·atan(1/0.3) = 146.4° each) on top of a pyramid with apex e below."""
    a, b, c, d, e = range(5)
    points = np.array([[-1.0, 0, 0], [1.0, 0, 0], [0, min_height, 0], [0, -min_height, 0], [0, 0, -1.0]])
    faces = np.array([[a, b, c], [b, a, d], [c, b, e], [a, c, e], [d, a, e], [b, d, e]])
    return points, faces


def stretched_sphere(n_nodes=642, seed=0):
    """An icosphere stretched 3× along z with a tangential-and-normal jitter of 0.2 h: far from Delaunay."""
    m = icosphere(n_nodes)
    rng = np.random.default_rng(seed)
    p = m.points * np.array([1.0, 1.0, 3.0]) + rng.normal(scale=0.2 * m.mean_edge_length, size=m.points.shape)
    return Mesh(p, m.faces)


def delaunay_violations(points, faces):
    a, b, c, d, _, _ = flips.edge_quads(faces, len(points))
    p = np.asarray(points)
    return int(np.sum(flips._angle(p[c], p[a], p[b]) + flips._angle(p[d], p[b], p[a]) > np.pi + flips.DELAUNAY_TOL))


def test_flip_of_a_quad_gives_the_other_diagonal():
    points, faces = pyramid()
    Mesh(points, faces)  # a valid closed outward mesh
    new, count = flips.flip_edges(points, faces, rounds=1, min_valence=3)
    assert count == 1
    # (a, b, c), (b, a, d) -> (a, d, c), (b, c, d): the short diagonal c–d, both still counter-clockwise (+z)
    assert new[:2].tolist() == [[0, 3, 2], [1, 2, 3]] and np.array_equal(new[2:], faces[2:])
    normals = Mesh(points, new).face_normals[:2]
    assert np.allclose(normals, [[0, 0, 1], [0, 0, 1]])
    # the valence guard: a and b have valence 4, a flip would leave them 3
    assert flips.flip_edges(points, faces, min_valence=4)[1] == 0
    with pytest.raises(ValueError, match="min_valence"):
        flips.flip_edges(points, faces, min_valence=2)


def test_no_flip_creates_a_duplicate_edge():
    """A pillow: the same quadrilateral on top (diagonal a–b) and below (diagonal c–d); flipping the
    top's a–b would duplicate the bottom's c–d."""
    a, b, c, d = range(4)
    points = np.array([[-1.0, 0, 0.1], [1.0, 0, 0.1], [0, 0.3, 0], [0, -0.3, 0]])
    faces = np.array([[a, b, c], [b, a, d], [c, d, b], [d, c, a]])
    new, count = flips.flip_edges(points, faces, min_valence=3)
    assert count == 0 and np.array_equal(new, faces)


@pytest.mark.parametrize("n_nodes", [162, 642, 2562])
def test_an_icosphere_is_delaunay_already(n_nodes):
    m = icosphere(n_nodes)
    assert delaunay_violations(m.points, m.faces) == 0
    new, count = flips.flip_edges(m.points, m.faces)
    assert count == 0 and np.array_equal(new, m.faces)


def test_flips_keep_the_counts_the_topology_and_the_orientation():
    m = stretched_sphere()
    before = delaunay_violations(m.points, m.faces)
    new, count = flips.flip_edges(m.points, m.faces, rounds=50)
    flipped = Mesh(m.points, new)  # validates: closed, manifold, one component, consistently outward
    assert before > 100 and count >= before // 2
    assert (flipped.n_nodes, flipped.n_faces) == (m.n_nodes, m.n_faces)
    assert flipped.n_nodes - len(flipped.edges) + flipped.n_faces == 2  # Euler characteristic of the sphere
    assert np.isclose(flipped.volume, m.volume, rtol=2e-2)  # outward, the same shape
    assert flipped.valence.min() >= 4
    # no fold: every new face normal agrees with the vertex normals of its nodes
    agree = np.einsum("fi,fi->f", flipped.face_normals, m.vertex_normals[new].sum(axis=1))
    assert agree.min() > 0
    # better triangles; the Delaunay violations left are the ones the guards refuse
    assert flipped.face_angles.min() > m.face_angles.min()
    assert delaunay_violations(m.points, new) < before // 10
    assert flips.flip_edges(m.points, new)[1] == 0  # converged: a second pass changes nothing


def test_an_independent_set_has_disjoint_nodes():
    m = stretched_sphere(seed=1)
    quads, excess = flips.flip_candidates(m.points, m.faces)
    take = flips._independent(quads, excess, m.n_nodes)
    nodes = np.stack(quads[:4], axis=1)[take].ravel()
    assert take.size > 10 and len(np.unique(nodes)) == nodes.size
    # the candidate of the largest excess is always taken
    assert int(np.argmax(excess)) in take


def test_regulariser_weights_after_flips():
    """Unchanged 1-rings keep the reference weights, changed ones take 1/valence."""
    m = stretched_sphere()
    r = regularise.Regulariser(m, "laplacian", flips=True)
    ring, weights = r.weights_of(m)
    assert weights is r.weights
    flipped = r.flip(m)
    assert flipped is not m and flipped.topology_cache is not m.topology_cache
    assert np.array_equal(flipped.points, m.points)
    ring2, w2 = r.weights_of(flipped)
    assert np.allclose(w2.sum(axis=1), 1.0)
    old = [tuple(m.one_ring(i)) for i in range(m.n_nodes)]
    same = np.array([tuple(flipped.one_ring(i)) == old[i] for i in range(m.n_nodes)])
    assert 0 < same.sum() < m.n_nodes
    k = r.weights.shape[1]
    assert np.allclose(w2[same][:, :k], r.weights[same][:, : w2.shape[1]])
    changed = ~same
    expected = flipped.padded_rings(order=1)[1][changed] / flipped.valence[changed, None]
    assert np.allclose(w2[changed], expected)
    # the sweep keeps the volume from before the flips
    points, _ = r.step(flipped, volume=m.volume)
    from cortex.implicit import polyhedron_volume

    assert np.isclose(polyhedron_volume(points, flipped.faces), m.volume, rtol=1e-10)
    # nothing to flip on the reference icosphere: the mesh itself comes back
    ico = icosphere(162)
    assert regularise.Regulariser(ico, "isotropic", flips=True).flip(ico) is ico


def test_flips_config_key():
    node = config.schema()["properties"]["mesh"]["properties"]["regularisation"]["properties"]["flips"]
    assert node["default"] is False and node["type"] == "boolean"
    assert config.resolve({})["mesh"]["regularisation"]["flips"] is False
    with pytest.raises(config.ConfigError, match="flips"):
        config.resolve({"mesh": {"regularisation": {"method": "isotropic", "flips": "yes"}}})
    with pytest.raises(ValueError, match="mesh.regularisation.flips"):
        regularise.Regulariser(icosphere(42), "none", flips=True)


# ---------------------------------------------------------------------------------- runs
def jittered_mesh_file(folder, n_nodes=162, seed=1):
    """A sphere mesh off Delaunay (an icosphere with a tangential jitter of 0.2 h: 18 non-Delaunay edges at seed 1), as a .ply file."""
    import pyvista as pv

    from test_regularise import jittered_sphere

    m = jittered_sphere(n_nodes, amplitude=0.2, seed=seed)[1]
    assert delaunay_violations(m.points, m.faces) > 5
    path = folder / "jittered.ply"
    pv.PolyData.from_regular_faces(m.points, m.faces).save(path)
    return path


def flipped_run_config(folder, **time):
    return config.resolve({"mesh": {"file": str(jittered_mesh_file(folder)),
                                    "regularisation": {"method": "isotropic", "flips": True, "every": 2}},
                           "time": {"integrator": "bdf2", "dt": 0.02, "t_end": 0.3, "save_every": 4, **time},
                           "output": {"checkpoint_every": 5}})


def test_resumed_run_with_flips_repeats_the_uninterrupted_one(tmp_path):
    from conftest import deterministic, interrupted_and_resumed

    resolved = flipped_run_config(tmp_path)
    full, resumed = interrupted_and_resumed(resolved, tmp_path, 12)
    assert full.attrs["status"] == "completed" and resumed.attrs["resumed_from_step"] == 10
    assert "face_nodes_t" in full  # edges flipped
    assert deterministic(resumed).drop_attrs().identical(deterministic(full).drop_attrs())


def test_trajectory_with_flips_round_trips_through_faces_at(tmp_path):
    import xarray as xr

    from cortex import trajectory
    from cortex.dynamics import SurfaceModel
    from cortex.simulation import run

    resolved = flipped_run_config(tmp_path, t_end=0.12)
    ds = run(resolved, output=tmp_path / "run.nc")
    back = xr.load_dataset(tmp_path / "run.nc")
    assert back["face_nodes_t"].dims == ("frame", "face", "three")
    assert back["mesh"].attrs["face_node_connectivity_per_frame"] == "face_nodes_t"
    initial = SurfaceModel(resolved).mesh0
    assert np.array_equal(trajectory.faces_at(back, 0), initial.faces)
    last = trajectory.faces_at(back, -1)
    assert not np.array_equal(last, initial.faces)
    mesh = trajectory.mesh_at(back)  # a valid closed mesh with the last frame's faces
    assert np.array_equal(mesh.faces, last) and mesh.n_faces == initial.n_faces
    assert np.allclose(mesh.volume, ds["volume"].values[-1], rtol=1e-12)
    # a run whose connectivity never changes has no per-frame faces
    plain = run(config.resolve({"mesh": {"n_nodes": 162, "regularisation": {"method": "isotropic", "flips": True}},
                                "time": {"integrator": "bdf2", "dt": 0.02, "t_end": 0.04}}))
    assert "face_nodes_t" not in plain
    assert np.array_equal(trajectory.faces_at(plain, 0), icosphere(162).faces)


@pytest.mark.slow
def test_flipped_furrow_matches_the_unflipped_one_early():
    """642 nodes, bdf2, Δt = 1/40, isotropic sweeps with and without flips: the first flips come at
    t ≈ 0.6–0.75 (8 faces), 32 faces by t = 1.5; the furrow-radius curves then part slowly
    (measured: 0.17 % by t = 1, 0.68 % by 1.5, 1.23 % by 3; the flipped furrow is the slower)."""
    import cortex
    from cortex.trajectory import faces_at

    def furrow(flip):
        return cortex.simulate({"scene": "furrow", "mesh": {"n_nodes": 642, "regularisation": {"method": "isotropic", "flips": flip}},
                                "time": {"integrator": "bdf2", "dt": 0.025, "t_end": 3.0, "save_every": 10}})

    plain, flipped = furrow(False), furrow(True)
    assert plain.attrs["status"] == flipped.attrs["status"] == "completed"
    changed = [int((faces_at(flipped, i) != flipped.face_nodes.values).any(axis=1).sum()) for i in range(flipped.sizes["frame"])]
    early = flipped.frame_time.values <= 1.0 + 1e-9
    assert max(np.array(changed)[early]) > 0  # edges flipped within the compared time
    ratio = flipped.furrow_radius.values / plain.furrow_radius.values - 1.0
    t = plain.time.values
    assert np.abs(ratio[t <= 1.0 + 1e-9]).max() < 2.5e-3
    assert np.abs(ratio).max() < 1.5e-2
    assert np.abs(flipped.volume_drift.values).max() < 1e-4  # the sweeps keep the volume from before the flips


def test_depth_table_names_the_flipped_runs():
    from test_regularise import fake_run

    from cortex.depth import reachable_depth

    plain = fake_run("none", [1.0, 0.9, 0.8, 0.7], [3, 2, 1, 0.9])
    smooth = fake_run("isotropic", [1.0, 0.9, 0.8 * 1.01, 0.7], [3, 2, 1, 0.9])
    flipped = fake_run("isotropic", [1.0, 0.9 * 1.002, 0.8, 0.7], [3, 2, 1, 0.9])
    flipped.attrs["mesh_regularisation_flips"] = np.int64(1)  # a bool attribute as a NetCDF file holds it
    table = reachable_depth([plain, smooth, flipped])
    assert table.regularisation.values.tolist() == ["none", "isotropic", "isotropic-flips"]
    assert table.curve_difference.values[1:] == pytest.approx([0.01, 0.002], rel=1e-9)  # each against the none run


def test_export_vtk_writes_each_frame_with_its_faces(tmp_path):
    import pyvista as pv

    from cortex.export import export_vtk
    from cortex.simulation import run
    from cortex.trajectory import faces_at

    ds = run(flipped_run_config(tmp_path, t_end=0.12))
    assert "face_nodes_t" in ds
    export_vtk(ds, tmp_path / "vtk", stem="run")
    for k in (0, ds.sizes["frame"] - 1):
        poly = pv.read(tmp_path / "vtk" / f"run_{k:05d}.vtp")
        assert np.array_equal(np.asarray(poly.regular_faces), faces_at(ds, k))
