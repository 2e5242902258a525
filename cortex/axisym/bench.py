"""Benchmark of the axisymmetric solver (``cortex bench axisym``).

Three timings, each the median of ``repeats`` runs:

* ``solve_warm``: one instantaneous solve on the furrowed shape of the
  zeta_hat = 9 run at furrow radius 0.5 R, warm-started from the previous step's
  solution (its mesh and state), as in time stepping; target <= 20 ms;
* ``solve_cold``: the same solve from rest on the knot mesh (no target);
* ``trajectory``: the whole furrow run, zeta_hat = 9, dt = 1e-3 t_a, until the
  furrow radius reaches 0.3 R; target <= 30 s.
"""

from __future__ import annotations

import csv
import statistics
import time
from pathlib import Path

import numpy as np

from .evolve import furrow_tension, simulate
from .shape import sphere
from .update import advance_shape
from .solve import solve_flow

__all__ = ["bench_axisym", "furrowed_state"]

TARGETS_S = {"solve_warm": 0.020, "solve_cold": None, "trajectory": 30.0}


def furrowed_state(zeta_hat: float = 9.0, furrow_radius: float = 0.5, dt: float = 1e-3):
    """Shape, active tension and flow of the furrow run when it first reaches ``furrow_radius``.

    The same stepping as :func:`simulate` (the shape object itself, not re-sampled).
    """
    shape = sphere(1.0, 200)
    zeta = furrow_tension(shape.s, zeta_hat=zeta_hat)
    flow = None
    while True:
        flow = solve_flow(shape, zeta, guess=flow)
        if shape.furrow_radius <= furrow_radius:
            return shape, zeta, flow
        shape, zeta = advance_shape(shape, zeta, flow, dt)


def _median_time(fn, repeats: int) -> tuple[float, list[float]]:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), times


def bench_axisym(repeats: int = 3, csv_path=None, *, verbose: bool = True) -> list[dict]:
    """Time the axisymmetric solver; returns rows (name, median_s, times_s, target_s, meets_target, detail).

    Prints a table; with ``csv_path`` also writes the rows as CSV.
    """
    if int(repeats) != repeats or repeats < 1:
        raise ValueError(f"repeats: need an integer >= 1, got {repeats!r}")
    shape, zeta, reference = furrowed_state()
    warm_median, warm_times = _median_time(lambda: solve_flow(shape, zeta, guess=reference), max(repeats, 5))
    cold_median, cold_times = _median_time(lambda: solve_flow(shape, zeta), repeats)
    result = {}

    def run():
        result["ds"] = simulate(zeta_hat=9.0, dt=1e-3, t_end=5.0, furrow_stop=0.3)

    traj_median, traj_times = _median_time(run, repeats)
    ds = result["ds"]
    rows = [
        dict(name="solve_warm", median_s=warm_median, times_s=warm_times,
             detail=f"furrowed shape R_f={shape.furrow_radius:.3f}, {reference.n_nodes} BVP nodes, "
                    f"rtol={reference.rtol:g} atol={reference.atol:g}"),
        dict(name="solve_cold", median_s=cold_median, times_s=cold_times,
             detail=f"from rest on the {shape.s.size} knots"),
        dict(name="trajectory", median_s=traj_median, times_s=traj_times,
             detail=f"zeta_hat=9 dt=1e-3 to R_f<=0.3: {ds.attrs['n_steps']} steps, "
                    f"t={ds.attrs['final_time']:.4g}, status={ds.attrs['status'].split(':')[0]}, "
                    f"volume drift {ds.attrs['volume_drift']:.2e}, saved-step solve median "
                    f"{1e3 * float(np.median(ds.solve_time.values)):.1f} ms / max "
                    f"{1e3 * float(np.max(ds.solve_time.values)):.1f} ms, up to {int(ds.bvp_nodes.max())} nodes"),
    ]
    for row in rows:
        target = TARGETS_S[row["name"]]
        row["target_s"] = target
        row["meets_target"] = None if target is None else bool(row["median_s"] <= target)
    if verbose:
        _print_table(rows, repeats)
    if csv_path is not None:
        _write_csv(rows, csv_path)
    return rows


def _print_table(rows: list[dict], repeats: int) -> None:
    print(f"cortex bench axisym (median of {repeats}; warm solve median of {max(repeats, 5)})")
    print(f"{'case':<12} {'median':>10} {'target':>9} {'ok':>4}  detail")
    for row in rows:
        target = "-" if row["target_s"] is None else _fmt(row["target_s"])
        ok = "-" if row["meets_target"] is None else ("yes" if row["meets_target"] else "NO")
        print(f"{row['name']:<12} {_fmt(row['median_s']):>10} {target:>9} {ok:>4}  {row['detail']}")


def _fmt(seconds: float) -> str:
    return f"{seconds * 1e3:.1f} ms" if seconds < 1 else f"{seconds:.2f} s"


def _write_csv(rows: list[dict], csv_path) -> None:
    path = Path(csv_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=["name", "median_s", "target_s", "meets_target", "times_s", "detail"])
        writer.writeheader()
        for row in rows:
            writer.writerow({**row, "times_s": " ".join(f"{t:.6f}" for t in row["times_s"])})
