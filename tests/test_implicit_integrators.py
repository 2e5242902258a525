"""Linearly implicit integrators of the 3D model (issue 7): order in Δt, stability, accuracy."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from cortex import dynamics, integrators

IMPLICIT = ("linearly-implicit", "implicit-midpoint", "bdf2")


def _config(n_nodes, integrator, dt, t_end, active, volume_correction=False, eta_cb=1e-6):
    return {"model": "3d", "mesh": {"n_nodes": n_nodes},
            "physics": {"eta_s": 1.0, "eta_b": 1.0, "eta_cb": eta_cb, "friction": 0.0, "fixed_shape": False},
            "solver": {"method": "collocation"}, "active": active,
            "time": {"dt": dt, "t_end": t_end, "integrator": integrator, "volume_correction": volume_correction}}


def _trajectory(config):
    """Final state of a run driven by the integrator's solve/advance (the simulation loop's pieces)."""
    model = dynamics.SurfaceModel(config)
    integ = integrators.get(config["time"]["integrator"])(config)
    dt, t_end = config["time"]["dt"], config["time"]["t_end"]
    state, history = model.initial_state(), {}
    for _ in range(int(round(t_end / dt))):
        solution = integ.solve(model, state, dt, history)
        assert np.all(np.isfinite(solution.velocity))
        state = integ.advance(model, state, solution, dt, history)
    return state


Y20 = {"zeta0": 1.0, "zeta_hat": 0.0, "modes": [[2, 0, 1.0]], "axis": [0, 0, 1]}
FURROW = {"zeta0": 1.0, "zeta_hat": 9.0, "sigma": 10.0, "p": 2.0, "axis": [0, 0, 1]}


@functools.lru_cache(maxsize=None)
def _y20_points(integrator, dt, volume_correction=False):
    return np.array(_trajectory(_config(162, integrator, dt, 0.2, Y20, volume_correction)).mesh.points)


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


def test_volume_correction_conserves_volume_and_keeps_the_order():
    dts = [0.04 / 2**k for k in range(4)]
    points = [_y20_points("bdf2", dt, True) for dt in dts]
    m0 = dynamics.SurfaceModel(_config(162, "bdf2", 0.04, 0.2, Y20)).mesh0
    for p in points:
        assert abs(m0.moved(p).volume / m0.volume - 1) < 1e-12
    errors = [np.abs(points[k] - points[k + 1]).max() for k in range(3)]
    assert 1.8 < np.polyfit(np.log(dts[:3]), np.log(errors), 1)[0] < 2.3
    # the corrected trajectory stays within the scheme's own error of the uncorrected one
    assert np.abs(points[2] - _y20_points("bdf2", dts[2])).max() < 0.2 * np.abs(points[1] - points[2]).max() + 1e-4


def test_bad_arguments():
    with pytest.raises(ValueError, match="volume_correction"):
        integrators.get("bdf2")(_config(162, "bdf2", 0.01, 0.1, Y20, volume_correction="yes"))
    cfg = _config(162, "bdf2", 0.01, 0.01, Y20)
    cfg["physics"]["fixed_shape"] = True
    model = dynamics.SurfaceModel(cfg)
    with pytest.raises(ValueError, match="fixed_shape"):
        integrators.get("bdf2")(cfg).solve(model, model.initial_state(), 0.01, {})
