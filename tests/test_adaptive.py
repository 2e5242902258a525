"""time.adaptive: the step controller of the simulation layer and the integrators' error estimates."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import deterministic, interrupted_and_resumed

from cortex import config
from cortex.simulation import simulate


def furrow_1d(**time):
    return simulate({"scene": "furrow", "model": "axisymmetric",
                     "time": {"integrator": "rosenbrock2", "t_end": 0.5, "furrow_stop": 0, **time}})


def test_adaptive_is_refused_for_an_integrator_without_an_error_estimate():
    with pytest.raises(config.ConfigError) as err:
        config.resolve({"mesh": {"n_nodes": 162}, "time": {"integrator": "linearly-implicit", "adaptive": True}})
    assert str(err.value) == ("time.adaptive: the linearly-implicit integrator has no error estimate on the 3d "
                              "model (adaptive steps with: explicit-euler, bdf2)")


def test_adaptive_rosenbrock2_error_follows_the_tolerance():
    """1D furrow to t = 0.5 against a fixed step 8x below the adaptive steps: the error falls with
    the tolerance and stays below it (measured 4.4e-6 at tol 1e-3, 4.5e-7 at 1e-4)."""
    ref = float(furrow_1d(dt=2.5e-4).furrow_radius[-1])
    errors, steps = [], []
    for tol in (1e-3, 1e-4):
        ds = furrow_1d(dt=1e-3, adaptive=True, tolerance=tol)
        assert ds.attrs["status"] == "completed" and float(ds.time[-1]) == pytest.approx(0.5, abs=1e-12)
        errors.append(abs(float(ds.furrow_radius[-1]) - ref))
        steps.append(ds.sizes["time"])
        assert np.nanmax(ds.error_estimate) <= tol
    assert errors[1] < errors[0] < 1e-3
    assert steps[1] > steps[0]


def test_adaptive_explicit_euler_stays_stable_above_the_fixed_step_limit():
    """162 nodes: a fixed Δt of 0.03 is unstable (limit 1.35e-2 .. 1.6e-2); starting there, the
    controller's rejections keep the run stable and on the small-step trajectory, with steps
    beyond the fixed-step limit once the flow is smooth (measured: 29 steps, 6 rejected, largest
    Δt 0.023, furrow radius −2.2e-3 from Δt = 1e-3)."""
    base = {"scene": "furrow", "mesh": {"n_nodes": 162}, "time": {"integrator": "explicit-euler", "t_end": 0.3}}
    fixed = simulate({**base, "time": {**base["time"], "dt": 0.03}})
    assert fixed.attrs["status"] == "unstable"
    ref = simulate({**base, "time": {**base["time"], "dt": 1e-3}})
    ds = simulate({**base, "time": {**base["time"], "dt": 0.03, "adaptive": True, "tolerance": 1e-3}})
    assert ds.attrs["status"] == "completed"
    assert int(ds.rejected_steps.sum()) >= 1 and ds.sizes["time"] < ref.sizes["time"] / 5
    assert np.nanmax(ds.dt) > 1.6e-2
    assert float(ds.furrow_radius[-1]) == pytest.approx(float(ref.furrow_radius[-1]), rel=3e-3)
    # from Δt = t_end (a fixed step of 0.3 wrecks the mesh: stopped, triangle_quality): 8 rejections
    wild = simulate({**base, "time": {**base["time"], "dt": 0.3, "adaptive": True, "tolerance": 1e-3}})
    assert wild.attrs["status"] == "completed" and int(wild.rejected_steps.sum()) >= 3
    assert float(wild.furrow_radius[-1]) == pytest.approx(float(ref.furrow_radius[-1]), rel=3e-3)


def test_adaptive_bdf2_keeps_its_accuracy_with_variable_steps():
    """642 nodes, t = 0.3: bdf2 with a varying step against explicit Euler at Δt = 5e-4."""
    base = {"scene": "furrow", "mesh": {"n_nodes": 642}, "time": {"t_end": 0.3}}
    ref = simulate({**base, "time": {**base["time"], "integrator": "explicit-euler", "dt": 5e-4}})
    ds = simulate({**base, "time": {**base["time"], "integrator": "bdf2", "dt": 2e-3, "adaptive": True,
                                    "tolerance": 1e-4}})
    assert ds.attrs["status"] == "completed"
    dt = ds.dt.values[:-1]
    assert dt.max() > 2 * dt.min()  # the step did vary
    assert float(ds.furrow_radius[-1]) == pytest.approx(float(ref.furrow_radius[-1]), rel=1e-3)
    assert abs(float(ds.volume_drift[-1])) < 1e-4


def test_adaptive_resume_repeats_the_uninterrupted_run(tmp_path):
    resolved = config.resolve({"mesh": {"n_nodes": 162}, "output": {"checkpoint_every": 4},
                               "time": {"integrator": "explicit-euler", "dt": 0.02, "t_end": 0.2, "adaptive": True,
                                        "tolerance": 1e-3}})
    full, resumed = interrupted_and_resumed(resolved, tmp_path, 6)
    assert resumed.attrs["resumed_from_step"] == 4
    assert deterministic(resumed).drop_attrs().identical(deterministic(full).drop_attrs())


def test_the_last_step_lands_on_t_end_without_a_sliver():
    """10 steps of 0.03 (1 − 1e-5) leave 3e-6 of t_end = 0.3: merged into the 10th step, not an 11th
    step of 1e-4 Δt (whose flow, with an implicit scheme, is meaningless)."""
    dt = 0.03 * (1 - 1e-5)
    ds = simulate({"mesh": {"n_nodes": 42}, "time": {"integrator": "explicit-euler", "dt": dt, "t_end": 0.3}})
    t = ds.time.values
    assert t.size == 11 and t[-1] == pytest.approx(0.3, abs=1e-15)
    assert np.diff(t)[-1] == pytest.approx(0.3 - 9 * dt, rel=1e-9)  # = dt + 3e-6
