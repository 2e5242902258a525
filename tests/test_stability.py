"""The largest stable time step by bisection and its linear estimate (issue 11, items 1 and 4)."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from cortex import stability
from cortex.stability import max_stable_dt

PNG = b"\x89PNG\r\n\x1a\n"


@functools.lru_cache(maxsize=None)
def explicit_162():
    return max_stable_dt({"mesh": {"n_nodes": 162}, "time": {"integrator": "explicit-euler", "dt": 2e-3}},
                         t_end=0.1, rtol=0.2, min_steps=3, linear=True)  # trials up to 0.033


def test_bisection_brackets_the_explicit_limit():
    ds = explicit_162()
    lo, hi = ds.attrs["dt_max"], ds.attrs["dt_unstable"]
    assert ds.attrs["bracketed"] == 1 and hi / lo - 1 <= 0.2
    # the explicit limit at 162 nodes: 4x that of 642 nodes (2.7e-3, MODEL.md §4), h^2 scaling
    assert 6e-3 < lo < hi < 2.5e-2
    stable = ds.outcome.values == "stable"
    assert np.all(ds.dt.values[stable] <= lo) and np.all(ds.dt.values[~stable] >= hi)
    assert set(ds.reason.values[~stable]) == {"grid_mode"}
    assert np.all(ds.failure_time.values[~stable] < 0.1) and np.all(np.isnan(ds.failure_time.values[stable]))
    assert ds.attrs["integrator"] == "explicit-euler" and ds.attrs["n_nodes"] == 162


def test_bdf2_is_stable_far_above_the_explicit_limit():
    limit = explicit_162().attrs["dt_max"]
    ds = max_stable_dt({"mesh": {"n_nodes": 162}, "time": {"integrator": "bdf2", "dt": 4 * limit}},
                       t_end=0.1, max_trials=2)
    assert ds.outcome.values[0] == "stable"


def test_trials_stop_at_the_cap():
    """No trial above t_end/min_steps: stable there is the answer (not a 2-step 'stable' run)."""
    ds = max_stable_dt({"mesh": {"n_nodes": 42}, "time": {"integrator": "bdf2", "dt": 0.01}},
                       t_end=0.1, min_steps=5)
    assert ds.dt.values.tolist() == [0.01, 0.02] and ds.attrs["dt_cap"] == pytest.approx(0.02)
    assert np.isnan(ds.attrs["dt_unstable"]) and ds.attrs["bracketed"] == 0
    assert stability.cell_reason(ds) == "stable at every trial (largest dt 0.02 = the cap t_end/min_steps)"


def test_a_completed_run_that_diverged_is_unstable():
    """With a bending viscosity the fastest-growing explicit mode is not grid-scale: the run's
    grid_mode limit misses it and the run completes (642 nodes, η_cb = 1e-3, Δt = 0.032: max|v^n|
    more than twice the Δt = 4e-3 run's from t = 0.192, its furrow turning back); the bisection
    calls it unstable ("diverged").  Without the check it would count as stable."""
    cfg = {"mesh": {"n_nodes": 642}, "physics": {"eta_cb": 1e-3}, "time": {"integrator": "explicit-euler", "dt": 4e-3}}
    on = max_stable_dt(cfg, t_end=0.2, growth=8, max_trials=2, min_steps=4)
    assert on.dt.values.tolist() == [4e-3, 0.032]
    assert on.outcome.values.tolist() == ["stable", "unstable"] and on.status.values.tolist() == ["completed"] * 2
    assert on.reason.values[1] == "diverged" and on.failure_time.values[1] == pytest.approx(0.192)
    assert stability.cell_reason(on) == "diverged at t = 0.192 (bracket not closed)"
    off = max_stable_dt(cfg, t_end=0.2, growth=8, max_trials=2, min_steps=4, divergence=None)
    assert off.outcome.values.tolist() == ["stable", "stable"]


def test_bad_arguments():
    with pytest.raises(ValueError, match="growth"):
        max_stable_dt({}, growth=1.0)
    with pytest.raises(ValueError, match="max_trials"):
        max_stable_dt({}, max_trials=1)
    with pytest.raises(ValueError, match="min_steps"):
        max_stable_dt({}, min_steps=0)
    with pytest.raises(ValueError, match="divergence"):
        max_stable_dt({}, divergence=1.0)
    with pytest.raises(ValueError, match="time.dt"):
        max_stable_dt({"time": {"dt": -1}})


def test_linear_estimate_against_the_bisection():
    """The linear estimate on the initial shape overestimates the explicit limit: the furrow's
    spectrum stiffens as it forms (λ_max −100 at t = 0 on 162 nodes, −130…−145 later); on the
    shape at t_end it is near the bracket.  Measured (162 nodes, t_end 0.1, rtol 0.2):
    dt_linear = 0.0200, bracket [0.01345, 0.016] (ratio dt_max/dt_linear 0.67), on the shape at
    t_end 0.0113 (ratio 1.19); at t_end 0.3 (rtol 0.15): 0.56, 0.66, 0.64 at 162, 642, 2562 nodes."""
    ds = explicit_162()
    lo, hi, lin, lin_end = (ds.attrs[k] for k in ("dt_max", "dt_unstable", "dt_linear", "dt_linear_end"))
    assert lin == pytest.approx(0.0200, rel=0.02)  # λ_max ≈ −100: −2/λ
    assert ds.attrs["lambda_max"] == pytest.approx(-99.8, rel=0.02)
    assert 0.6 < lo / lin < hi / lin < 0.9  # initial-shape estimate: 1.1–1.7x the measured limit
    assert lo / 1.3 < lin_end < hi * 1.3  # on the shape at t_end: within 30 % of the bracket
    assert ds.attrs["dt_ratio"] == pytest.approx(lo / lin)
    # explicit Euler's amplification at the tried steps, from the same eigenvalues: < 1 at both
    assert ds.attrs["amplification_dt_max"] < ds.attrs["amplification_dt_unstable"] < 1.0
    assert ds["eigenvalue_real"].dims == ("shape", "eigenvalue") and ds.sizes["eigenvalue"] == 4


@pytest.mark.slow
def test_linear_estimate_predicts_the_early_limit():
    """Over a short horizon (t_end = 0.05, before the furrow stiffens the spectrum) the linear
    estimate on the initial shape is the explicit limit within 12 %: measured at 642 nodes,
    η_cb = 0, dt_linear = 5.00e-3 (λ_max = −400) against the bracket [4.50e-3, 4.89e-3]
    (ratios 0.90, 0.98); to t_end = 0.3 the same mesh gives [3.36e-3, 3.67e-3] (ratio 0.67)."""
    ds = max_stable_dt({"mesh": {"n_nodes": 642}, "physics": {"eta_cb": 0.0},
                        "time": {"integrator": "explicit-euler", "dt": 2e-3}},
                       t_end=0.05, growth=1.5, rtol=0.1, min_steps=4, linear=True)
    lo, hi, lin = ds.attrs["dt_max"], ds.attrs["dt_unstable"], ds.attrs["dt_linear"]
    assert ds.attrs["bracketed"] == 1 and lin == pytest.approx(5.0e-3, rel=0.02)
    assert 0.85 < lo / lin < hi / lin < 1.0  # the estimate is just above the measured limit
    assert set(ds.reason.values[ds.outcome.values == "unstable"]) == {"grid_mode"}


def test_linear_spectrum_matches_the_dense_jacobian():
    """Arnoldi on the finite-difference products against the eigenvalues of the whole Jacobian
    (one finite-difference column per node, 42 nodes, numpy.linalg.eigvals)."""
    from cortex import config as config_mod
    from cortex.dynamics import SurfaceModel

    cfg = config_mod.resolve({"mesh": {"n_nodes": 42}, "physics": {"eta_cb": 0.0}})
    values, info = stability.linear_spectrum(cfg, k=3, tol=1e-6)
    assert info["converged"] and info["products"] > 3
    model = SurfaceModel(cfg)
    model.solver_reuse["krylov"] = False
    state = model.initial_state()
    x0 = state.mesh.points
    flow = model.solve(state, model.build(state))
    n0, r0 = flow.geometry.normal, flow.normal_velocity
    eps = 1e-6
    jac = np.empty((42, 42))
    for j in range(42):
        moved = model.moved_to(state, x0 + eps * np.eye(42)[j][:, None] * n0, 0.0)
        f = model.solve(moved, model.build(moved))
        jac[:, j] = (f.normal_velocity * np.einsum("ni,ni->n", f.geometry.normal, n0) - r0) / eps
    dense = np.linalg.eigvals(jac)
    top = np.sort(np.abs(dense))[::-1][:3]
    np.testing.assert_allclose(np.sort(np.abs(values))[::-1], top, rtol=1e-3)
    assert stability.explicit_limit(values) == pytest.approx(stability.explicit_limit(dense), rel=1e-3)


@pytest.mark.parametrize("integrator", sorted(stability.AMPLIFICATION))
def test_amplification_factors_match_the_recurrences(integrator):
    """|R(z)| of each scheme against the growth rate of its own recurrence on y' = λy: the norm of
    the state (y_k, y_{k−1}) over the last 1000 of 2000 steps (bounded oscillation: rtol 2e-3)."""
    for z in (-0.3, -1.9, -2.1, -10.0, -3.0 + 2.0j, 0.3):  # not -0.5: bdf2's double root
        y_old, y = 1.0 + 0j, 1.0 + 0j
        if integrator == "explicit-euler":
            step = lambda y, y_old: (1 + z) * y  # noqa: E731
        elif integrator == "linearly-implicit":
            step = lambda y, y_old: y / (1 - z)  # noqa: E731
        elif integrator == "implicit-midpoint":
            step = lambda y, y_old: y * (1 + z / 2) / (1 - z / 2)  # noqa: E731
        else:  # (3 y+ − 4 y + y−) / 2 = z y+
            step = lambda y, y_old: (4 * y - y_old) / (3 - 2 * z)  # noqa: E731
        y = y_old * 0.9 if integrator == "bdf2" else y  # a start that excites both bdf2 roots
        logs, total = [], 0.0
        for _ in range(2000):
            y_old, y = y, step(y, y_old)
            scale = np.hypot(abs(y), abs(y_old))  # renormalised: no overflow, the log of the growth kept
            total += np.log(scale)
            y_old, y = y_old / scale, y / scale
            logs.append(total)
        rate = np.exp((logs[-1] - logs[999]) / 1000)
        assert stability.amplification([z], 1.0, integrator) == pytest.approx(rate, rel=2e-3), z
    assert stability.explicit_limit([-50.0, -3.0 + 40j]) == pytest.approx(6.0 / (9 + 1600))


def test_cli_stability_writes_the_cell(tmp_path, capsys):
    from cortex.cli import main
    from cortex.io import load_dataset

    config = tmp_path / "run.yaml"
    config.write_text("mesh: {n_nodes: 42}\ntime: {integrator: explicit-euler, dt: 0.01}\n")
    out = tmp_path / "cell.nc"
    assert main(["stability", str(config), "-o", str(out), "--t-end", "0.05", "--max-trials", "3", "--quiet",
                 "--no-linear"]) == 0
    ds = load_dataset(out)
    assert ds.sizes["trial"] <= 3 and ds.attrs["n_nodes"] == 42 and "dt_linear" not in ds.attrs
    assert "wrote" in capsys.readouterr().err


@pytest.mark.parametrize("args, message", [
    (["--rtol", "0"], "error: --rtol must be > 0, got 0.0"),
    (["--growth", "1"], "error: --growth must be > 1, got 1.0"),
    (["--max-trials", "1"], "error: --max-trials must be >= 2, got 1"),
    (["--min-steps", "0"], "error: --min-steps must be >= 1, got 0"),
    (["--divergence", "0.5"], "error: --divergence must be > 1 (or 0: off), got 0.5"),
    (["--t-end", "-1"], "error: --t-end must be > 0, got -1.0"),
    (["--set", "time.dt=-3"], "error: time.dt: must be > 0, got -3"),
    (["--set", "model=axisymmetric"], "error: model: the linear estimate needs the 3d model, got 'axisymmetric'"),
    (["--set", "physics.fixed_shape=true"], "error: physics.fixed_shape: a fixed shape has no time-step limit"),
    (["-o", "/nonexistent/folder/cell.nc"], "error: -o /nonexistent/folder/cell.nc: folder"),
])
def test_cli_stability_refuses_bad_input_in_one_line(tmp_path, capsys, args, message):
    from cortex.cli import main

    config = tmp_path / "run.yaml"
    config.write_text("mesh: {n_nodes: 42}\ntime: {integrator: explicit-euler, dt: 0.01}\n")
    out = ["-o", str(tmp_path / "cell.nc")] if "-o" not in args else []
    assert main(["stability", str(config), *out, *args]) == 2
    lines = capsys.readouterr().err.splitlines()
    # one error line, last; before it at most one-line warnings (model=axisymmetric: the config's
    # mesh.n_nodes is ignored)
    assert lines and lines[-1].startswith(message), lines
    assert all(line.startswith("warning: ") for line in lines[:-1]), lines
    assert not (tmp_path / "cell.nc").exists()


def test_gather_table_and_map(tmp_path):
    """Cells of two integrators gathered into one Dataset / table, and the map drawn from it."""
    from cortex import plotting
    from cortex.io import load_dataset, save_dataset

    paths = []
    for integrator, dt in (("explicit-euler", 0.02), ("bdf2", 0.02)):
        ds = max_stable_dt({"mesh": {"n_nodes": 42}, "time": {"integrator": integrator, "dt": dt}},
                           t_end=0.05, max_trials=3, linear=True, linear_options={"k": 2})
        paths.append(save_dataset(ds, tmp_path / f"{integrator}.nc"))
    cells = stability.gather(paths)
    table = stability.cell_table(cells)
    assert table["integrator"].tolist() == ["bdf2", "explicit-euler"] and len(table) == 2
    assert list(table.columns) == list(stability.TABLE_COLUMNS)
    for k, path in enumerate(sorted(paths, key=lambda p: "explicit" in str(p))):
        cell = load_dataset(path)
        assert table["dt_max"].iloc[k] == pytest.approx(cell.attrs["dt_max"], nan_ok=True)
        assert table["cell_reason"].iloc[k] == stability.cell_reason(cell)
        n = cell.sizes["trial"]
        np.testing.assert_array_equal(cells["trial_dt"].values[k, :n], cell["dt"].values)
    # both linear estimates are the same shape's: the same explicit limit whatever the integrator
    assert table["dt_linear"].iloc[0] == pytest.approx(table["dt_linear"].iloc[1], rel=1e-6)
    png = plotting.plot_stability_map(cells, tmp_path / "map.png")
    assert Path(png).read_bytes()[:8] == PNG and Path(png).stat().st_size > 10_000
    with pytest.raises(ValueError, match="paths"):
        stability.gather([])


def test_viscosity_ratio_figure(tmp_path):
    from cortex import plotting
    from cortex.io import save_dataset
    from cortex.validation import aggregate_validation, validate_case

    paths = [save_dataset(validate_case(42, "collocation", mode, ratio), tmp_path / f"{mode}{ratio}.nc")
             for mode in ("fixed", "deformable") for ratio in (1.0, 100.0)]
    png = plotting.plot_viscosity_ratio(aggregate_validation(paths), tmp_path / "ratio.png")
    assert Path(png).read_bytes()[:8] == PNG and Path(png).stat().st_size > 10_000
