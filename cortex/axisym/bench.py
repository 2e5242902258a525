"""Benchmark of the axisymmetric solver and its integrators (``cortex bench axisym``).

Each timing is the median of ``repeats`` runs (wall time; the process CPU time is
reported beside it, the machine being shared):

* ``solve_warm`` / ``solve_warm_bvp``: one instantaneous solve on the furrowed shape of the
  zeta_hat = 9 run at furrow radius 0.5 R, on the previous step's mesh (as in time
  stepping), by the linear banded collocation and by solve_bvp (warm-started from the
  previous solution); target <= 20 ms;
* ``solve_cold`` / ``solve_cold_bvp``: the same solve from the knots (no target);
* ``traj <integrator> dt=<dt>``: the whole furrow, zeta_hat = 9, until the furrow radius
  reaches 0.3 R, through :func:`cortex.axisym.simulate`; with, per row, the largest relative
  furrow-radius error over REFERENCE.md's tabulated times against its published column and
  against its independent column (the dt -> 0 limit of this model, which agrees with that
  column to 1.2e-6: Richardson extrapolation of ROS2 at dt = 1.25e-3 and 6.25e-4), and the
  volume drift. Targets: explicit Euler at dt = 1e-3 <= 5 s (issue 10; 20 s before, with
  solve_bvp, the ``traj explicit-euler/solve_bvp`` row); the 1D target of issue 7 (error
  <= 1e-4, drift <= 1e-5) in <= 10 s.
"""

from __future__ import annotations

import csv
import statistics
import time
from pathlib import Path


from .evolve import simulate
from .model import furrow_tension
from .shape import sphere
from .solve import solve_flow
from .update import advance_shape

__all__ = ["bench_axisym", "furrowed_state", "REFERENCE_PUBLISHED", "REFERENCE_LIMIT", "TRAJECTORIES"]

#: REFERENCE.md, zeta_hat = 9: furrow radius at t, dt -> 0, published code and independent re-derivation
REFERENCE_PUBLISHED = {0.1: 0.869041, 0.2: 0.808709, 0.5: 0.698742, 1.0: 0.580732, 1.5: 0.485865, 2.0: 0.398767,
                       2.5: 0.316517}
REFERENCE_LIMIT = {0.1: 0.869042, 0.2: 0.808710, 0.5: 0.698743, 1.0: 0.580726, 1.5: 0.485828, 2.0: 0.398743,
                   2.5: 0.316554}

#: (label, simulate keyword arguments, target wall time in s or None)
TRAJECTORIES = (
    ("traj explicit-euler dt=1e-3", dict(integrator="explicit-euler", dt=1e-3), 5.0),
    ("traj explicit-euler/solve_bvp dt=1e-3", dict(integrator="explicit-euler", dt=1e-3, bvp_method="solve_bvp"),
     None),
    ("traj linearly-implicit dt=2.5e-3", dict(integrator="linearly-implicit", dt=2.5e-3), None),
    ("traj rosenbrock2 dt=1e-2", dict(integrator="rosenbrock2", dt=1e-2), None),
    ("traj rosenbrock2 dt=5e-3", dict(integrator="rosenbrock2", dt=5e-3), None),
    ("traj rosenbrock2 dt=1/300", dict(integrator="rosenbrock2", dt=1 / 300), None),
    ("traj rosenbrock2+vc dt=1/300", dict(integrator="rosenbrock2", dt=1 / 300, volume_correction=True), 10.0),
    ("traj rosenbrock2 dt=2.5e-3", dict(integrator="rosenbrock2", dt=2.5e-3), 10.0),
    ("traj rosenbrock2+vc dt=2.5e-3", dict(integrator="rosenbrock2", dt=2.5e-3, volume_correction=True), 10.0),
)

TARGETS_S = {"solve_warm": 0.020, "solve_warm_bvp": 0.020, "solve_cold": None, "solve_cold_bvp": None}


def furrowed_state(zeta_hat: float = 9.0, furrow_radius: float = 0.5, dt: float = 1e-3):
    """Shape, active tension and flow of the explicit furrow run when it first reaches ``furrow_radius``.

    The paper's explicit Euler steps (advance_shape) with the default (linear) solve, each
    started from the previous mesh.
    """
    shape = sphere(1.0, 200)
    zeta = furrow_tension(shape.s, zeta_hat=zeta_hat)
    flow = None
    while True:
        flow = solve_flow(shape, zeta, guess=flow)
        if shape.furrow_radius <= furrow_radius:
            return shape, zeta, flow
        shape, zeta = advance_shape(shape, zeta, flow, dt)


def _median_time(fn, repeats: int) -> tuple[float, list[float], float]:
    times, cpu = [], []
    for _ in range(repeats):
        start, c0 = time.perf_counter(), time.process_time()
        fn()
        times.append(time.perf_counter() - start)
        cpu.append(time.process_time() - c0)
    return statistics.median(times), times, statistics.median(cpu)


def trajectory_errors(ds) -> dict:
    """Largest relative furrow-radius errors of a zeta_hat = 9 run over REFERENCE.md's times, and its drift."""
    out = {}
    for key, ref in (("error_published", REFERENCE_PUBLISHED), ("error_limit", REFERENCE_LIMIT)):
        errs = [abs(float(ds.furrow_radius.sel(time=t, method="nearest")) / r - 1) for t, r in ref.items()
                if t <= float(ds.time[-1]) + 1e-9]
        out[key] = max(errs) if errs else float("nan")
    out["volume_drift"] = float(ds.attrs.get("volume_drift", float("nan")))
    out["final_time"] = float(ds.time[-1])
    out["n_steps"] = int(ds.attrs.get("n_steps", 0))
    out["status"] = f"{ds.attrs['status']}/{ds.attrs['status_reason']}"
    return out


def bench_axisym(repeats: int = 3, csv_path=None, *, verbose: bool = True, trajectories=TRAJECTORIES) -> list[dict]:
    """Time the axisymmetric solver and integrators; returns rows
    (name, median_s, times_s, cpu_s, target_s, meets_target, detail, and for trajectories the errors).

    Prints a table; with ``csv_path`` also writes the rows as CSV.
    """
    if int(repeats) != repeats or repeats < 1:
        raise ValueError(f"repeats: need an integer >= 1, got {repeats!r}")
    shape, zeta, linear_ref = furrowed_state()
    reference = solve_flow(shape, zeta, method="solve_bvp", mesh=linear_ref.mesh)
    rows = []
    for name, fn, detail in (
        ("solve_warm", lambda: solve_flow(shape, zeta, mesh=linear_ref.mesh),
         f"linear banded collocation on the previous mesh ({linear_ref.n_nodes} nodes)"),
        ("solve_warm_bvp", lambda: solve_flow(shape, zeta, guess=reference, method="solve_bvp"),
         f"solve_bvp warm-started ({reference.n_nodes} nodes)"),
        ("solve_cold", lambda: solve_flow(shape, zeta), "linear, from the knots (refinement passes)"),
        ("solve_cold_bvp", lambda: solve_flow(shape, zeta, method="solve_bvp"), "solve_bvp from rest on the knots"),
    ):
        median, times, cpu = _median_time(fn, max(repeats, 5))
        rows.append(dict(name=name, median_s=median, times_s=times, cpu_s=cpu, target_s=TARGETS_S[name],
                         detail=f"furrowed shape R_f={shape.furrow_radius:.3f}: {detail}"))
    for label, kwargs, target in trajectories:
        result = {}

        def run():
            result["ds"] = simulate(zeta_hat=9.0, t_end=5.0, furrow_stop=0.3, save_every=max(1, round(0.1 / kwargs["dt"])),
                                    **kwargs)

        median, times, cpu = _median_time(run, repeats if "solve_bvp" not in label else 1)
        errs = trajectory_errors(result["ds"])
        rows.append(dict(name=label, median_s=median, times_s=times, cpu_s=cpu, target_s=target, **errs,
                         detail=f"{errs['status']} t={errs['final_time']:.4f} ({errs['n_steps']} steps): "
                                f"max rel error {errs['error_limit']:.1e} vs dt->0, {errs['error_published']:.1e} "
                                f"vs published; drift {errs['volume_drift']:.1e}"))
    for row in rows:
        target = row["target_s"]
        row["meets_target"] = None if target is None else bool(row["median_s"] <= target)
    if verbose:
        _print_table(rows, repeats)
    if csv_path is not None:
        _write_csv(rows, csv_path)
    return rows


def _print_table(rows: list[dict], repeats: int) -> None:
    print(f"cortex bench axisym (median of {repeats}; solves median of {max(repeats, 5)}; "
          f"the solve_bvp trajectory once)")
    print(f"{'case':<38} {'median':>10} {'cpu':>9} {'target':>9} {'ok':>4}  detail")
    for row in rows:
        target = "-" if row["target_s"] is None else _fmt(row["target_s"])
        ok = "-" if row["meets_target"] is None else ("yes" if row["meets_target"] else "NO")
        print(f"{row['name']:<38} {_fmt(row['median_s']):>10} {_fmt(row['cpu_s']):>9} {target:>9} {ok:>4}  "
              f"{row['detail']}")


def _fmt(seconds: float) -> str:
    return f"{seconds * 1e3:.1f} ms" if seconds < 1 else f"{seconds:.2f} s"


def _write_csv(rows: list[dict], csv_path) -> None:
    path = Path(csv_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fields = ["name", "median_s", "cpu_s", "target_s", "meets_target", "error_limit", "error_published",
              "volume_drift", "final_time", "n_steps", "times_s", "detail"]
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({**row, "times_s": " ".join(f"{t:.6f}" for t in row["times_s"])})
