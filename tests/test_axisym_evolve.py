"""Axisymmetric furrow time evolution: conservation, time-step convergence, output, failures.

``cortex.axisym.simulate`` runs on the generic simulation layer: every step's scalars on
dimension ``time``, the meridian profiles on (``frame``, ``s_index``).
"""

import numpy as np
import pytest

from cortex.axisym import simulate, solve_flow, sphere
from cortex.axisym.evolve import furrow_tension
from cortex.axisym.update import advance_shape
from cortex.io import load_dataset, save_dataset

SERIES = ("furrow_radius", "pole_distance", "volume", "area", "pressure", "solve_time")
PROFILES = ("x", "z", "zeta")


@pytest.fixture(scope="module")
def furrow_runs():
    """MODEL.md section 5 defaults, zeta_hat = 3, to t = 1 t_a with dt and dt / 2."""
    return {dt: simulate(zeta_hat=3.0, dt=dt, t_end=1.0, save_every=round(0.1 / dt)) for dt in (5e-4, 2.5e-4)}


def test_time_step_convergence_of_furrow_radius(furrow_runs):
    coarse, fine = furrow_runs[5e-4], furrow_runs[2.5e-4]
    for ds in (coarse, fine):
        assert (ds.attrs["status"], ds.attrs["status_reason"]) == ("completed", "t_end")
        assert float(ds.time[-1]) == pytest.approx(1.0)
    r_coarse, r_fine = float(coarse.furrow_radius[-1]), float(fine.furrow_radius[-1])
    assert r_fine < 0.9  # the furrow has ingressed
    assert abs(r_coarse - r_fine) < 1e-3
    np.testing.assert_allclose(fine.time.values[::2], coarse.time.values, atol=1e-12)
    np.testing.assert_allclose(coarse.furrow_radius.values, fine.furrow_radius.values[::2], atol=1e-3)


def test_volume_is_conserved(furrow_runs):
    fine = furrow_runs[2.5e-4]
    v0 = 4.0 * np.pi / 3.0
    assert float(fine.volume[0]) == pytest.approx(v0, rel=1e-12)
    drift = np.max(np.abs(fine.volume.values / v0 - 1.0))
    assert drift <= 1e-4
    # the drift is the O(dt) error of explicit Euler: halving dt halves it
    coarse_drift = np.max(np.abs(furrow_runs[5e-4].volume.values / v0 - 1.0))
    assert 1.6 < coarse_drift / drift < 2.4


def test_dataset_layout_and_attributes(furrow_runs):
    ds = furrow_runs[5e-4]
    for name in SERIES:
        assert ds[name].dims == ("time",)
        assert np.all(np.isfinite(ds[name].values))
    for name in PROFILES + ("arc_length", "v_s", "v_n"):
        assert ds[name].dims == ("frame", "s_index")
    for name in ds.variables:
        assert ds[name].attrs.get("units") and ds[name].attrs.get("long_name"), name
    assert ds.attrs["Conventions"].startswith("CF-1.11")
    assert ds.attrs["model"] == "axisymmetric"
    for key in ("zeta0", "zeta_hat", "sigma", "p", "eta_s", "eta_b", "eta_cb", "dt", "t_end",
                "furrow_stop", "save_every", "cortex_version", "date_created", "status"):
        assert key in ds.attrs, key
    np.testing.assert_allclose(ds.frame_time.values, np.arange(11) * 0.1, atol=1e-12)
    assert ds.sizes["time"] == 2001  # every step's scalars
    # full meridian, up-down symmetric, poles on the axis, equator at the middle sample
    x, z = ds.x.values, ds.z.values
    np.testing.assert_allclose(x, x[:, ::-1], atol=1e-12)
    np.testing.assert_allclose(z, -z[:, ::-1], atol=1e-12)
    assert np.all(x[:, 0] == 0.0)
    mid = ds.sizes["s_index"] // 2
    at_frames = ds.sel(time=ds.frame_time.values, method="nearest")
    np.testing.assert_allclose(x[:, mid], at_frames.furrow_radius.values)
    np.testing.assert_allclose(-2 * z[:, 0], at_frames.pole_distance.values)
    np.testing.assert_allclose(ds.pressure.values[0], 2 * float(np.mean(furrow_tension(np.linspace(0, np.pi / 2, 201), zeta_hat=3.0))), rtol=0.2)
    assert np.all(np.diff(ds.furrow_radius.values) < 0)


def test_save_and_load_round_trip(furrow_runs, tmp_path):
    ds = furrow_runs[5e-4]
    path = save_dataset(ds, tmp_path / "sub" / "run.nc")
    assert [p.name for p in path.parent.iterdir()] == ["run.nc"]  # no temporary left behind
    back = load_dataset(path)
    for name in SERIES + PROFILES:
        np.testing.assert_array_equal(back[name].values, ds[name].values)
    assert back.attrs["status"] == ds.attrs["status"]
    assert back["furrow_radius"].attrs["units"] == "1"  # dimensionless; the scale in the long name
    assert "units of R" in back["furrow_radius"].attrs["long_name"]
    save_dataset(ds.isel(time=slice(0, 2), frame=slice(0, 1)), path)  # overwrite atomically
    assert load_dataset(path).sizes["time"] == 2


def test_furrow_stop_ends_the_run():
    ds = simulate(zeta_hat=9.0, dt=1e-3, t_end=5.0, furrow_stop=0.8)
    assert (ds.attrs["status"], ds.attrs["status_reason"]) == ("completed", "furrow_stop")
    assert float(ds.furrow_radius[-1]) <= 0.8 < float(ds.furrow_radius[-2])
    assert float(ds.time[-1]) < 1.0


def test_active_tension_follows_normal_motion():
    """One update: d zeta/dt at fixed arc length = -U_E zeta', U_E = int_0^s C1 v^n (AXISYM.md section 10)."""
    shape = sphere(1.0, 200)
    zeta = furrow_tension(shape.s, zeta_hat=3.0)
    flow = solve_flow(shape, zeta)
    u_e = np.concatenate([[0.0], np.cumsum(0.5 * (flow.v_n[1:] + flow.v_n[:-1]) * np.diff(shape.s))])
    dzeta = np.gradient(zeta, shape.s)
    rates = []
    for dt in (1e-3, 5e-4):
        new_shape, new_zeta = advance_shape(shape, zeta, flow, dt)
        # compare at the same arc length (new knots are uniform in the new arc length)
        rates.append((np.interp(shape.s, new_shape.s, new_zeta) - zeta) / dt)
        assert new_shape.x[0] == 0.0 and new_shape.z[-1] == 0.0
    expected = -u_e * dzeta
    scale = np.max(np.abs(expected))
    inner = shape.s < 0.97 * shape.half_length
    assert np.max(np.abs(rates[1] - expected)[inner]) / scale < 2e-2
    assert np.max(np.abs(rates[1] - expected)[inner]) < np.max(np.abs(rates[0] - expected)[inner])


def test_progress_callback_and_save_every():
    seen = []
    ds = simulate(zeta_hat=3.0, dt=1e-2, t_end=0.1, save_every=3, progress=seen.append)
    assert [info["step"] for info in seen] == list(range(11))
    assert list(ds.step.values) == list(range(11))
    np.testing.assert_allclose(ds.frame_time.values, [0.0, 0.03, 0.06, 0.09, 0.1], atol=1e-12)


def test_solver_failure_keeps_data_and_reports():
    for method in ("linear", "solve_bvp"):  # absurdly stiff: mesh limit exceeded
        ds = simulate(zeta_hat=9.0, eta_cb=1e-16, dt=1e-2, t_end=0.1, bvp_method=method)
        assert (ds.attrs["status"], ds.attrs["status_reason"]) == ("failed", "solver"), method
        assert "did not converge" in ds.attrs["status_message"] and "nodes" in ds.attrs["status_message"]
        assert ds.sizes["time"] < 11  # the first solve already fails: no step to keep
        assert ds.sizes["time"] == 0 or np.all(np.isfinite(ds.furrow_radius.values))
    ds = simulate(zeta_hat=9.0, dt=1e-2, t_end=1.0, max_nodes=201)  # unstable step, refinement soon needed
    assert ds.attrs["status"] in ("failed", "unstable")
    assert ds.sizes["time"] >= 1 and np.all(np.isfinite(ds.furrow_radius.values))


def test_blow_up_keeps_data_and_reports():
    ds = simulate(zeta_hat=1e3, dt=5e-2, t_end=1.0)
    assert (ds.attrs["status"], ds.attrs["status_reason"]) == ("unstable", "invalid_shape")
    assert ds.sizes["time"] == 1 and float(ds.time[0]) == 0.0 and ds.sizes["frame"] == 1


@pytest.mark.parametrize("kwargs, name", [
    (dict(dt=0.0), "dt"), (dict(dt=-1e-3), "dt"), (dict(eta_s=-1.0), "eta_s"), (dict(eta_b=0.0), "eta_b"),
    (dict(eta_cb=-1e-6), "eta_cb"), (dict(zeta_hat=float("nan")), "zeta_hat"), (dict(t_end=0.0), "t_end"),
    (dict(sigma=0.0), "sigma"), (dict(furrow_stop=-0.1), "furrow_stop"), (dict(n_shape_samples=100), "n_shape_samples"),
    (dict(save_every=0), "save_every"), (dict(zeta0="1"), "zeta0"),
])
def test_bad_simulation_input_is_refused(kwargs, name):
    with pytest.raises(ValueError, match=name):
        simulate(**kwargs)


def test_warm_started_mesh_does_not_ratchet_and_keeps_accuracy():
    """Warm starts coarsen the previous mesh where its residual was far below rtol (never below the knots)."""
    shape = sphere(1.0, 200)
    zeta = furrow_tension(shape.s, zeta_hat=9.0)
    flow = solve_flow(shape, zeta, method="solve_bvp")
    for _ in range(150):
        shape, zeta = advance_shape(shape, zeta, flow, 1e-3)
        flow = solve_flow(shape, zeta, guess=flow, method="solve_bvp")
    cold = solve_flow(shape, zeta, method="solve_bvp")
    tight = solve_flow(shape, zeta, rtol=1e-6, atol=1e-8, max_nodes=20000, method="solve_bvp")
    assert flow.max_rms_residual <= flow.rtol
    assert np.max(np.diff(flow.mesh)) <= shape.half_length / shape.n_intervals * (1 + 1e-9)
    assert flow.n_nodes <= 1.1 * cold.n_nodes
    for name in ("v_n", "v_s"):
        assert np.max(np.abs(getattr(flow, name) - getattr(tight, name))) <= 1e-7, name
    assert flow.pressure == pytest.approx(tight.pressure, rel=1e-6)


@pytest.mark.parametrize("kwargs, word", [
    (dict(max_nodes=0), "max_nodes"), (dict(rtol=1e3), "rtol"), (dict(save_every=float("nan")), "save_every"),
    (dict(n_intervals=None), "n_intervals"), (dict(furrow_stop=1.5), "furrow_stop"),
])
def test_more_bad_arguments_raise_naming_them(kwargs, word):
    with pytest.raises(ValueError, match=word):
        simulate(dt=1e-3, t_end=2e-3, **kwargs)
