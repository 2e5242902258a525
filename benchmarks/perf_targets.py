"""The performance targets of issue 10 in one run: warm furrow step, cold deformable flow solve,
quartic 2-ring fit against the quadratic one (median wall and CPU times, with the load).

Usage: python benchmarks/perf_targets.py [--sizes 2562 10242] [--steps 12] [--repeats 3]
       [--fit-size 642] [--json FILE]

Only uses what every version of cortex since the dynamics issue has (``cortex.bench._furrow_model``
and ``_step``), so that two checkouts can be compared in the same run (ratios, same load):
    PYTHONPATH=/path/to/old python benchmarks/perf_targets.py ; PYTHONPATH=$PWD python benchmarks/perf_targets.py
BLAS single-threaded, as in ``cortex.simulate``; the sparse LU as CORTEX_LU selects (CI: superlu).
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import statistics
import sys
import time


def _load() -> str:
    return "/".join(f"{x:.1f}" for x in os.getloadavg())


def warm_step(n_nodes: int, steps: int, solver: dict | None = None) -> dict:
    """Median wall/CPU time of an explicit-Euler furrow step (geometry, assembly, solve, update),
    the first (cache-building) step excluded; also the mean (refactorisations amortised)."""
    from cortex import config
    from cortex.bench import FURROW_DT, _step
    from cortex.dynamics import SurfaceModel

    dt = FURROW_DT.get(n_nodes, 8e-5 * 10242 / n_nodes)
    cfg = {"scene": "furrow", "mesh": {"n_nodes": n_nodes}, "time": {"dt": dt}}
    if solver:
        cfg["solver"] = dict(solver)
    model = SurfaceModel(config.resolve(cfg))
    reuse: dict = {}
    state, parts = model.initial_state(), []
    for _ in range(steps + 1):
        gc.collect()
        state, info, timing = _step(model, state, dt, reuse)
        parts.append(timing)
    parts = parts[1:]
    out = {k: statistics.median(p[k] for p in parts) for k in parts[0]}
    out["step_mean"] = statistics.fmean(p["step"] for p in parts)
    out["step_cpu_mean"] = statistics.fmean(p["step_cpu"] for p in parts)
    out["lu_fill"] = int(info["lu_fill"])
    stats = reuse.get("stats", {})
    out["factorisations"] = int(stats.get("factorisations", 0))
    out["gmres_mean"] = statistics.fmean(stats.get("iterations") or [0])  # Krylov steps' GMRES iterations
    out["precision"] = info.get("precision", "double")  # of the factors (float32 preconditioner since issue 10)
    return out


def cold_solve(n_nodes: int, repeats: int) -> dict:
    """Median wall/CPU time of a cold deformable flow solve of the furrow's initial state (fresh
    mesh: stencils, ordering, pattern and factorisation all computed)."""
    from cortex.bench import _furrow_model
    from cortex.flow import solve_flow
    from cortex.mesh import Mesh

    model, _ = _furrow_model(n_nodes)
    state = model.initial_state()
    wall, cpu = [], []
    for _ in range(repeats):
        mesh = Mesh(state.mesh.points, state.mesh.faces)
        gc.collect()
        w0, c0 = time.perf_counter(), time.process_time()
        solve_flow(mesh, state.zeta, eta_s=model.eta_s, eta_b=model.eta_b, eta_cb=model.eta_cb)
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    return {"wall": statistics.median(wall), "cpu": statistics.median(cpu)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[2562, 10242])
    parser.add_argument("--steps", type=int, default=12)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--fit-size", type=int, default=642)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    from threadpoolctl import threadpool_limits

    import cortex
    # load every BLAS (numpy's and scipy's OpenBLAS) before limiting them: threadpool_limits only
    # limits the libraries loaded when it is entered (before, scipy's ran on two threads here)
    import cortex.bench
    import cortex.dynamics
    import cortex.flow  # noqa: F401

    rows = {"cortex": os.path.dirname(cortex.__file__), "lu": os.environ.get("CORTEX_LU", "") or "default"}
    with threadpool_limits(limits=1):
        for n in args.sizes:
            rows[f"warm_{n}"] = dict(warm_step(n, args.steps), load=_load())
            rows[f"cold_{n}"] = dict(cold_solve(n, args.repeats), load=_load())
        for label, solver in (("quadratic", None), ("quartic", {"fit_degree": 4, "fit_rings": 2})):
            rows[f"fit_{label}_{args.fit_size}"] = dict(warm_step(args.fit_size, args.steps, solver), load=_load())
    q2, q4 = rows[f"fit_quadratic_{args.fit_size}"], rows[f"fit_quartic_{args.fit_size}"]
    rows["quartic_ratio"] = {"wall": q4["step"] / q2["step"], "cpu": q4["step_cpu"] / q2["step_cpu"],
                             "mean": q4["step_mean"] / q2["step_mean"]}
    print(f"cortex from {rows['cortex']} (LU {rows['lu']})")
    for key, row in rows.items():
        if isinstance(row, dict):
            print(f"  {key:22s} " + "  ".join(f"{k} {v * 1e3:.1f} ms" if isinstance(v, float) and k not in ("wall", "cpu", "mean", "gmres_mean") or key.startswith("cold") and k != "load"
                                            else f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}"
                                            for k, v in row.items()))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
