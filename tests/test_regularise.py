"""Tangential mesh regularisation (issue 11, item 2): cortex.regularise and its use in the 3D model."""

from __future__ import annotations

import functools
import re

import numpy as np
import pytest

import cortex
from cortex import config, regularise
from cortex.fit import Geometry
from cortex.integrators import remap_history
from cortex.mesh import Mesh, icosphere


def jittered_sphere(n_nodes: int, amplitude: float = 0.15, seed: int = 0):
    """(icosphere, the same nodes moved tangentially by N(0, amplitude·h) and put back on the unit sphere)."""
    m = icosphere(n_nodes)
    normal = Geometry(m).normal
    jitter = np.random.default_rng(seed).normal(size=m.points.shape) * amplitude * m.mean_edge_length
    jitter -= np.einsum("ni,ni->n", jitter, normal)[:, None] * normal
    x = m.points + jitter
    return m, Mesh(x / np.linalg.norm(x, axis=1, keepdims=True), m.faces)


def smooth(p):
    return np.exp(p[:, 2]) * np.cos(2.0 * p[:, 0])


def test_schema_enum_is_the_implemented_methods():
    node = config.schema()["properties"]["mesh"]["properties"]["regularisation"]["properties"]["method"]
    assert tuple(node["enum"]) == regularise.METHODS
    with pytest.raises(ValueError, match="mesh.regularisation.method"):
        regularise.Regulariser(icosphere(42), "spring")
    with pytest.raises(ValueError, match="mesh.regularisation.strength"):
        regularise.Regulariser(icosphere(42), "umbrella", strength=1.5)
    with pytest.raises(config.ConfigError, match="strength"):
        config.resolve({"mesh": {"regularisation": {"method": "laplacian", "strength": 0}}})


def test_reference_weights_reproduce_the_initial_mesh():
    m = icosphere(642)
    ring, w = regularise.reference_weights(m)
    assert np.allclose(w.sum(axis=1), 1.0, atol=1e-12)
    # the node is the weighted mean of its ring in its tangent plane: the icosphere does not move
    points, remap = regularise.Regulariser(m, "laplacian").step(m)
    assert np.abs(points - m.points).max() < 1e-12
    # the plain umbrella moves the icosphere's nodes (its edges differ by ±9 %)
    moved, _ = regularise.Regulariser(m, "umbrella").step(m)
    assert np.abs(moved - m.points).max() > 0.01 * m.mean_edge_length


@pytest.mark.parametrize("method", ["laplacian", "isotropic"])
def test_jittered_sphere_is_restored_on_the_sphere(method):
    m, distorted = jittered_sphere(642)
    reg = regularise.Regulariser(m, method, strength=0.5)
    q0 = regularise.triangle_qualities(distorted.points, m.faces).min()
    mesh, field = distorted, smooth(distorted.points)
    for _ in range(5):
        points, remap = reg.step(mesh)
        field = remap @ field
        mesh = mesh.moved(points)
    q = regularise.triangle_qualities(mesh.points, m.faces).min()
    assert q0 < 0.45 and q > 0.83  # measured 0.385 -> 0.95 (laplacian), 0.86 (isotropic)
    # the nodes stay on a sphere to the accuracy of the local fits (measured spread 4.3e-5 at h = 0.15
    # for laplacian;
    # the volume-keeping offset shrinks it uniformly, by the volume the better triangles gain)
    radius = np.linalg.norm(mesh.points, axis=1)
    assert np.ptp(radius) < 2e-4 and abs(radius.mean() - 1.0) < 2e-3
    assert mesh.volume == pytest.approx(distorted.volume, rel=1e-12)
    # the carried field is the smooth field at the new points (measured 6.0e-3, field size 2.7)
    assert np.abs(field - smooth(mesh.points / np.linalg.norm(mesh.points, axis=1, keepdims=True))).max() < 1.5e-2


def test_remap_of_a_smooth_field_converges_at_second_order_or_better():
    errors, heights = [], []
    for n in (642, 2562):
        m, distorted = jittered_sphere(n)
        points, remap = regularise.Regulariser(m, "laplacian", strength=1.0).step(distorted)
        unit = points / np.linalg.norm(points, axis=1, keepdims=True)
        errors.append(np.abs(remap @ smooth(distorted.points) - smooth(unit)).max())
        heights.append(np.ptp(np.linalg.norm(points, axis=1)))
    # h halves: an O(h²) remap error falls 4-fold (measured 6.9e-3 -> 1.2e-3: 5.9-fold), the
    # spread of the radii O(h³) at least
    assert errors[0] / errors[1] > 3.5
    assert heights[0] / heights[1] > 7.0


def test_remap_history_carries_positions_and_the_previous_flow():
    from types import SimpleNamespace

    m = icosphere(162)
    geo = Geometry(m)
    remap = regularise.interpolation_matrix(geo, np.zeros((m.n_nodes, 2)))  # the identity move
    velocity = np.random.default_rng(1).normal(size=m.points.shape)
    history = {"last": {"points": 0.9 * m.points, "step": 3, "dt": 0.1},
               "previous": SimpleNamespace(velocity=velocity, moment=np.ones(m.n_nodes), geometry=geo)}
    remap_history(history, remap)
    assert np.allclose(history["last"]["points"], 0.9 * m.points) and history["last"]["step"] == 3
    prev = history["previous"]
    assert np.allclose(prev.velocity, velocity) and np.allclose(prev.geometry.normal, geo.normal)
    assert np.allclose(prev.normal_velocity, np.einsum("ni,ni->n", velocity, geo.normal))


@functools.lru_cache(maxsize=None)
def furrow(method: str, integrator: str = "bdf2", n_nodes: int = 642, dt: float = 0.05, t_end: float = 0.5):
    return cortex.simulate({"scene": "furrow", "mesh": {"n_nodes": n_nodes, "regularisation": {"method": method}},
                            "time": {"integrator": integrator, "dt": dt, "t_end": t_end, "save_every": 5}})


@pytest.mark.parametrize("integrator, dt, method", [("bdf2", 0.05, "laplacian"), ("bdf2", 0.05, "isotropic"),
                                                    ("linearly-implicit", 0.05, "laplacian"),
                                                    ("explicit-euler", 2e-3, "isotropic")])
def test_regularised_furrow_matches_the_unregularised_one(integrator, dt, method):
    t_end = 0.5 if integrator != "explicit-euler" else 0.2
    plain, smoothed = furrow("none", integrator, dt=dt, t_end=t_end), furrow(method, integrator, dt=dt, t_end=t_end)
    assert plain.attrs["status"] == smoothed.attrs["status"] == "completed"
    ratio = smoothed.furrow_radius.values / plain.furrow_radius.values
    # measured at 642 nodes: 0.16–0.25 % (t = 0.5 implicit, 0.2 explicit; the meshes differ, so do their discretisation errors)
    assert np.abs(ratio - 1.0).max() < 5e-3
    # the sweeps keep the volume: the implicit steps' volume rows hold it, explicit Euler drifts as without
    drift = np.abs(smoothed.volume_drift.values).max()
    assert drift < 1e-4 if integrator != "explicit-euler" else drift < 2 * np.abs(plain.volume_drift.values).max()
    # the nodes did slide: the worst triangle is better shaped
    assert smoothed.triangle_quality.values[-1] > plain.triangle_quality.values[-1]
    # ζ stays the scene's pattern of the material points: its range is kept
    zeta = smoothed.zeta.values[-1]
    assert zeta.max() <= 10.0 + 1e-12 and zeta.min() >= 1.0 - 1e-12


def test_resumed_regularised_bdf2_run_repeats_the_uninterrupted_one(tmp_path):
    from conftest import deterministic, interrupted_and_resumed

    resolved = config.resolve({"mesh": {"n_nodes": 162, "regularisation": {"method": "laplacian", "every": 2}},
                               "time": {"integrator": "bdf2", "dt": 0.02, "t_end": 0.3, "save_every": 4},
                               "output": {"checkpoint_every": 5}})
    full, resumed = interrupted_and_resumed(resolved, tmp_path, 12)
    assert resumed.attrs["resumed_from_step"] == 10
    assert deterministic(resumed).drop_attrs().identical(deterministic(full).drop_attrs())


def fake_run(reg, radius, speed, status="completed", reason="t_end", n_nodes=642, fit_degree=2, fit_rings=1):
    import xarray as xr

    t = np.arange(len(radius)) * 0.1
    ones = np.ones(len(t))
    return xr.Dataset({"furrow_radius": ("time", np.asarray(radius, float)), "max_normal_speed": ("time", np.asarray(speed, float)),
                       "triangle_quality": ("time", 0.5 * ones), "fit_condition": ("time", 10 * ones),
                       "volume_drift": ("time", 1e-6 * ones)}, coords={"time": t},
                      attrs=dict(n_nodes=n_nodes, integrator="bdf2", time_dt=0.1, mesh_regularisation_method=reg,
                                 status=status, status_reason=reason, solver_fit_degree=fit_degree,
                                 solver_fit_rings=fit_rings, solver_method="collocation"))


def test_reachable_depth_table_compares_before_a_growing_mode():
    from cortex.depth import reachable_depth

    plain = fake_run("none", [1.0, 0.9, 0.8, 0.7, 0.5, 0.2], [3, 2, 1, 1.1, 2, 9], "unstable", "grid_mode")
    smooth = fake_run("laplacian", [1.0, 0.9, 0.8 * 1.004, 0.7 * 1.002, 0.6, 0.5, 0.4, 0.3], [3, 2, 1, 0.9, 0.8, 0.7, 0.6, 0.5])
    table = reachable_depth([plain, smooth])
    assert list(table.reason.values) == ["grid_mode", "t_end"]
    assert table.furrow_radius.values.tolist() == [0.2, 0.3]
    assert table.end_time.values[1] == pytest.approx(0.7)
    # the unregularised run's speed grows 25 % over its minimum at t = 0.4: compared up to there
    assert table.growth_time.values[0] == pytest.approx(0.4) and np.isnan(table.growth_time.values[1])
    assert table.compared_until.values[1] == pytest.approx(0.4)
    assert table.curve_difference.values[1] == pytest.approx(0.004, rel=1e-9)  # before t = 0.4 (0.6 against 0.5 at 0.4)
    assert np.isnan(table.curve_difference.values[0])
    assert table.agrees_until.values[1] == pytest.approx(0.3)  # 0.4 % at t = 0.2, 0.29 % at 0.3


def test_reachable_depth_pairs_a_regularised_run_with_the_unregularised_run_of_its_own_fit():
    from cortex.depth import reachable_depth

    quadratic = fake_run("none", [1.0, 0.9, 0.8, 0.7], [3, 2, 1, 0.9])
    quartic = fake_run("none", [1.0, 0.8, 0.6, 0.4], [3, 2, 1, 0.9], fit_degree=4, fit_rings=2)
    regularised = fake_run("isotropic", [1.0, 0.8, 0.6 * 1.002, 0.4], [3, 2, 1, 0.9], fit_degree=4, fit_rings=2)
    table = reachable_depth([quadratic, quartic, regularised])
    assert table.fit.values.tolist() == ["quadratic 1-ring collocation", "quartic 2-ring collocation",
                                         "quartic 2-ring collocation"]
    # against the quartic partner (0.2 %), not the quadratic one (25 % at t = 0.3)
    assert table.curve_difference.values[2] == pytest.approx(0.002, rel=1e-9)


def test_depth_table_waist_finds_a_neck_that_slid_off_the_centroid_plane():
    """The depth table's waist (cortex.dynamics.waist of the last saved frame): a neck at z = 0.2
    (exact minimum r = 0.4894 at z = 0.2099) is found there, below the furrow radius through the
    centroid's plane; the mirror-symmetric neck has no offset and equals the furrow radius."""
    import xarray as xr

    from cortex.depth import _last_waist
    from cortex.dynamics import furrow_radius
    from cortex.mesh import Mesh, icosphere

    sphere = icosphere(2562)
    for centre, radius, height in ((0.2, 0.4894, 0.2099), (0.0, 0.5, 0.0)):
        p = sphere.points.copy()
        p[:, :2] *= (1 - 0.5 * np.exp(-((p[:, 2] - centre) / 0.3) ** 2))[:, None]
        mesh = Mesh(p, sphere.faces)
        ds = xr.Dataset({"position": (("frame", "node", "xyz"), p[None]), "face_nodes": (("face", "three"), sphere.faces)},
                        attrs={"active_axis": np.array([0.0, 0.0, 1.0]), "active_tilt": 0.0})
        found = _last_waist(ds)
        assert found["waist_radius"] == pytest.approx(radius, abs=5e-3)
        assert mesh.centroid[2] + found["waist_offset"] == pytest.approx(height, abs=0.015)
        if centre == 0.0:
            assert found["waist_radius"] == pytest.approx(furrow_radius(mesh, [0, 0, 1]), rel=1e-6)
        else:
            assert found["waist_radius"] < furrow_radius(mesh, [0, 0, 1]) - 0.2


@pytest.mark.parametrize("label", ["none", "umbrella", "isotropic-flips", "laplacian-remesh",
                                   "umbrella-flips-remesh-curvature", "umbrella-flips-flow0.2", "isotropic-flow1"])
def test_depth_labels_and_their_settings_are_inverse(label):
    """The depth study's regularisation names (config depth.regularisations, the table's column) and
    the mesh.regularisation keys the pipeline sets for them: the table names a run with exactly the
    label that made it."""
    from cortex.depth import _regularisation, regularisation_settings

    settings = regularisation_settings(label)
    attrs = {f"mesh_regularisation_{k}": (int(v) if isinstance(v, bool) else v) for k, v in settings.items()}
    assert regularisation_settings(label) == settings
    import xarray as xr

    assert _regularisation(xr.Dataset(attrs=attrs)) == label
    run = config.resolve({"mesh": {"regularisation": settings}})
    assert all(run["mesh"]["regularisation"][k] == v for k, v in settings.items())


def test_tangential_flow_moves_the_nodes_with_that_fraction_of_the_flow(tmp_path):
    """mesh.regularisation.tangential_flow = α: the sweep adds α Δt v_t to every node's move (v_t the
    tangential part of the step's flow).  On a sphere the furrow's first flow is normal (|v_t| ≤ 5e-4
    on 642 nodes), so on a prolate ellipsoid (|v_t| up to 0.41): the laplacian sweep leaves the
    initial mesh where it is, and one explicit step with and without α differs by α Δt v_t in the
    tangent planes (measured to 9.8e-5 of it: the landing on the fit), plus a normal offset that
    keeps the volume (1.0e-2 of it)."""
    import pyvista as pv

    from cortex.fit import Geometry
    from cortex.mesh import ellipsoid

    m = ellipsoid(642, axes=(1.0, 1.0, 1.3))
    pv.PolyData(m.points, np.hstack([np.full((len(m.faces), 1), 3), m.faces]).ravel()).save(tmp_path / "e.vtp")

    def run(**reg):
        return cortex.simulate({"scene": "furrow", "mesh": {"file": str(tmp_path / "e.vtp"), "n_nodes": None,
                                                             "regularisation": {"method": "laplacian", **reg}},
                                "time": {"integrator": "explicit-euler", "dt": 1e-3, "t_end": 1e-3, "save_every": 1}})

    alpha, dt = 0.5, 1e-3
    moved, plain = run(tangential_flow=alpha), run()
    normal = Geometry(Mesh(moved.position.values[0], moved.face_nodes.values)).normal
    v = moved.velocity.values[0]
    vt = v - np.einsum("ni,ni->n", v, normal)[:, None] * normal
    d = moved.position.values[1] - plain.position.values[1]
    d_t = d - np.einsum("ni,ni->n", d, normal)[:, None] * normal
    scale = np.abs(alpha * dt * vt).max()
    assert scale > 1e-4
    assert np.abs(d_t - alpha * dt * vt).max() < 3e-4 * scale
    assert np.abs(np.einsum("ni,ni->n", d, normal)).max() < 2e-2 * scale
    assert float(moved.attrs["mesh_regularisation_tangential_flow"]) == alpha


@pytest.mark.parametrize("reg, message", [
    ({"tangential_flow": 0.2}, "mesh.regularisation.tangential_flow: 0.2 needs a mesh.regularisation.method other than none"),
    ({"method": "umbrella", "tangential_flow": 1.5}, "mesh.regularisation.tangential_flow"),
])
def test_tangential_flow_refuses_bad_settings_by_name(reg, message):
    with pytest.raises((ValueError, config.ConfigError), match=re.escape(message)):
        cortex.simulate({"scene": "furrow", "mesh": {"n_nodes": 162, "regularisation": reg},
                         "time": {"dt": 1e-3, "t_end": 1e-3}})


@pytest.mark.slow
def test_the_regularised_2562_node_furrow_reaches_a_tenth_of_the_radius():
    """Issue 11's target: with isotropic sweeps, edge flips and the nodes following 30 % of the
    tangential flow (faded where the mesh coarsens, cortex.regularise.flow_drift), the 2562-node
    furrow (bdf2, Δt = 1/66, quadratic fit) reaches R_f = 0.1 R — measured at t = 6.42, the
    axisymmetric reference at 4.31, the quartic 2-ring fit at 5.06; without the flow the same run
    ends with a grid mode at R_f = 0.37 (t = 4.85).  ~45 s."""
    ds = cortex.simulate({
        "scene": "furrow", "model": "3d",
        "mesh": {"n_nodes": 2562, "regularisation": {"method": "isotropic", "flips": True, "tangential_flow": 0.3}},
        "time": {"integrator": "bdf2", "dt": 1 / 66, "t_end": 8.0, "furrow_stop": 0.1, "save_every": 1000}})
    assert ds.attrs["status"] == "completed" and ds.attrs["status_reason"] == "furrow_stop", ds.attrs["status_message"]
    assert float(ds.furrow_radius.values[-1]) <= 0.1
    assert 5.0 < float(ds.time.values[-1]) < 7.5
    assert float(np.nanmin(ds.triangle_quality.values)) > 0.4
    # the early curve is the 1D one's (REFERENCE.md R_f(0.5) = 0.698742; the quadratic 2562-node fit
    # is +0.0091 there with this mesh motion, +0.0158 with the nodes moving normally)
    r05 = float(np.interp(0.5, ds.time.values, ds.furrow_radius.values))
    assert abs(r05 - 0.698742) < 0.015
