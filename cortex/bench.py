"""Benchmark of the 3D flow solve on icospheres (``cortex bench flow``).

For every mesh size N, method and mode (fixed / deformable sphere) the flow of the exact-sphere
test case (ζ = 1 + l = 2..4 mixture ``random_modes((2, 3, 4), seed=1)``, η_s = η_b = 1) is solved
``repeats`` times from cold — a fresh :class:`cortex.Mesh` each time, so the geometry (local fits,
derivative operators) is recomputed and no mesh cache survives — and the MEDIAN of the
geometry / assembly / solve / total wall times is recorded, with the number of unknowns, the
non-zeros of the sparse matrix and of its LU factors, the relative errors E_2, E_∞ against the
exact solution (MODEL.md §3) and the peak memory.

Memory: SuperLU allocates in C, which ``tracemalloc`` does not see, so each (N, method, mode)
cell runs in its own freshly *spawned* child process and reports its resident-set high-water
mark (``ru_maxrss``): ``rss_base_mib`` after the imports and the mesh, ``rss_peak_mib`` after the
solves, and their difference ``rss_solve_mib`` (the memory the solve needed on top).
"""

from __future__ import annotations

import csv
import gc
import math
import numbers
import os
import statistics
import sys
import time

from cortex import checks
from cortex.io import atomic_output

__all__ = ["bench_flow", "bench_furrow", "DEFAULT_SIZES", "LARGE_SIZE", "MODES", "FIELDS", "format_table"]

DEFAULT_SIZES = (162, 642, 2562, 10242)
LARGE_SIZE = 40962
MODES = ("fixed", "deformable")
ZETA0 = 1.0
MODE_SEED = 1

FIELDS = [
    "n_nodes", "method", "mode", "repeats", "unknowns", "nnz", "lu_fill",
    "geometry_s", "assembly_s", "solve_s", "total_s",
    "rss_base_mib", "rss_peak_mib", "rss_solve_mib",
    "E2", "Einf", "residual", "pressure", "pressure_exact", "eta_cb", "error",
]


def _maxrss_mib() -> float:
    """This process's resident-set high-water mark in MiB (ru_maxrss: KiB on Linux, bytes on macOS)."""
    import resource

    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / 2**20 if sys.platform == "darwin" else rss / 2**10


def _run_cell(n_nodes: int, method: str, mode: str, repeats: int, eta_cb: float) -> dict:
    """One (N, method, mode) cell; meant to run in a fresh child process (see module docstring)."""
    from cortex import exact
    from cortex.flow import solve_flow
    from cortex.mesh import Mesh, icosphere

    base = icosphere(n_nodes)
    zeta, v_exact, p_exact = exact.sphere_test_case(base.points, mode == "fixed", 1.0, 1.0, eta_cb, MODE_SEED, ZETA0)
    rss_base = _maxrss_mib()
    times = {"geometry": [], "assembly": [], "solve": [], "total": []}
    flow = None
    for _ in range(repeats):
        mesh = Mesh(base.points, base.faces)  # fresh object: no cached rings/areas, geometry recomputed
        del flow  # free the previous result (and its reference cycles) before the next solve,
        gc.collect()  # so that the high-water mark is one solve's, not several
        t0 = time.perf_counter()
        flow = solve_flow(mesh, zeta, eta_s=1.0, eta_b=1.0, eta_cb=eta_cb,
                          fixed_shape=(mode == "fixed"), method=method)
        times["total"].append(time.perf_counter() - t0)
        for key in ("geometry", "assembly", "solve"):
            times[key].append(float(flow.timings[key]))
    rss_peak = _maxrss_mib()
    e2, einf = exact.error_norms(flow.velocity, v_exact, base.node_areas)
    row = dict(
        n_nodes=int(n_nodes), method=method, mode=mode, repeats=int(repeats),
        unknowns=int(flow.info["size"]), nnz=int(flow.info["nnz"]), lu_fill=int(flow.info["lu_fill"]),
        rss_base_mib=rss_base, rss_peak_mib=rss_peak, rss_solve_mib=rss_peak - rss_base,
        E2=float(e2), Einf=float(einf), residual=float(flow.residual),
        pressure=float(flow.pressure), pressure_exact=float(p_exact), eta_cb=float(eta_cb),
    )
    for key, values in times.items():
        row[f"{key}_s"] = statistics.median(values)
    return row


def _run_isolated(args: tuple) -> dict:
    """Run :func:`_run_cell` in a freshly spawned process (its own ru_maxrss); exceptions propagate."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as pool:
        try:
            return pool.submit(_run_cell, *args).result()
        except BrokenProcessPool:
            raise RuntimeError(
                f"bench_flow: the child solving N={args[0]} {args[1]} {args[2]} died "
                "(out of memory?)"
            ) from None


def _check_writable(csv_path) -> None:
    """Fail before the benchmark runs if the CSV cannot be written (its folder is created)."""
    from pathlib import Path

    folder = Path(csv_path).parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"csv_path {str(csv_path)!r}: cannot create its folder ({exc.strerror})") from None
    if not os.access(folder, os.W_OK):
        raise ValueError(f"csv_path {str(csv_path)!r}: folder {str(folder)!r} is not writable")


def _check_args(sizes, repeats, methods, modes, eta_cb):
    from cortex.mesh import _allowed_icosphere_sizes
    from cortex.solve import METHODS

    try:
        sizes = tuple(sizes)
    except TypeError:
        raise ValueError(f"sizes must be a sequence of n_nodes values, got {sizes!r}") from None
    allowed = _allowed_icosphere_sizes()
    if not sizes:
        raise ValueError("sizes must not be empty")
    for n in sizes:
        if isinstance(n, bool) or not isinstance(n, numbers.Integral) or int(n) not in allowed:
            raise ValueError(f"n_nodes={n!r} is not an icosphere size 10*4**k + 2 "
                             f"(allowed: {', '.join(map(str, allowed[:8]))}, ...)")
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise ValueError(f"repeats must be an integer >= 1, got {repeats!r}")
    methods = (methods,) if isinstance(methods, str) else tuple(methods)
    modes = (modes,) if isinstance(modes, str) else tuple(modes)
    for m in methods:
        if m not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {m!r}")
    for m in modes:
        if m not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {m!r}")
    if not methods or not modes:
        raise ValueError("methods and modes must not be empty")
    eta_cb = checks.nonnegative("eta_cb", eta_cb)
    return tuple(int(n) for n in sizes), methods, modes, eta_cb


def bench_flow(sizes=DEFAULT_SIZES, repeats: int = 3, methods=("collocation", "least-squares"),
               modes=MODES, eta_cb: float = 1e-6, csv_path=None, progress: bool = True,
               isolate: bool = True) -> list[dict]:
    """Time and check the 3D flow solve; returns one row (dict with :data:`FIELDS`) per cell.

    Prints an aligned table to stdout (and, with ``progress``, one line per cell to stderr while
    running); with ``csv_path`` also writes the rows as CSV (atomically).  ``isolate=False`` runs
    the cells in this process (the RSS columns are then this process's high-water mark, not the
    cell's).
    """
    sizes, methods, modes, eta_cb = _check_args(sizes, repeats, methods, modes, eta_cb)
    if csv_path is not None:
        _check_writable(csv_path)
    rows = []
    cells = [(n, method, mode) for n in sizes for method in methods for mode in modes]
    t_start = time.perf_counter()
    for i, (n, method, mode) in enumerate(cells, 1):
        if progress:
            print(f"[{i}/{len(cells)}] N={n} {method} {mode} x{repeats} ...", file=sys.stderr, flush=True)
        args = (n, method, mode, repeats, eta_cb)
        try:
            row = _run_isolated(args) if isolate else _run_cell(*args)
            row["error"] = ""
        except (ArithmeticError, ValueError, RuntimeError, MemoryError) as exc:
            # a failed cell (e.g. a singular system) is reported in its row, the others still run
            row = _failed_row(n, method, mode, repeats, eta_cb, f"{type(exc).__name__}: {exc}")
        rows.append(row)
        if progress and row["error"]:
            print(f"    FAILED: {row['error']}", file=sys.stderr, flush=True)
        elif progress:
            print(f"    total {_fmt_s(row['total_s'])}, E2 {row['E2']:.2e}, peak {row['rss_peak_mib']:.0f} MiB "
                  f"({time.perf_counter() - t_start:.0f} s elapsed)", file=sys.stderr, flush=True)
    print(format_table(rows))
    if csv_path is not None:
        write_csv(rows, csv_path)
        if progress:
            print(f"wrote {csv_path}", file=sys.stderr)
    return rows


def _failed_row(n, method, mode, repeats, eta_cb, error: str) -> dict:
    row = {key: math.nan for key in FIELDS}
    row.update(n_nodes=int(n), method=method, mode=mode, repeats=int(repeats), eta_cb=float(eta_cb),
               unknowns=-1, nnz=-1, lu_fill=-1, error=error)
    return row


def _fmt_s(seconds: float) -> str:
    return f"{seconds * 1e3:.1f} ms" if seconds < 1 else f"{seconds:.2f} s"


def format_table(rows: list[dict]) -> str:
    """The rows as an aligned text table (times are medians)."""
    header = ["N", "method", "mode", "unknowns", "nnz", "LU nnz", "geometry", "assembly", "solve",
              "total", "peak MiB", "+solve MiB", "E_2", "E_inf"]
    body = []
    failed = []
    for r in rows:
        if r.get("error"):
            failed.append(f"  N={r['n_nodes']} {r['method']} {r['mode']}: {r['error']}")
            body.append([str(r["n_nodes"]), r["method"], r["mode"]] + ["-"] * (len(header) - 4) + ["FAILED"])
            continue
        body.append([
            str(r["n_nodes"]), r["method"], r["mode"], str(r["unknowns"]), str(r["nnz"]), str(r["lu_fill"]),
            _fmt_s(r["geometry_s"]), _fmt_s(r["assembly_s"]), _fmt_s(r["solve_s"]), _fmt_s(r["total_s"]),
            f"{r['rss_peak_mib']:.0f}", f"{r['rss_solve_mib']:.0f}", f"{r['E2']:.2e}", f"{r['Einf']:.2e}",
        ])
    widths = [max(len(h), *(len(b[j]) for b in body)) if body else len(h) for j, h in enumerate(header)]
    left = {1, 2}

    def line(cells):
        return "  ".join(c.ljust(w) if j in left else c.rjust(w) for j, (c, w) in enumerate(zip(cells, widths)))

    reps = sorted({r["repeats"] for r in rows})
    title = (f"cortex bench flow: median of {'/'.join(map(str, reps)) or '-'} cold solve(s); "
             f"zeta = 1 + l=2..4 mixture (seed {MODE_SEED}); memory = ru_maxrss of a fresh process per row")
    lines = [title, line(header), line(["-" * w for w in widths])]
    lines += [line(b) for b in body]
    if failed:
        lines += ["failed cells:"] + failed
    return "\n".join(lines)


def write_csv(rows: list[dict], csv_path, fields=None) -> None:
    """Write rows as CSV atomically (temporary file in the same directory, then os.replace)."""
    with atomic_output(csv_path) as tmp, open(tmp, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields or FIELDS, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})



# --------------------------------------------------------------------------- furrow steps
FURROW_SIZES = (642, 2562)
#: explicit-Euler step used per size (about half the measured stability limit, MODEL.md §4)
FURROW_DT = {162: 5e-3, 642: 1e-3, 2562: 3e-4, 10242: 8e-5}
FURROW_FIELDS = ["n_nodes", "integrator", "dt", "steps", "geometry_s", "assembly_s", "solve_s", "update_s",
                 "diagnostics_s", "step_s", "furrow_radius", "status"]


def bench_furrow(sizes=FURROW_SIZES, steps: int = 20, integrator: str = "explicit-euler", csv_path=None,
                 progress: bool = True) -> list[dict]:
    """Median wall time of a furrow step (ζ̂ = 9) per mesh size, split into geometry (local fits),
    assembly, linear solve, update (moving the mesh) and the rest (diagnostics, recording).

    The first step (which builds the connectivity caches: stencils, ordering, sparsity pattern)
    is excluded from the medians: it is the cost of a trajectory's start, not of a step.
    """
    from cortex.simulation import simulate

    sizes = tuple(checks.integer("sizes", n, 42) for n in sizes)
    steps = checks.integer("steps", steps, 2)
    if csv_path is not None:
        _check_writable(csv_path)
    rows = []
    for n in sizes:
        dt = FURROW_DT.get(n, 8e-5 * 10242 / n)
        ds = simulate({"scene": "furrow", "mesh": {"n_nodes": n},
                       "time": {"integrator": integrator, "dt": dt, "t_end": dt * steps, "save_every": steps}})
        part = {k: ds[f"{k}_time"].values[1:] for k in ("geometry", "assembly", "linear_solve")}
        update = ds["update_time"].values[1:]
        step = ds["step_wall_time"].values[1:] + update  # a step's update is recorded with the next state
        med = {k: statistics.median(v) for k, v in part.items()}
        row = dict(n_nodes=n, integrator=integrator, dt=dt, steps=int(ds.sizes["time"]),
                   geometry_s=med["geometry"], assembly_s=med["assembly"], solve_s=med["linear_solve"],
                   update_s=statistics.median(update), step_s=statistics.median(step),
                   furrow_radius=float(ds.furrow_radius.values[-1]), status=ds.attrs["status"])
        row["diagnostics_s"] = row["step_s"] - row["geometry_s"] - row["assembly_s"] - row["solve_s"] - row["update_s"]
        rows.append(row)
        if progress:
            print(f"[bench furrow] N={n}: step {_fmt_s(row['step_s'])}", file=sys.stderr, flush=True)
    if csv_path is not None:
        write_csv(rows, csv_path, FURROW_FIELDS)
    return rows


def format_furrow_table(rows: list[dict]) -> str:
    """The furrow-step rows as a text table (medians)."""
    head = ["N", "integrator", "dt", "geometry", "assembly", "solve", "update", "diagnostics", "step"]
    lines = [f"cortex bench furrow: median over {rows[0]['steps'] - 1 if rows else '-'} steps (first excluded)",
             "  ".join(f"{h:>11s}" for h in head)]
    for r in rows:
        cells = [str(r["n_nodes"]), r["integrator"], f"{r['dt']:.1e}"] + [
            _fmt_s(r[k]) for k in ("geometry_s", "assembly_s", "solve_s", "update_s", "diagnostics_s", "step_s")]
        lines.append("  ".join(f"{c:>11s}" for c in cells))
    return "\n".join(lines)
