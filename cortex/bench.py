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

import numpy as np

from cortex import checks
from cortex.io import atomic_output

__all__ = ["bench_flow", "bench_furrow", "bench_solvers", "bench_scaling", "fit_exponent", "scaling_dataset", "DEFAULT_SIZES", "LARGE_SIZE", "MODES", "FIELDS", "format_table"]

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
                 "diagnostics_s", "step_s", "furrow_radius", "status", "load"]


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
                   furrow_radius=float(ds.furrow_radius.values[-1]), status=ds.attrs["status"], load=_load())
        row["diagnostics_s"] = row["step_s"] - row["geometry_s"] - row["assembly_s"] - row["solve_s"] - row["update_s"]
        rows.append(row)
        if progress:
            print(f"[bench furrow] N={n}: step {_fmt_s(row['step_s'])}", file=sys.stderr, flush=True)
    if csv_path is not None:
        write_csv(rows, csv_path, FURROW_FIELDS)
    return rows


def format_furrow_table(rows: list[dict]) -> str:
    """The furrow-step rows as a text table (medians)."""
    head = ["N", "integrator", "dt", "geometry", "assembly", "solve", "update", "diagnostics", "step", "load"]
    lines = [f"cortex bench furrow: median over {rows[0]['steps'] - 1 if rows else '-'} steps (first excluded)",
             "  ".join(f"{h:>11s}" for h in head)]
    for r in rows:
        cells = [str(r["n_nodes"]), r["integrator"], f"{r['dt']:.1e}"] + [
            _fmt_s(r[k]) for k in ("geometry_s", "assembly_s", "solve_s", "update_s", "diagnostics_s", "step_s")] + [
            r.get("load", "?")]
        lines.append("  ".join(f"{c:>11s}" for c in cells))
    return "\n".join(lines)


# --------------------------------------------------------------------------- trajectories
def _load() -> str:
    """The 1/5/15-minute load averages (the machine is shared: every number is stated with it)."""
    try:
        return "/".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:  # pragma: no cover - not on every platform
        return "?"


def _furrow_model(n_nodes: int, dt: float | None = None, **physics):
    """The 3D model of the furrow scene (ζ̂ = 9) at ``n_nodes`` and its explicit-Euler Δt."""
    from cortex import config
    from cortex.dynamics import SurfaceModel

    dt = FURROW_DT.get(n_nodes, 8e-5 * 10242 / n_nodes) if dt is None else dt
    cfg = {"scene": "furrow", "mesh": {"n_nodes": n_nodes}, "time": {"dt": dt}}
    if physics:
        cfg["physics"] = dict(physics)
    return SurfaceModel(config.resolve(cfg)), dt


def _step(model, state, dt, reuse, backend=None):
    """One explicit-Euler step of the model with the solver's ``reuse`` dict; returns the next state,
    the solve info and the wall times of its parts."""
    from cortex.assembly import assemble
    from cortex.fit import Geometry
    from cortex.solve import solve_system

    c0, t0 = time.process_time(), time.perf_counter()
    geo = Geometry(state.mesh, **model.fit)
    t1 = time.perf_counter()
    system = assemble(geo, state.zeta, model.eta_s, model.eta_b, model.eta_cb, model.fixed_shape, model.friction)
    t2 = time.perf_counter()
    x, _, info = solve_system(system, model.method, reuse=reuse, backend=backend)
    t3 = time.perf_counter()
    n = system.n_nodes
    vn = np.einsum("ni,ni->n", x[: 3 * n].reshape(n, 3), geo.normal)
    new = model.moved(state, vn, geo.normal, dt)
    t4 = time.perf_counter()
    return new, info, dict(geometry=t1 - t0, assembly=t2 - t1, solve=t3 - t2, update=t4 - t3, step=t4 - t0,
                           step_cpu=time.process_time() - c0)


def furrow_systems(n_nodes: int, steps: int, dt: float | None = None):
    """The assembled linear systems of the first ``steps`` explicit-Euler furrow steps (each state
    advanced with a fresh SuperLU solve), for comparing solvers on the same matrices."""
    from cortex.assembly import assemble
    from cortex.fit import Geometry
    from cortex.solve import solve_system

    model, dt = _furrow_model(n_nodes, dt)
    state = model.initial_state()
    systems, solutions = [], []
    for _ in range(steps):
        geo = Geometry(state.mesh, **model.fit)
        system = assemble(geo, state.zeta, model.eta_s, model.eta_b, model.eta_cb, model.fixed_shape, model.friction)
        x, _, _ = solve_system(system, model.method, backend="superlu")
        systems.append(system)
        solutions.append(x)
        n = system.n_nodes
        vn = np.einsum("ni,ni->n", x[: 3 * n].reshape(n, 3), geo.normal)
        state = model.moved(state, vn, geo.normal, dt)
    return systems, solutions, dt


# --------------------------------------------------------------------------- solver comparison
SOLVER_FIELDS = ["n_nodes", "dt", "steps", "backend", "krylov", "cold_s", "step_mean_s", "step_median_s",
                 "cpu_mean_s", "factorisations", "iterations_mean", "iterations_max", "max_velocity_diff",
                 "max_residual", "load"]


def bench_solvers(sizes=(642, 2562, 10242), steps: int = 16, backends=None, csv_path=None,
                  progress: bool = True) -> list[dict]:
    """Linear solvers compared on the systems of one furrow trajectory (explicit Euler at
    :data:`FURROW_DT`): a fresh factorisation every step, or GMRES preconditioned by an earlier
    one (``krylov``), for each sparse LU backend (SuperLU; PARDISO where ``pypardiso`` is
    installed).  Per strategy: the first (cold) solve, the mean and median wall time of the
    later solves (the mean is the amortised cost of a step, refactorisations included), the
    mean CPU time, the factorisations, GMRES iterations, and the largest relative velocity
    difference from a fresh SuperLU solve (equal accuracy: every solve meets the same residual
    criterion).  The load averages are recorded with every row.
    """
    from cortex.solve import pardiso_available

    sizes = tuple(checks.integer("sizes", n, 42) for n in sizes)
    steps = checks.integer("steps", steps, 2)
    if backends is None:
        backends = ("superlu", "pardiso") if pardiso_available() else ("superlu",)
    if csv_path is not None:
        _check_writable(csv_path)
    from cortex.solve import single_threaded

    rows = []
    with single_threaded():  # as in cortex.simulate
        for n in sizes:
            rows += _solver_rows(n, steps, backends, progress)
    if csv_path is not None:
        write_csv(rows, csv_path, SOLVER_FIELDS)
    return rows


def _solver_rows(n, steps, backends, progress):
    from cortex.solve import solve_system

    rows = []
    systems, reference, dt = furrow_systems(n, steps)
    for backend in backends:
        for krylov in (False, True):
            reuse = {"krylov": krylov, "backend": backend}
            wall, cpu, diff, resid = [], [], 0.0, 0.0
            for system, x_ref in zip(systems, reference):
                gc.collect()
                w0, c0 = time.perf_counter(), time.process_time()
                x, _, info = solve_system(system, reuse=reuse)
                wall.append(time.perf_counter() - w0)
                cpu.append(time.process_time() - c0)
                diff = max(diff, float(np.abs(x - x_ref).max() / np.abs(x_ref).max()))
                resid = max(resid, float(info["residual"]))
            its = reuse["stats"]["iterations"] or [0]
            row = dict(n_nodes=n, dt=dt, steps=steps, backend=backend, krylov=krylov, cold_s=wall[0],
                       step_mean_s=statistics.fmean(wall[1:]), step_median_s=statistics.median(wall[1:]),
                       cpu_mean_s=statistics.fmean(cpu[1:]), factorisations=reuse["stats"]["factorisations"],
                       iterations_mean=statistics.fmean(its), iterations_max=max(its),
                       max_velocity_diff=diff, max_residual=resid, load=_load())
            rows.append(row)
            if progress:
                print(f"[bench solvers] N={n} {backend} krylov={krylov}: mean {_fmt_s(row['step_mean_s'])}"
                      f" (load {row['load']})", file=sys.stderr, flush=True)
    return rows


def format_solver_table(rows: list[dict]) -> str:
    head = ["N", "backend", "krylov", "cold", "mean", "median", "cpu mean", "factor.", "its mean", "its max",
            "max dv", "load"]
    lines = ["cortex bench scaling --solvers: one furrow trajectory per N, the same systems for every solver",
             "  ".join(f"{h:>10s}" for h in head)]
    for r in rows:
        cells = [str(r["n_nodes"]), r["backend"], str(r["krylov"]), _fmt_s(r["cold_s"]), _fmt_s(r["step_mean_s"]),
                 _fmt_s(r["step_median_s"]), _fmt_s(r["cpu_mean_s"]), str(r["factorisations"]),
                 f"{r['iterations_mean']:.1f}", str(r["iterations_max"]), f"{r['max_velocity_diff']:.1e}", r["load"]]
        lines.append("  ".join(f"{c:>10s}" for c in cells))
    return "\n".join(lines)


# --------------------------------------------------------------------------- scaling study
SCALING_SIZES = (162, 642, 2562, 10242, 40962)
SCALING_FIELDS = ["n_nodes", "unknowns", "dt", "steps", "flow_s", "flow_geometry_s", "flow_assembly_s",
                  "flow_solve_s", "flow_cpu_s", "step_s", "step_cpu_s", "step_geometry_s", "step_assembly_s", "step_solve_s", "step_update_s",
                  "factorisations", "iterations_mean", "rss_base_mib", "rss_peak_mib", "load"]


def _scaling_cell(n_nodes: int, steps: int, repeats: int) -> dict:
    """One size of the scaling study; meant to run in a freshly spawned process (its own ru_maxrss).
    BLAS runs single-threaded, as in :func:`cortex.simulate`."""
    from cortex.solve import single_threaded

    with single_threaded():
        return _scaling_cell_run(n_nodes, steps, repeats)


def _scaling_cell_run(n_nodes: int, steps: int, repeats: int) -> dict:
    from cortex.flow import solve_flow
    from cortex.mesh import Mesh

    model, dt = _furrow_model(n_nodes)
    state0 = model.initial_state()
    rss_base = _maxrss_mib()
    cold = []
    for _ in range(repeats):  # a cold deformable flow solve: fresh mesh, nothing cached
        mesh = Mesh(state0.mesh.points, state0.mesh.faces)
        gc.collect()
        c0 = time.process_time()
        flow = solve_flow(mesh, state0.zeta, eta_s=model.eta_s, eta_b=model.eta_b, eta_cb=model.eta_cb)
        cold.append(dict(flow.timings, total=sum(flow.timings[k] for k in ("geometry", "assembly", "solve")),
                         cpu=time.process_time() - c0))
        unknowns = int(flow.info["size"])
        del flow
    reuse: dict = {}
    state, parts = model.initial_state(), []
    for _ in range(steps + 1):  # the first step builds the connectivity caches: excluded
        state, _, timing = _step(model, state, dt, reuse)
        parts.append(timing)
    parts = parts[1:]
    med = {k: statistics.median(p[k] for p in parts) for k in parts[0]}
    its = reuse["stats"]["iterations"] or [0]
    return dict(
        n_nodes=n_nodes, unknowns=unknowns, dt=dt, steps=steps,
        flow_s=statistics.median(c["total"] for c in cold),
        flow_geometry_s=statistics.median(c["geometry"] for c in cold),
        flow_assembly_s=statistics.median(c["assembly"] for c in cold),
        flow_solve_s=statistics.median(c["solve"] for c in cold),
        flow_cpu_s=statistics.median(c["cpu"] for c in cold), step_cpu_s=med["step_cpu"],
        step_s=med["step"], step_geometry_s=med["geometry"], step_assembly_s=med["assembly"],
        step_solve_s=med["solve"], step_update_s=med["update"],
        factorisations=reuse["stats"]["factorisations"], iterations_mean=statistics.fmean(its),
        rss_base_mib=rss_base, rss_peak_mib=_maxrss_mib(), load=_load(),
    )


def _spawned(fn, *args):
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(fn, *args).result()


def bench_scaling(sizes=SCALING_SIZES, steps: int = 10, repeats: int = 3, csv_path=None, progress: bool = True,
                  isolate: bool = True) -> list[dict]:
    """Scaling study: per icosphere size N (furrow scene, ζ̂ = 9, η_cb = 1e-6: 4N unknowns) the
    median wall time of a cold deformable flow solve (fresh mesh; ``repeats``, one above 10242
    nodes) and of a warm explicit-Euler step (geometry, assembly, solve with the default reuse,
    update; median of ``steps`` after the first), and the peak resident memory (each size in its
    own spawned process unless ``isolate=False``).  Fit the exponents with :func:`fit_exponent`;
    :func:`scaling_dataset` turns the rows into an ``xarray.Dataset`` for plotting.
    """
    sizes = tuple(checks.integer("sizes", n, 42) for n in sizes)
    steps = checks.integer("steps", steps, 1)
    repeats = checks.integer("repeats", repeats, 1)
    if csv_path is not None:
        _check_writable(csv_path)
    rows = []
    for n in sizes:
        args = (n, steps, repeats if n <= 10242 else 1)
        row = _spawned(_scaling_cell, *args) if isolate else _scaling_cell(*args)
        rows.append(row)
        if progress:
            print(f"[bench scaling] N={n}: flow {_fmt_s(row['flow_s'])}, step {_fmt_s(row['step_s'])}, "
                  f"peak {row['rss_peak_mib']:.0f} MiB (load {row['load']})", file=sys.stderr, flush=True)
    if csv_path is not None:
        write_csv(rows, csv_path, SCALING_FIELDS)
    return rows


def fit_exponent(rows: list[dict], key: str, n_min: int = 2562, n_max: int | None = None) -> float:
    """Least-squares slope of log(row[key]) against log(n_nodes) over n_min ≤ N ≤ n_max.

    >>> fit_exponent([{"n_nodes": n, "t": 2.0 * n**1.5} for n in (2562, 10242, 40962)], "t")
    1.5
    """
    pts = [(r["n_nodes"], r[key]) for r in rows
           if r["n_nodes"] >= n_min and (n_max is None or r["n_nodes"] <= n_max) and r[key] > 0]
    if len(pts) < 2:
        return math.nan
    x = np.log([p[0] for p in pts])
    y = np.log([p[1] for p in pts])
    return round(float(np.polyfit(x, y, 1)[0]), 12)


def scaling_dataset(rows: list[dict]):
    """The scaling rows as an ``xarray.Dataset`` on dimension ``n_nodes`` (times in s, memory in
    MiB), with the fitted exponents (N ≥ 2562) as attributes ``exponent_<field>``."""
    import xarray as xr

    numeric = [k for k in SCALING_FIELDS if k not in ("n_nodes", "load")]
    ds = xr.Dataset({k: ("n_nodes", np.array([r[k] for r in rows], dtype=float)) for k in numeric},
                    coords={"n_nodes": np.array([r["n_nodes"] for r in rows])})
    for k in numeric:
        ds[k].attrs["units"] = "s" if k.endswith("_s") else ("MiB" if k.endswith("_mib") else "1")
    for k in ("flow_s", "flow_cpu_s", "step_s", "step_cpu_s", "rss_peak_mib"):
        ds.attrs[f"exponent_{k}"] = fit_exponent(rows, k)
    ds.attrs["load"] = ";".join(str(r["load"]) for r in rows)
    return ds


def format_scaling_table(rows: list[dict]) -> str:
    head = ["N", "unknowns", "flow", "geometry", "assembly", "solve", "flow cpu", "step", "st.solve", "step cpu",
            "factor.", "its", "peak MiB", "load"]
    lines = ["cortex bench scaling: cold deformable flow solve and warm furrow step (medians)",
             "  ".join(f"{h:>9s}" for h in head)]
    for r in rows:
        cells = [str(r["n_nodes"]), str(r["unknowns"]), _fmt_s(r["flow_s"]), _fmt_s(r["flow_geometry_s"]),
                 _fmt_s(r["flow_assembly_s"]), _fmt_s(r["flow_solve_s"]), _fmt_s(r["flow_cpu_s"]),
                 _fmt_s(r["step_s"]), _fmt_s(r["step_solve_s"]), _fmt_s(r["step_cpu_s"]), str(r["factorisations"]), f"{r['iterations_mean']:.1f}",
                 f"{r['rss_peak_mib']:.0f}", r["load"]]
        lines.append("  ".join(f"{c:>9s}" for c in cells))
    if len(rows) > 1:
        lines.append("fitted exponents (N >= 2562): flow %.2f (cpu %.2f), step %.2f (cpu %.2f), peak memory %.2f" % (
            fit_exponent(rows, "flow_s"), fit_exponent(rows, "flow_cpu_s"), fit_exponent(rows, "step_s"),
            fit_exponent(rows, "step_cpu_s"), fit_exponent(rows, "rss_peak_mib")))
    return "\n".join(lines)


def profile_furrow(n_nodes: int, steps: int = 5, interval: float = 0.002) -> str:
    """A pyinstrument profile (text) of ``steps`` warm furrow steps at ``n_nodes`` (needs the
    optional ``pyinstrument``: ``pip install 'cortex[profile]'``; BLAS single-threaded)."""
    from pyinstrument import Profiler
    from cortex.solve import single_threaded

    model, dt = _furrow_model(n_nodes)
    reuse: dict = {}
    with single_threaded():  # as in cortex.simulate
        state, _, _ = _step(model, model.initial_state(), dt, reuse)
        profiler = Profiler(interval=interval)
        profiler.start()
        for _ in range(steps):
            state, _, _ = _step(model, state, dt, reuse)
        profiler.stop()
    return profiler.output_text(unicode=False, color=False)
