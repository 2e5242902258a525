"""3D shape dynamics: the simulation layer with the surface model (issue 6)."""

from __future__ import annotations

import functools

import numpy as np
import pytest
import scipy.sparse as sp
import xarray as xr

import cortex
from cortex import dynamics, exact, trajectory
from cortex.assembly import _sparse
from cortex.mesh import ellipsoid, icosphere

#: furrow radius of the axisymmetric reference (REFERENCE.md, ζ̂ = 9, Δt → 0)
REFERENCE_9 = {0.1: 0.869041, 0.2: 0.808709, 0.5: 0.698742}


@functools.lru_cache(maxsize=None)
def furrow_run(n_nodes=642, dt=2e-3, t_end=0.2):
    return cortex.simulate({"scene": "furrow", "mesh": {"n_nodes": n_nodes},
                            "time": {"integrator": "explicit-euler", "dt": dt, "t_end": t_end, "save_every": 25}})


# ------------------------------------------------------------------------ observables
def test_furrow_radius_of_spheres_and_ellipsoids():
    # a sphere of radius 2 centred off the origin, any axis: the equator's radius
    m = icosphere(2562, radius=2.0, center=(0.3, -0.2, 0.1))
    for axis in ([0, 0, 1], [1, 1, 0], [0.3, -0.5, 0.8]):
        assert dynamics.furrow_radius(m, axis) == pytest.approx(2.0, rel=2e-3)
    # ellipsoid with semi-axes (1, 1, 1.5) about z: the section at the centre is the unit circle
    e = ellipsoid(2562, axes=(1.0, 1.0, 1.5))
    assert dynamics.furrow_radius(e, [0, 0, 1]) == pytest.approx(1.0, rel=2e-3)
    # about x the section is the ellipse with semi-axes 1 and 1.5: mean distance over its length
    t = np.linspace(0, 2 * np.pi, 20001)[:-1]
    y, z = np.cos(t), 1.5 * np.sin(t)
    speed = np.hypot(np.sin(t), 1.5 * np.cos(t))
    expected = np.sum(np.hypot(y, z) * speed) / np.sum(speed)
    assert dynamics.furrow_radius(e, [1, 0, 0]) == pytest.approx(expected, rel=3e-3)
    assert dynamics.pole_distance(e, [0, 0, 1]) == pytest.approx(3.0, rel=1e-12)


def test_furrow_modes_of_an_off_axis_sphere_and_the_recorded_asymmetry():
    """A unit sphere whose centre is δ off the axis: its section through the centre plane is the
    unit circle about a point δ from the axis, r(φ) = δ cos φ + (1 − δ² sin² φ)^½, whose exact
    amplitudes are c_1/c_0 = δ / (1 − δ²/4 − …) and c_2/c_0 = O(δ²)."""
    from scipy.spatial.transform import Rotation

    delta = 0.05
    m = icosphere(2562)
    p = m.points @ Rotation.from_euler("zyx", [0.3, 0.7, 1.1]).as_matrix().T + [delta, 0.0, 0.0]
    phi = np.linspace(0, 2 * np.pi, 100001)[:-1]
    r = delta * np.cos(phi) + np.sqrt(1 - delta**2 * np.sin(phi) ** 2)
    exact_modes = [abs(np.mean(r * np.exp(-1j * k * phi))) * 2 / r.mean() for k in (1, 2, 3, 4)]
    got = dynamics.furrow_modes(m.moved(p), [0, 0, 1], center=np.zeros(3))
    assert got[0] == pytest.approx(exact_modes[0], rel=5e-3)
    np.testing.assert_allclose(got[1:], exact_modes[1:], atol=5e-4)
    assert np.all(np.isnan(dynamics.furrow_modes(m, [0, 0, 1], center=[0.0, 0.0, 2.0])))
    # every 3D step records the largest of them; the furrow starts as round as the equator polygon
    # of the 642-node icosphere (c_4/c_0 = 2.2e-3, c_2/c_0 = 9.7e-4; 5.4e-4 and 2.4e-4 at 2562)
    ds = furrow_run()
    a = ds.furrow_asymmetry.values
    assert a.shape == ds.time.shape and np.all(np.isfinite(a))
    assert a[0] == pytest.approx(float(np.max(dynamics.furrow_modes(icosphere(642), [0, 0, 1])))) and a[0] < 3e-3


def test_grid_mode_indicator_smooth_versus_checkerboard():
    m = icosphere(2562)
    smooth = exact.real_sph_harm(2, 0, m.points)
    assert dynamics.grid_mode(m, smooth) < 0.02
    # a two-colouring-like field: +1/-1 by the parity of a node's index pattern on the mesh graph
    rng = np.random.default_rng(0)
    rough = rng.choice([-1.0, 1.0], size=m.n_nodes)
    assert dynamics.grid_mode(m, rough) > 1.0


def test_triangle_quality_of_equilateral_and_degenerate():
    m = icosphere(642)
    assert 0.9 < dynamics.triangle_quality(m) <= 1.0
    squashed = m.moved(m.points * np.array([1.0, 1.0, 0.05]))
    assert dynamics.triangle_quality(squashed) < 0.2


def test_moved_mesh_shares_topology_and_checks_geometry():
    m = icosphere(162)
    m2 = m.moved(m.points * 1.5)
    assert m2.topology_cache is m.topology_cache
    assert m2.volume == pytest.approx(1.5**3 * m.volume)
    np.testing.assert_array_equal(m2.padded_rings(2)[0], m.padded_rings(2)[0])
    bad = np.array(m.points)
    bad[3] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        m.moved(bad)
    with pytest.raises(ValueError, match="shape"):
        m.moved(m.points[:-1])
    with pytest.raises(ValueError, match="inside-out"):
        m.moved(-m.points)


def test_cached_sparsity_pattern_gives_the_same_matrix():
    rng = np.random.default_rng(1)
    rows = rng.integers(0, 50, size=(400,))
    cols = rng.integers(0, 50, size=(400,))
    cache = {}
    for _ in range(2):  # first call builds the pattern, the second reuses it
        vals = rng.normal(size=400)
        a = _sparse([(rows, cols, vals)], 50, cache, "k")
        b = sp.csc_matrix((vals, (rows, cols)), shape=(50, 50))
        assert abs(a - b).max() < 1e-14
    assert "k" in cache
    # many triplets per slot (25 slots): the gather plus the added duplicates is the bincount's
    # sum in triplet order, bitwise
    rows, cols = rng.integers(0, 5, size=(2, 400))
    vals = rng.normal(size=400)
    a = _sparse([(rows, cols, vals)], 5, cache, "few")
    inverse = cache["few"][1]
    summed = np.bincount(inverse, weights=vals, minlength=a.nnz)
    assert a.nnz == 25 and np.array_equal(a.data, summed)
    assert abs(a - sp.csc_matrix((vals, (rows, cols)), shape=(5, 5))).max() < 1e-13


# ------------------------------------------------------------------------ dynamics
@pytest.mark.parametrize("n_nodes, tolerance", [(642, 1.2e-2), (2562, 3e-3)])
def test_first_step_moves_nodes_by_the_exact_normal_velocity(n_nodes, tolerance):
    """Deformable sphere, ζ = ζ0 + Y_20: X(Δt) − X(0) = Δt v^n_exact n (MODEL.md §3)."""
    dt = 1e-3
    ds = cortex.simulate({"scene": "sphere-harmonics", "mesh": {"n_nodes": n_nodes},
                          "physics": {"eta_cb": 0.0, "eta_b": 1.0},
                          "active": {"modes": [[2, 0, 1.0]], "degrees": None},
                          "time": {"dt": dt, "t_end": dt, "save_every": 1}})
    assert ds.attrs["status"] == "completed"
    assert ds.sizes["frame"] == 2
    x0 = ds.position.values[0]
    moved = ds.position.values[1] - x0
    v_exact = exact.deformable_sphere_velocity(x0, {(2, 0): 1.0}, eta_s=1.0, eta_b=1.0)
    mesh = icosphere(n_nodes)
    e2, _ = exact.error_norms(moved / dt, v_exact, mesh.node_areas)
    assert e2 < tolerance
    # and the motion is along the normals only
    n = x0 / np.linalg.norm(x0, axis=1, keepdims=True)
    tangential = moved - np.einsum("ni,ni->n", moved, n)[:, None] * n
    assert np.max(np.linalg.norm(tangential, axis=1)) < 0.05 * np.max(np.abs(moved))


def test_furrow_follows_the_axisymmetric_reference_at_642_nodes():
    ds = furrow_run()
    assert ds.attrs["status"] == "completed" and ds.attrs["status_reason"] == "t_end"
    assert ds.sizes["time"] == 101
    r = float(ds.furrow_radius.sel(time=0.2, method="nearest"))
    # the published axisymmetric value (REFERENCE.md) and the own 1D model agree to 1e-5
    assert abs(r / REFERENCE_9[0.2] - 1) < 0.02
    assert abs(float(ds.furrow_radius.sel(time=0.1, method="nearest")) / REFERENCE_9[0.1] - 1) < 0.02
    # volume drift reported, small at this Δt
    assert "volume_drift" in ds.attrs and abs(ds.attrs["volume_drift"]) < 2e-3
    assert np.all(np.diff(ds.furrow_radius.values) < 0)


def test_furrow_about_any_axis_gives_the_same_curve():
    axis = np.array([1.0, 2.0, -0.5])
    ds = cortex.simulate({"mesh": {"n_nodes": 642}, "active": {"axis": axis.tolist()},
                          "time": {"integrator": "explicit-euler", "dt": 2e-3, "t_end": 0.05, "save_every": 25}})
    ref = furrow_run()
    r_tilt = ds.furrow_radius.values
    r_z = ref.furrow_radius.sel(time=ds.time.values, method="nearest").values
    # the icosphere is not symmetric about an arbitrary axis: the curves differ by the mesh error
    assert np.max(np.abs(r_tilt - r_z)) < 5e-3
    np.testing.assert_allclose(ds.attrs["division_axis"], axis / np.linalg.norm(axis))


def test_trajectory_layout_and_netcdf_round_trip(tmp_path):
    ds = furrow_run()
    for name in ("volume", "area", "furrow_radius", "pole_distance", "pressure", "max_speed",
                 "max_normal_speed", "residual", "fit_condition", "triangle_quality", "solve_time",
                 "step_wall_time"):
        assert ds[name].dims == ("time",), name
        assert ds[name].attrs["units"] and ds[name].attrs["long_name"]
    assert ds.position.dims == ("frame", "node", "xyz")
    assert ds.position.attrs["mesh"] == "mesh" and ds.position.attrs["location"] == "node"
    assert ds.sizes["frame"] == 5  # steps 0, 25, 50, 75, 100
    np.testing.assert_allclose(ds.frame_time.values, [0.0, 0.05, 0.1, 0.15, 0.2])
    assert ds.mesh.attrs["cf_role"] == "mesh_topology" and ds.mesh.attrs["topology_dimension"] == 2
    assert ds.mesh.attrs["node_coordinates"] == "node_x node_y node_z"
    assert ds.face_nodes.attrs["start_index"] == 0
    assert ds.attrs["Conventions"] == "CF-1.11 UGRID-1.0"
    for key in ("status", "status_reason", "status_time", "status_message", "config", "config_hash"):
        assert key in ds.attrs
    path = trajectory.write(ds, tmp_path / "run.nc", compression=True)
    back = xr.open_dataset(path)
    assert back.identical(ds)
    for key, value in ds.attrs.items():
        assert type(back.attrs[key]) is type(value), key
    m = trajectory.mesh_at(back, 0.1)
    np.testing.assert_array_equal(m.points, ds.position.values[2])


def test_explicit_step_far_above_its_limit_ends_unstable_with_the_data(tmp_path):
    out = tmp_path / "unstable.nc"
    ds = cortex.simulate({"mesh": {"n_nodes": 642}, "time": {"integrator": "explicit-euler", "dt": 1e-2, "t_end": 0.5}},
                         output=out)
    assert ds.attrs["status"] == "unstable"
    assert ds.attrs["status_reason"] == "grid_mode"
    assert "grid_mode" in ds.attrs["status_message"]
    back = xr.open_dataset(out)
    assert back.sizes["time"] == ds.sizes["time"] >= 3
    assert back.attrs["status"] == "unstable" and back.sizes["frame"] >= 2


def test_fit_fallbacks_are_recorded_per_step(monkeypatch):
    """``fit_fallbacks``: 0 on the icosphere; with a threshold below its quartic conditions (max
    5.4e2 at 642 nodes) the flagged nodes are counted and ``fit_condition`` is that of the fits used."""
    from cortex import fit

    cfg = {"mesh": {"n_nodes": 642}, "solver": {"fit_degree": 4, "fit_rings": 2},
           "time": {"integrator": "bdf2", "dt": 1e-2, "t_end": 0.03}}
    ds = cortex.simulate(cfg)
    assert ds.fit_fallbacks.dims == ("time",) and ds.fit_fallbacks.attrs["units"] == "1"
    assert "fell back" in ds.fit_fallbacks.attrs["long_name"] and "fallback" in ds.fit_condition.attrs["long_name"]
    assert ds.sizes["time"] == 4 and np.all(ds.fit_fallbacks.values == 0)
    assert np.all(ds.fit_condition.values > 400.0)
    monkeypatch.setattr(fit, "FALLBACK_CONDITION", 400.0)
    low = cortex.simulate(cfg)
    assert np.all(low.fit_fallbacks.values > 0) and np.all(low.fit_fallbacks.values < 642)
    assert np.all(low.fit_condition.values <= 400.0)
