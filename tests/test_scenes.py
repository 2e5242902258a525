"""Scenes beyond the symmetric furrow (issue 8): furrow-shear, folds, sphere-harmonics dynamics,
meshes from files, reopening (mesh_at, export-vtk) and the 3D-vs-1D comparison."""

from __future__ import annotations

import functools
import warnings

import numpy as np
import pytest
import xarray as xr
from scipy.spatial import cKDTree

import cortex
from cortex import compare, dynamics, exact, export, scenes, trajectory
from cortex.mesh import Mesh, ellipsoid, icosphere, read_mesh

MIRROR = np.array([-1.0, 1.0, 1.0])  # x -> -x


@functools.lru_cache(maxsize=None)
def furrow(n_nodes, dt, tilt=0.0, t_end=0.2):
    return cortex.simulate({"scene": "furrow", "mesh": {"n_nodes": n_nodes}, "active": {"tilt": tilt},
                            "time": {"dt": dt, "t_end": t_end, "save_every": 1000}})


@functools.lru_cache(maxsize=None)
def shear(rate, tilt, n_nodes=162, dt=4e-3, t_end=0.2):
    return cortex.simulate({"scene": "furrow-shear", "mesh": {"n_nodes": n_nodes}, "physics": {"shear_rate": rate},
                            "active": {"tilt": tilt}, "time": {"dt": dt, "t_end": t_end, "save_every": 25}})


def _angle_deg(a, b):
    return np.degrees(np.arccos(np.clip(np.einsum("...i,...i->...", a, b), -1.0, 1.0)))


# ------------------------------------------------------------------------ observables
def test_tilted_axis_rotates_about_ey_toward_ex():
    np.testing.assert_allclose(scenes.tilted_axis([0, 0, 1], 30.0), [0.5, 0.0, np.sqrt(3) / 2], atol=1e-15)
    np.testing.assert_allclose(scenes.tilted_axis([0, 0, 2], -90.0), [-1.0, 0.0, 0.0], atol=1e-15)
    # about e_y: the y component is kept, the x-z part rotated
    a = scenes.tilted_axis([1.0, 2.0, 2.0], 90.0)
    np.testing.assert_allclose(a, np.array([2.0, 2.0, -1.0]) / 3.0, atol=1e-15)


def test_inclination_and_axes_of_an_ellipsoid_rotated_in_the_shear_plane():
    base = ellipsoid(642, axes=(0.8, 0.9, 1.4))
    for angle in (-70.0, -20.0, 0.0, 35.0, 89.0):
        a = np.radians(angle)
        rot = np.array([[np.cos(a), 0.0, np.sin(a)], [0.0, 1.0, 0.0], [-np.sin(a), 0.0, np.cos(a)]])
        m = Mesh(base.points @ rot.T, base.faces)
        longest = dynamics.long_axis(m, [0, 0, 1])
        assert dynamics.inclination(longest) == pytest.approx(angle, abs=1e-6)
        assert longest @ [0, 0, 1] >= 0
    assert dynamics.inclination([0.0, 0.0, -1.0]) == 0.0
    assert dynamics.inclination([1.0, 0.0, 0.0]) == 90.0 and dynamics.inclination([-1.0, 0.0, 0.0]) == 90.0
    assert dynamics.line_angle([1, 0, 0], [-1, 1e-9, 0]) == pytest.approx(0.0, abs=1e-6)


def test_ring_plane_normal_of_a_ring_about_any_axis_converges_with_n():
    errors = []
    for n in (162, 642, 2562):
        m = icosphere(n)
        worst = 0.0
        for axis in ([0, 0, 1], [1, 2, -0.5], scenes.tilted_axis([0, 0, 1], 30.0)):
            a = dynamics.unit(axis)
            z = scenes.initial_tension({"zeta0": 1.0, "zeta_hat": 9.0, "sigma": 10.0, "p": 2.0},
                                       scenes.polar_angle(m.points, a))
            normal = dynamics.ring_plane_normal(m, z, 1.0, a)
            worst = max(worst, float(_angle_deg(normal, a)))
        errors.append(worst)
    assert errors[0] < 3.0 and errors[-1] < 0.5
    assert errors[2] < errors[0]
    # no ring: undefined
    assert np.isnan(dynamics.ring_plane_normal(icosphere(42), np.ones(42), 1.0, [0, 0, 1])).all()


def test_folded_area_of_a_peanut_is_its_saddle_band():
    # z-profile of a surface with a waist: H < 0 only in the neck
    m0 = icosphere(2562)
    p = m0.points
    r = 1.0 - 0.6 * np.exp(-(p[:, 2] / 0.25) ** 2)
    m = Mesh(np.column_stack([p[:, 0] * r, p[:, 1] * r, 1.6 * p[:, 2]]), m0.faces)
    from cortex.fit import Geometry

    h = Geometry(m).mean_curvature
    area = dynamics.folded_area(m, h)
    neg = h < 0
    assert 0 < area < 0.5 * m.area
    assert np.all(np.abs(m.points[neg, 2]) < 0.8)  # only in the waist
    assert dynamics.folded_area(icosphere(642), Geometry(icosphere(642)).mean_curvature) == 0.0


# ------------------------------------------------------------------------ furrow about a tilted axis
def test_furrow_about_a_tilted_axis_converges_to_the_ez_furrow():
    """Same furrow-radius curve about e_z and about a tilted axis, within a tolerance that
    shrinks with N (measured max |Δr| over t ≤ 0.2: 162 nodes 4.0e-3 (tilt 30° and 63°),
    642 nodes 1.3e-3 (30°): ~1.6th order in the mesh spacing)."""
    diffs = {}
    for n, dt, tilts in ((162, 4e-3, (30.0, 63.0)), (642, 2e-3, (30.0,))):
        base = furrow(n, dt)
        worst = 0.0
        for tilt in tilts:
            tilted = furrow(n, dt, tilt)
            assert tilted.attrs["status"] == "completed"
            np.testing.assert_allclose(tilted.attrs["division_axis"], scenes.tilted_axis([0, 0, 1], tilt))
            worst = max(worst, float(np.max(np.abs(tilted.furrow_radius.values - base.furrow_radius.values))))
        diffs[n] = worst
    assert diffs[162] < TILT_TOL[162] and diffs[642] < TILT_TOL[642]
    assert diffs[642] < 0.5 * diffs[162]


TILT_TOL = {162: 6e-3, 642: 2e-3}


# ------------------------------------------------------------------------ furrow-shear
def test_furrow_shear_without_shear_keeps_the_division_axis():
    still, moving = shear(0.0, 30.0), shear(1.0, 30.0)
    assert still.attrs["status"] == "completed" and moving.attrs["status"] == "completed"
    assert still.division_axis.dims == ("time", "xyz")
    axis0 = scenes.tilted_axis([0, 0, 1], 30.0)
    assert _angle_deg(still.division_axis.values[0], axis0) < 1.0  # the ring-plane mesh error at 162 nodes
    # measured over t <= 0.2 at 162 nodes: 0.09° without shear (the mesh is not symmetric about
    # the tilted axis), 0.27° with γ̇ = 1
    drift_still = _angle_deg(still.division_axis.values, still.division_axis.values[0])
    drift_moving = _angle_deg(moving.division_axis.values, moving.division_axis.values[0])
    assert drift_still.max() < 0.15
    assert drift_moving.max() > 0.2
    np.testing.assert_allclose(still.division_axis_inclination.values, 30.0, atol=1.0)
    # the furrow radius is measured about the current axis: at γ̇ = 0 it equals the plain tilted furrow
    plain = cortex.simulate({"scene": "furrow", "mesh": {"n_nodes": 162}, "physics": {"friction": 1.0},
                             "active": {"tilt": 30.0}, "time": {"dt": 4e-3, "t_end": 0.2, "save_every": 1000}})
    np.testing.assert_allclose(still.furrow_radius.values, plain.furrow_radius.values, atol=2e-3)


def test_reversing_the_shear_reverses_the_long_axis_inclination():
    pos, neg = shear(1.0, 0.0), shear(-1.0, 0.0)
    a, b = pos.long_axis_inclination.values[1:], neg.long_axis_inclination.values[1:]  # t = 0: a sphere
    assert np.abs(a[-1]) > 1.0  # the shear tilts the long axis
    np.testing.assert_allclose(a, -b, atol=1e-6)
    np.testing.assert_allclose(pos.furrow_radius.values, neg.furrow_radius.values, rtol=1e-9)


def test_reversing_shear_and_tilt_mirrors_the_trajectory():
    a, b = shear(1.0, 30.0), shear(-1.0, -30.0)
    p0 = a.position.values[0]
    dist, perm = cKDTree(b.position.values[0] * MIRROR).query(p0)  # the icosphere is mirror-symmetric
    assert dist.max() < 1e-12
    assert a.sizes["frame"] == b.sizes["frame"] == 3
    moved = np.abs(a.position.values[-1] - p0).max()
    assert moved > 0.05
    for k in range(a.sizes["frame"]):
        np.testing.assert_allclose(b.position.values[k][perm] * MIRROR, a.position.values[k], atol=1e-7 * moved + 1e-12)
        np.testing.assert_allclose(b.zeta.values[k][perm], a.zeta.values[k], atol=1e-12)
    np.testing.assert_allclose(b.division_axis.values * MIRROR, a.division_axis.values, atol=1e-7)
    np.testing.assert_allclose(b.long_axis_inclination.values[1:], -a.long_axis_inclination.values[1:], atol=1e-5)
    np.testing.assert_allclose(b.furrow_radius.values, a.furrow_radius.values, rtol=1e-8)


def test_shear_without_friction_is_refused():
    with pytest.raises(ValueError, match="physics.shear_rate"):
        cortex.simulate({"scene": "furrow-shear", "mesh": {"n_nodes": 42}, "physics": {"friction": 0.0}})


def test_furrow_shear_vectors_round_trip_through_netcdf(tmp_path):
    ds = shear(1.0, 30.0)
    path = trajectory.write(ds, tmp_path / "shear.nc")
    with xr.open_dataset(path) as back:
        for name in ("division_axis", "long_axis"):
            assert back[name].dims == ("time", "xyz")
            np.testing.assert_array_equal(back[name].values, ds[name].values)
            assert back[name].attrs["long_name"]
        assert back["long_axis_inclination"].attrs["units"] == "degree"
    norms = np.linalg.norm(ds.long_axis.values, axis=1)
    np.testing.assert_allclose(norms, 1.0, atol=1e-12)


# ------------------------------------------------------------------------ folds
def test_folds_buckle_the_surface_inward_where_the_tension_is_high():
    """ζ = 1 + 10 Y_44 at 642 nodes: the first fold (H < 0) at t = 0.118 (measured)."""
    ds = cortex.simulate({"scene": "folds", "mesh": {"n_nodes": 642}, "time": {"t_end": 0.15, "save_every": 50}})
    assert ds.attrs["status"] == "completed" and ds.attrs["status_reason"] == "t_end"
    assert ds.folded_area.values[0] == 0.0 and ds.min_mean_curvature.values[0] > 1.5
    assert ds.folded_area.values[-1] > 0.0 and ds.min_mean_curvature.values[-1] < 0.0
    assert np.all(np.diff(ds.min_mean_curvature.values[5:]) < 0)  # deepening
    last_mesh = trajectory.mesh_at(ds)
    assert float(ds.folded_area.values[-1]) == pytest.approx(
        dynamics.folded_area(last_mesh, ds.mean_curvature.values[-1]), rel=1e-12)
    # the folds sit where the tension pulls (Y_44 > 0), and the shape is not axisymmetric: the equator
    # is pulled in at the four lobes φ = 0, 90°, 180°, 270° and bulges between them
    x0, last = ds.position.values[0], ds.position.values[-1]
    y44 = exact.real_sph_harm(4, 4, x0)
    h = ds.mean_curvature.values[-1]
    assert h[y44 > 0.2].mean() < h[y44 < -0.2].mean()
    assert np.all(y44[h < 0] > 0)
    equator = np.abs(x0[:, 2]) < 0.1
    rho = np.hypot(last[:, 0], last[:, 1])
    assert rho[equator & (y44 > 0.3)].mean() < rho[equator & (y44 < -0.3)].mean() - 0.1
    # its mean curvature field is the fit's (the frame field and the per-step minimum agree)
    assert float(h.min()) == pytest.approx(float(ds.min_mean_curvature.values[-1]), rel=1e-12)


def test_folds_with_rings_replace_the_single_ring():
    active = {"modes": None, "zeta_hat": 9.0, "sigma": 20.0, "rings": [{"position": 55.0}, {"position": 125.0}]}
    ds = cortex.simulate({"scene": "folds", "mesh": {"n_nodes": 162}, "active": active,
                          "time": {"dt": 4e-3, "t_end": 4e-3}})
    theta = scenes.polar_angle(ds.position.values[0], [0, 0, 1])
    expected = 1.0 + sum(9.0 * np.exp(-20.0 * (theta - np.radians(a)) ** 2) for a in (55.0, 125.0))
    np.testing.assert_allclose(ds.zeta.values[0], expected, rtol=1e-12)
    assert ds.attrs["status"] == "completed"


# ------------------------------------------------------------------------ sphere-harmonics dynamics
def test_sphere_harmonics_modes_fixed_shape_matches_the_exact_tangential_flow():
    modes = [[2, 1, 0.7], [3, -2, 0.4]]
    ds = cortex.simulate({"scene": "sphere-harmonics", "mesh": {"n_nodes": 642}, "physics": {"fixed_shape": True},
                          "active": {"modes": modes, "degrees": None, "seed": None},
                          "time": {"dt": 1e-2, "t_end": 3e-2, "save_every": 1}})
    assert ds.attrs["status"] == "completed" and ds.sizes["frame"] == 4
    np.testing.assert_array_equal(ds.position.values[-1], ds.position.values[0])  # the shape does not move
    mesh = icosphere(642)
    v = exact.fixed_sphere_velocity(mesh.points, {(2, 1): 0.7, (3, -2): 0.4}, eta_s=1.0, eta_b=1.0)
    e2, _ = exact.error_norms(ds.velocity.values[-1], v, mesh.node_areas)
    assert e2 < 2e-2


def test_sphere_harmonics_seed_and_degrees_give_the_random_modes():
    ds = cortex.simulate({"scene": "sphere-harmonics", "mesh": {"n_nodes": 162},
                          "active": {"seed": 7, "degrees": [2, 3]}, "time": {"dt": 1e-3, "t_end": 5e-3}})
    assert ds.attrs["status"] == "completed" and ds.sizes["time"] == 6
    expected = exact.zeta_from_modes(exact.random_modes((2, 3), seed=7), icosphere(162).points, zeta0=1.0)
    np.testing.assert_allclose(ds.zeta.values[0], expected, atol=1e-12)
    np.testing.assert_array_equal(ds.zeta.values[-1], ds.zeta.values[0])  # attached to the nodes


# ------------------------------------------------------------------------ meshes from files
@pytest.mark.parametrize("ext", ["vtp", "stl", "ply"])
def test_mesh_from_a_file_round_trips_through_simulate(tmp_path, ext):
    src = ellipsoid(162, axes=(1.0, 1.1, 1.3))
    points = 2.5 * src.points + np.array([0.4, -1.0, 3.0])  # any size and place
    Mesh(points, src.faces).to_pyvista().save(tmp_path / f"cell.{ext}")
    (tmp_path / "run.yaml").write_text(f"scene: furrow\nmesh: {{file: cell.{ext}}}\n"
                                       "time: {dt: 2.0e-3, t_end: 4.0e-3, save_every: 1}\n")
    ds = cortex.simulate(str(tmp_path / "run.yaml"))
    assert ds.attrs["status"] == "completed", ds.attrs["status_message"]
    radius = (3 * Mesh(points, src.faces).volume / (4 * np.pi)) ** (1 / 3)
    assert ds.attrs["mesh_file_radius"] == pytest.approx(radius, rel=1e-6)  # STL: float32
    assert ds.attrs["mesh_file"] == f"cell.{ext}"
    x0 = ds.position.values[0]
    expected = (points - Mesh(points, src.faces).centroid) / radius
    dist, _ = cKDTree(expected).query(x0)  # STL reorders the points
    assert dist.max() < 1e-5  # STL stores float32
    assert float(ds.volume[0]) == pytest.approx(4 * np.pi / 3, rel=1e-5)
    assert ds.sizes["node"] == 162 and ds.sizes["face"] == 320


def test_inside_out_file_is_flipped_with_a_warning(tmp_path):
    import pyvista as pv

    pv.ParametricEllipsoid(1.0, 1.0, 1.5, u_res=12, v_res=12).save(tmp_path / "ell.vtp")
    with pytest.warns(UserWarning, match="inside-out"):
        mesh = read_mesh(tmp_path / "ell.vtp")
    assert mesh.volume > 0
    raw = pv.read(tmp_path / "ell.vtp")
    with pytest.raises(ValueError, match="inside-out"):
        Mesh(np.asarray(raw.points), np.asarray(raw.regular_faces))
    # a correctly oriented file reads without a warning
    mesh.to_pyvista().save(tmp_path / "ok.vtp")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert read_mesh(tmp_path / "ok.vtp").volume == pytest.approx(mesh.volume)


def test_unreadable_mesh_file_is_refused_naming_the_key(tmp_path):
    (tmp_path / "bad.vtp").write_text("not a mesh")
    with pytest.raises(ValueError, match="mesh.file"):
        dynamics.load_mesh({"mesh": {"file": "bad.vtp"}, "base_dir": str(tmp_path)})


# ------------------------------------------------------------------------ reopening
def test_mesh_at_and_export_vtk_reproduce_the_saved_frames(tmp_path):
    import pyvista as pv

    from cortex.cli import main

    ds = cortex.simulate({"scene": "furrow", "mesh": {"n_nodes": 162},
                          "time": {"dt": 4e-3, "t_end": 0.04, "save_every": 5}}, output=tmp_path / "run.nc")
    with xr.open_dataset(tmp_path / "run.nc") as back:
        back = back.load()
    for k, t in enumerate(back.frame_time.values):
        m = trajectory.mesh_at(back, t)
        np.testing.assert_array_equal(m.points, ds.position.values[k])
        np.testing.assert_array_equal(m.faces, ds.face_nodes.values)
    assert trajectory.mesh_at(back).volume == pytest.approx(float(ds.volume[-1]), rel=1e-12)
    assert main(["export-vtk", str(tmp_path / "run.nc"), str(tmp_path / "vtk")]) == 0
    entries = export.read_pvd(tmp_path / "vtk" / "run.pvd")
    assert len(entries) == ds.sizes["frame"] == 3
    for k, (t, path) in enumerate(entries):
        assert t == pytest.approx(float(ds.frame_time[k]), abs=1e-15)
        poly = pv.read(path)
        np.testing.assert_allclose(poly.points, ds.position.values[k], rtol=0, atol=1e-15)
        np.testing.assert_array_equal(poly.regular_faces, ds.face_nodes.values)
        np.testing.assert_allclose(poly.point_data["zeta"], ds.zeta.values[k])
        np.testing.assert_allclose(poly.point_data["velocity"], ds.velocity.values[k])
        np.testing.assert_allclose(poly.point_data["normal_velocity"], ds.normal_velocity.values[k])
    assert main(["export-vtk", str(tmp_path / "missing.nc"), str(tmp_path / "x")]) == 1


def test_export_vtk_of_a_1d_run_is_its_surface_of_revolution(tmp_path):
    import pyvista as pv

    from cortex import axisym

    ds = axisym.simulate(zeta_hat=9.0, dt=1e-2, t_end=0.03, furrow_stop=0.0, save_every=1)
    pvd = export.export_vtk(ds, tmp_path, n_phi=96)
    entries = export.read_pvd(pvd)
    assert len(entries) == ds.sizes["time"]
    poly = pv.read(entries[-1][1])
    x, z = ds.x.values[-1], ds.z.values[-1]
    rho = np.hypot(poly.points[:, 0], poly.points[:, 1])
    # every point lies on the meridian (x(s), z(s)) rotated about e_z
    np.testing.assert_allclose(np.interp(poly.points[:, 2], z, x), rho, atol=2e-3)
    poly_mesh = Mesh(poly.points, poly.regular_faces)  # closed and outward
    polygon = np.sin(2 * np.pi / 96) / (2 * np.pi / 96)  # inscribed 96-gon area factor
    assert poly_mesh.volume == pytest.approx(float(ds.volume[-1]) * polygon, rel=2e-3)
    # v^n along the outward normal: at the equator n = e_rho
    eq = np.argmin(np.abs(poly.points[:, 2]) + np.abs(poly.points[:, 1]) * 10 - poly.points[:, 0])
    v = poly.point_data["velocity"][eq]
    assert v[0] == pytest.approx(poly.point_data["normal_velocity"][eq], rel=1e-2, abs=1e-6)


# ------------------------------------------------------------------------ 3D vs 1D
def test_furrow_vs_axisym_side_by_side():
    ds3 = furrow(162, 4e-3, t_end=0.2)
    ds1 = compare.run_axisym(9.0, 1.0, t_end=0.2, dt=2e-3)
    cmp = compare.furrow_vs_axisym(9.0, 1.0, ds3d=ds3, ds1d=ds1)
    np.testing.assert_allclose(cmp.time.values, ds3.time.values)
    np.testing.assert_allclose(cmp.furrow_radius_3d.values, ds3.furrow_radius.values)
    # at the 1D steps (every 3D step here) the 1D curve is the 1D trajectory itself
    t1 = np.round(ds1.time.values, 9)
    common = np.isin(np.round(cmp.time.values, 9), t1)
    assert common.sum() == cmp.sizes["time"] == ds3.sizes["time"]
    np.testing.assert_allclose(cmp.furrow_radius_1d.values[common],
                               ds1.furrow_radius.values[np.isin(t1, np.round(cmp.time.values, 9))], rtol=1e-10)
    np.testing.assert_allclose(cmp.relative_difference, cmp.furrow_radius_3d / cmp.furrow_radius_1d - 1)
    assert 0 < abs(cmp.attrs["final_relative_difference"]) < 0.05
    assert cmp.attrs["n_nodes"] == 162 and cmp.furrow_radius_1d.attrs["units"] == "1"


@pytest.mark.slow
def test_furrow_error_against_1d_at_642_nodes_to_t_half():
    """Target (issue 8): ≤ 7 % at t = 0.5 for 642 nodes (ζ̂ = 9, η_b = η_s)."""
    cmp = compare.furrow_vs_axisym(9.0, 1.0, n_nodes=642, dt=2e-3, t_end=0.5, dt_1d=2e-3)
    assert cmp.attrs["status_3d"] == cmp.attrs["status_1d"] == "completed"
    assert cmp.attrs["final_time"] == pytest.approx(0.5)
    assert abs(float(cmp.relative_difference.sel(time=0.5, method="nearest"))) <= 0.07


def test_furrow_shear_resumes_with_its_vector_diagnostics(tmp_path):
    from conftest import interrupted_and_resumed

    from cortex import config

    resolved = config.resolve({"scene": "furrow-shear", "mesh": {"n_nodes": 42},
                               "time": {"dt": 4e-3, "t_end": 0.04, "save_every": 4},
                               "output": {"checkpoint_every": 3}})
    full, resumed = interrupted_and_resumed(resolved, tmp_path, 7)
    assert resumed.attrs["resumed_from_step"] == 6
    for name in ("division_axis", "long_axis", "long_axis_inclination", "furrow_radius"):
        np.testing.assert_array_equal(resumed[name].values, full[name].values)
    assert resumed.division_axis.dims == ("time", "xyz")


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured +52.5 % at t = 0.5 (+8.6 % at t = 0.2) at 642 nodes for zeta_hat = 9, "
                                       "eta_b/eta_s = 0.5 (+79 % at 162 nodes): target <= 7 %. Not an eta_b "
                                       "effect: the 3D lag is a function of the furrow depth (+12.7 % at R_f = "
                                       "0.6 here, +15.1 % for eta_b = eta_s), the flow solve's error on furrowed "
                                       "shapes (test_3d_flow_on_the_1d_furrow_shape_converges_to_the_1d_flow)")
def test_furrow_error_against_1d_at_low_bulk_viscosity():
    cmp = compare.furrow_vs_axisym(9.0, 0.5, n_nodes=642, dt=2e-3, t_end=0.5, dt_1d=1e-3)  # 2e-3: the 1D fails
    assert cmp.attrs["status_3d"] == cmp.attrs["status_1d"] == "completed"
    assert cmp.attrs["final_time"] == pytest.approx(0.5)
    assert abs(float(cmp.relative_difference.sel(time=0.5, method="nearest"))) <= 0.07


@pytest.fixture(scope="module")
def furrowed_1d():
    """The 1D furrow (ζ̂ = 9, η_b = η_s) at t = 0.3, R_f = 0.765, its meridian saved."""
    import cortex

    return cortex.simulate({"scene": "furrow", "model": "axisymmetric", "time": {
        "integrator": "rosenbrock2", "dt": 2.5e-3, "t_end": 0.3, "furrow_stop": 0, "save_every": 10 ** 6}})


@pytest.mark.slow
def test_3d_flow_on_the_1d_furrow_shape_converges_to_the_1d_flow(furrowed_1d):
    """The 3D solve on the 1D shape and tension at t = 0.3 (where the ingression speed, 0.39 R/t_a,
    is a small residual of the ring tension's ~20 η_s/t_a normal force against the pressure).
    Equator v^n error, quadratic 1-ring fit: +0.273, +0.132, +0.040 R/t_a at 642 / 2562 / 10242
    nodes (70 %, 34 %, 10 % too slow); quartic 2-ring fit at 2562: +0.0125 (3 %).  This, not the
    time stepping, is the 3D furrow's lag behind the 1D one."""
    quad = [compare.flow_on_axisym_shape(furrowed_1d, n) for n in (642, 2562)]
    quartic = compare.flow_on_axisym_shape(furrowed_1d, 2562, fit_degree=4, fit_rings=2)
    ref = quad[1]["equator_1d"]
    assert ref == pytest.approx(-0.386, abs=2e-3)
    errors = [abs(q["equator_3d"] - q["equator_1d"]) for q in quad]
    assert 0.2 < errors[0] < 0.35 and errors[1] < 0.55 * errors[0]
    assert abs(quartic["equator_3d"] - ref) < 0.05 * abs(ref)
    assert quartic["relative_l2"] < 0.5 * quad[1]["relative_l2"]
