"""Linearly implicit integrators of the 3D model (issue 7): order in Δt, stability, accuracy."""

from __future__ import annotations

import functools

import numpy as np
import pytest

import cortex
from cortex import integrators

IMPLICIT = ("linearly-implicit", "implicit-midpoint", "bdf2")


Y20 = {"modes": [[2, 0, 1.0]]}  # ζ = 1 + Y_20 (scene sphere-harmonics, ζ_0 = 1)


@functools.lru_cache(maxsize=None)
def _y20_points(integrator, dt, volume_correction=True):
    ds = cortex.simulate({"scene": "sphere-harmonics", "mesh": {"n_nodes": 162}, "active": Y20,
                          "time": {"dt": dt, "t_end": 0.2, "integrator": integrator, "save_every": 10000,
                                   "volume_correction": volume_correction}})
    assert ds.attrs["status"] == "completed", ds.attrs["status_message"]
    return np.array(ds["position"][-1])


@functools.lru_cache(maxsize=None)
def _furrow(integrator, dt, volume_correction=True, n_nodes=642, t_end=0.5):
    return cortex.simulate({"scene": "furrow", "mesh": {"n_nodes": n_nodes},
                            "time": {"dt": dt, "t_end": t_end, "integrator": integrator, "save_every": 10000,
                                     "volume_correction": volume_correction}})


@pytest.mark.parametrize("integrator", IMPLICIT)
def test_order_in_dt_on_the_deforming_sphere(integrator):
    """ζ = 1 + Y_20, 162 nodes, t = 0.2; error(Δt) = max |X_Δt − X_Δt/2| for Δt = 0.04, 0.02, 0.01.

    Measured slopes: 0.92 (linearly-implicit), 2.09 (implicit-midpoint), 2.04 (bdf2)."""
    dts = [0.04 / 2**k for k in range(4)]
    points = [_y20_points(integrator, dt) for dt in dts]
    errors = [np.abs(points[k] - points[k + 1]).max() for k in range(3)]
    slope = np.polyfit(np.log(dts[:3]), np.log(errors), 1)[0]
    order = integrators.get(integrator).order
    assert order - 0.2 < slope < order + 0.3, (slope, errors)


@functools.lru_cache(maxsize=None)
def _y20_drift(integrator, dt, volume_correction):
    ds = cortex.simulate({"scene": "sphere-harmonics", "mesh": {"n_nodes": 162}, "active": Y20,
                          "time": {"dt": dt, "t_end": 0.2, "integrator": integrator, "save_every": 10000,
                                   "volume_correction": volume_correction}})
    return float(ds["volume_drift"][-1])


def test_volume_constraint_of_the_move():
    """bdf2 on the Y_20 sphere, drift at t = 0.2 for Δt = 0.04 … 0.005.  Measured with the volume
    row of the move: −2.3e-6, −2.8e-7, −3.5e-8, −4.3e-9 (third order, no accumulation); with
    ∮v^n dS = 0: 4.1e-5, −3.9e-5, −6.1e-5, −6.7e-5 (the O(h²) mismatch of node areas and the
    polyhedral volume, plus O(Δt))."""
    dts = [0.04 / 2**k for k in range(4)]
    exact = [abs(_y20_drift("bdf2", dt, True)) for dt in dts]
    plain = [abs(_y20_drift("bdf2", dt, False)) for dt in dts]
    assert exact[0] < 5e-6
    assert all(a / b > 6 for a, b in zip(exact, exact[1:]))
    assert plain[-1] > 3e-5 > 100 * exact[-1]
    # the volume row changes the trajectory by less than the scheme's own error
    with_row, without = _y20_points("bdf2", dts[2], True), _y20_points("bdf2", dts[2], False)
    assert np.abs(with_row - without).max() < np.abs(with_row - _y20_points("bdf2", dts[3], True)).max()


@pytest.mark.slow
def test_furrow_at_ten_times_the_explicit_limit():
    """642-node furrow (explicit limit ≈ 2.7e-3): bdf2 at Δt = 1/36 (10×) to t = 0.5 stays smooth,
    matches explicit Euler at Δt = 2e-3 within 0.1 % and keeps the volume within 1e-4."""
    ref = _furrow("explicit-euler", 2e-3)
    ds = _furrow("bdf2", 1 / 36)
    assert ds.attrs["status"] == "completed", ds.attrs["status_message"]
    assert float(ds["time"][-1]) == pytest.approx(0.5)
    assert float(ds["grid_mode"].max()) < 0.2
    rf, rf_ref = float(ds["furrow_radius"][-1]), float(ref["furrow_radius"][-1])
    assert abs(rf / rf_ref - 1) < 1e-3
    assert float(np.abs(ds["volume_drift"]).max()) < 1e-4  # measured 1.9e-5 (start transient)
    assert abs(float(ds["volume_drift"][-1])) < 1e-5


def test_bad_arguments():
    with pytest.raises(ValueError, match="volume_correction"):
        cortex.simulate({"scene": "furrow", "mesh": {"n_nodes": 162}, "time": {"volume_correction": "yes"}})
    with pytest.raises(ValueError, match="volume_correction"):
        integrators.get("bdf2")({"time": {"volume_correction": 1}})
    ds = cortex.simulate({"scene": "sphere-harmonics", "mesh": {"n_nodes": 162}, "physics": {"fixed_shape": True},
                          "time": {"integrator": "bdf2"}})
    assert ds.attrs["status"] == "failed" and "fixed_shape" in ds.attrs["status_message"]
