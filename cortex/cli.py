"""Command-line interface: ``cortex`` (also ``python -m cortex``).

    cortex validate [--n-nodes 2562] [--method collocation] [--eta-b 1.0] [--eta-cb 1e-6]
    cortex bench flow [--sizes 162 642 ...] [--large] [--repeats 3] [--methods ...] [--modes ...] [--csv FILE]
    cortex bench axisym [--repeats 3] [--csv FILE]
    cortex bench furrow [--sizes 642 2562] [--steps 20] [--integrator NAME] [--csv FILE]
    cortex bench scaling [--sizes 162 ... 40962] [--steps 10] [--solvers] [--csv FILE]
    cortex simulate CONFIG.yaml -o run.nc [--set section.key=value ...] [--quiet | --progress] [--dry-run] [--resume]
    cortex export-vtk RUN.nc OUT/ [--n-phi 64]
    cortex stability CONFIG.yaml -o cell.nc [--set section.key=value ...] [--t-end 0.3] [--rtol 0.15]
                     [--growth 4] [--max-trials 12] [--min-steps 8] [--divergence 2]
                     [--no-linear] [--quiet]

Bad arguments give an argparse usage message (exit 2); an invalid value rejected by the library
(ValueError) gives ``error: <message>`` on stderr (exit 1).

``cortex simulate`` resolves the config (cortex.config.resolve against cortex/schemas/run.yaml);
a refused config or output path gives one line ``error: <message>`` and exit status 2 before any
work. It then runs cortex.simulation.run and exits with 0 when the run ends completed, stopped
or unstable (the file is the result), 1 when it failed or on an internal error, 130 when
interrupted.
"""

from __future__ import annotations

import argparse
import sys
import warnings

# MODEL.md accuracy targets for the l = 2..4 mixture on icospheres: N -> (fixed, deformable) E_2
E2_TARGETS = {2562: (5e-3, 2e-3), 10242: (1.5e-3, 5e-4)}

METHOD_CHOICES = ("collocation", "least-squares")
MODE_CHOICES = ("fixed", "deformable")


def _version() -> str:
    from cortex import __version__

    return __version__


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cortex",
        description="Active viscous cortex of a cell on triangulated surfaces: simulation, validation and benchmarks.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")

    val = commands.add_parser(
        "validate", help="solve the fixed and deformable sphere and compare with the exact solution",
        description="Solve the fixed and the deformable sphere for zeta = 1 + an l=2..4 mode mixture "
                    "(random_modes((2,3,4), seed=1)) and compare with the exact solution (MODEL.md §3).",
    )
    val.add_argument("--n-nodes", type=int, default=2562, help="icosphere size 10*4**k+2 (default 2562)")
    val.add_argument("--method", choices=METHOD_CHOICES, default="collocation")
    val.add_argument("--eta-s", type=float, default=1.0, help="shear viscosity (default 1)")
    val.add_argument("--eta-b", type=float, default=1.0, help="bulk viscosity (default 1)")
    val.add_argument("--eta-cb", type=float, default=1e-6, help="bending viscosity (default 1e-6)")
    val.add_argument("--seed", type=int, default=1, help="seed of the mode mixture (default 1)")
    val.set_defaults(func=_cmd_validate)

    bench = commands.add_parser("bench", help="benchmarks (flow, axisym)",
                                description="Benchmarks; see `cortex bench flow --help`, `cortex bench axisym --help`.")
    which = bench.add_subparsers(dest="bench", metavar="BENCHMARK")
    flow = which.add_parser(
        "flow", help="3D flow solve on icospheres: times, size, memory, accuracy",
        description="Median of REPEATS cold 3D flow solves per (N, method, mode) on the exact-sphere "
                    "case, each cell in a fresh process (peak RSS).",
    )
    flow.add_argument("--sizes", type=int, nargs="+", default=None, metavar="N",
                      help="icosphere sizes (default 162 642 2562 10242)")
    flow.add_argument("--large", action="store_true", help="also run 40962 nodes")
    flow.add_argument("--repeats", type=int, default=3, help="cold solves per cell (median; default 3)")
    flow.add_argument("--methods", nargs="+", choices=METHOD_CHOICES, default=list(METHOD_CHOICES))
    flow.add_argument("--modes", nargs="+", choices=MODE_CHOICES, default=list(MODE_CHOICES))
    flow.add_argument("--eta-cb", type=float, default=1e-6, help="bending viscosity (default 1e-6)")
    flow.add_argument("--csv", default=None, metavar="FILE", help="also write the rows as CSV, "
                      "e.g. results/bench_flow.csv")
    flow.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    flow.set_defaults(func=_cmd_bench_flow)
    axisym = which.add_parser("axisym", help="axisymmetric solver: warm/cold solve, furrow trajectory",
                              description="Axisymmetric solver benchmark (cortex.axisym.bench).")
    axisym.add_argument("--repeats", type=int, default=3, help="runs per timing (median; default 3)")
    axisym.add_argument("--csv", default=None, metavar="FILE", help="also write the rows as CSV, "
                        "e.g. results/bench_axisym.csv")
    axisym.set_defaults(func=_cmd_bench_axisym)
    furrow = which.add_parser("furrow", help="3D furrow time step: geometry / assembly / solve / update",
                              description="Median wall time of a 3D furrow step (zeta_hat = 9) per mesh size, "
                                          "split into geometry, assembly, linear solve, update and diagnostics.")
    furrow.add_argument("--sizes", type=int, nargs="+", default=None, metavar="N",
                        help="icosphere sizes (default 642 2562)")
    furrow.add_argument("--steps", type=int, default=20, help="steps per size (median; default 20)")
    furrow.add_argument("--integrator", default="explicit-euler", help="time.integrator (default explicit-euler)")
    furrow.add_argument("--csv", default=None, metavar="FILE", help="also write the rows as CSV")
    furrow.set_defaults(func=_cmd_bench_furrow)
    scaling = which.add_parser(
        "scaling", help="3D cost against N: cold flow solve, warm furrow step, peak memory (--solvers: "
                        "linear solvers compared)",
        description="Scaling study (cortex.bench.bench_scaling): per N the cold deformable flow solve, the warm "
                    "furrow step and the peak memory, with fitted log-log exponents; with --solvers the linear "
                    "solvers compared on one furrow trajectory (cortex.bench.bench_solvers).")
    scaling.add_argument("--sizes", type=int, nargs="+", default=None, metavar="N",
                         help="icosphere sizes (default 162 642 2562 10242 40962; --solvers: 642 2562 10242)")
    scaling.add_argument("--steps", type=int, default=None, help="furrow steps per size (default 10; --solvers 16)")
    scaling.add_argument("--solvers", action="store_true", help="compare the linear solvers instead")
    scaling.add_argument("--csv", default=None, metavar="FILE", help="also write the rows as CSV")
    scaling.set_defaults(func=_cmd_bench_scaling)
    bench.set_defaults(func=lambda args: _missing(bench, "a benchmark (flow, axisym or furrow)"))

    sim = commands.add_parser(
        "simulate", help="run a trajectory from a YAML run config into a NetCDF file",
        description="Run one trajectory. CONFIG.yaml holds any keys of the run schema "
                    "(cortex/schemas/run.yaml: scene, model, mesh, physics, active, time, solver, output); "
                    "missing keys take the scene's and then the schema's defaults. A refused config exits "
                    "with status 2 before any work; a run that ends completed, stopped or unstable exits "
                    "with 0, a failed run or an internal error with 1, an interrupted run with 130.",
        epilog="example: cortex simulate furrow.yaml -o run.nc --set mesh.n_nodes=2562 time.dt=5e-4",
    )
    sim.add_argument("config", metavar="CONFIG.yaml", help="the run config (YAML)")
    sim.add_argument("-o", "--output", metavar="RUN.nc", default=None,
                     help="the NetCDF file to write (required unless --dry-run)")
    sim.add_argument("--set", dest="overrides", action="extend", nargs="+", default=[],
                     metavar="SECTION.KEY=VALUE",
                     help="override config values, read as YAML, e.g. time.dt=5e-4 active.axis=[1,0,0]")
    shown = sim.add_mutually_exclusive_group()
    shown.add_argument("--quiet", action="store_true", help="no progress bar and no summary line")
    shown.add_argument("--progress", action="store_true",
                       help="show the progress bar even when stderr is not a terminal")
    sim.add_argument("--dry-run", action="store_true",
                     help="print the resolved config (YAML) and its hash, do not run")
    sim.add_argument("--resume", action="store_true",
                     help="continue from RUN.nc.ckpt.nc (written every output.checkpoint_every steps) when it "
                          "belongs to this config; otherwise start afresh (one line says why)")
    sim.set_defaults(func=_cmd_simulate)
    stab = commands.add_parser(
        "stability", help="the largest stable time step of a run config, by bisection, with its linear estimate",
        description="Bracket and bisect the time step of CONFIG.yaml's trajectory to --t-end "
                    "(cortex.stability.max_stable_dt; time.dt is the first trial) and write every trial, "
                    "dt_max, the bracket and the failure reasons to a NetCDF file. For the 3d model the "
                    "linear estimate (eigenvalues of dv^n/dw on the initial shape and at t_end) is "
                    "added unless --no-linear. A refused config or argument exits with status 2.",
        epilog="example: cortex stability furrow.yaml -o cell.nc --set mesh.n_nodes=642 physics.eta_cb=0 "
               "time.integrator=explicit-euler time.dt=2e-3")
    stab.add_argument("config", metavar="CONFIG.yaml", help="the run config (YAML)")
    stab.add_argument("-o", "--output", metavar="CELL.nc", required=True, help="the NetCDF file to write")
    stab.add_argument("--set", dest="overrides", action="extend", nargs="+", default=[],
                      metavar="SECTION.KEY=VALUE", help="override config values, as for cortex simulate")
    stab.add_argument("--t-end", type=float, default=0.3, help="simulated time of every trial [t_a] (default 0.3)")
    stab.add_argument("--rtol", type=float, default=0.15,
                      help="stop when dt_unstable/dt_max - 1 <= RTOL (default 0.15)")
    stab.add_argument("--growth", type=float, default=4.0, help="bracket widening factor (> 1; default 4)")
    stab.add_argument("--max-trials", type=int, default=12, help="at most this many runs (>= 2; default 12)")
    stab.add_argument("--min-steps", type=int, default=8,
                      help="no trial dt above t_end / MIN_STEPS (>= 1; default 8)")
    stab.add_argument("--divergence", type=float, default=2.0,
                      help="a completed trial whose max|v^n| exceeds DIVERGENCE x that of the smallest stable dt "
                           "is unstable (> 1; 0: off; default 2)")
    stab.add_argument("--no-linear", dest="linear", action="store_false", help="skip the linear estimate")
    stab.add_argument("--quiet", action="store_true", help="no line per trial")
    stab.set_defaults(func=_cmd_stability)
    vtk = commands.add_parser(
        "export-vtk", help="write a trajectory as a ParaView time series (.pvd + one .vtp per frame)",
        description="Write OUT/<run>.pvd and OUT/<run>_<frame>.vtp (point data zeta, velocity, normal_velocity) "
                    "from a trajectory NetCDF file; a 1D run becomes its surface of revolution.")
    vtk.add_argument("run", metavar="RUN.nc", help="trajectory file written by cortex simulate")
    vtk.add_argument("out", metavar="OUT", help="output folder (created if needed)")
    vtk.add_argument("--n-phi", type=int, default=64, help="azimuthal samples of a 1D run's surface (default 64)")
    vtk.set_defaults(func=_cmd_export_vtk)
    parser.set_defaults(func=lambda args: _missing(parser, "a command"))
    return parser


def _missing(parser: argparse.ArgumentParser, what: str) -> int:
    parser.print_usage(sys.stderr)
    print(f"{parser.prog}: error: {what} is required (see --help)", file=sys.stderr)
    return 2


# --------------------------------------------------------------------------- validate


def _cmd_validate(args) -> int:
    import numpy as np

    from cortex import exact
    from cortex.flow import solve_flow
    from cortex.mesh import icosphere

    mesh = icosphere(args.n_nodes)
    zeta, _, p_exact = exact.sphere_test_case(mesh.points, False, args.eta_s, args.eta_b, args.eta_cb, seed=args.seed)
    zeta_mean_discrete = float(np.average(zeta, weights=mesh.node_areas))
    targets = E2_TARGETS.get(args.n_nodes)
    print(f"cortex validate: icosphere N={mesh.n_nodes}, method={args.method}, eta_s={args.eta_s:g}, "
          f"eta_b={args.eta_b:g}, eta_cb={args.eta_cb:g}")
    print(f"zeta = 1 + l=2..4 mixture (random_modes((2,3,4), seed={args.seed})); "
          f"exact P = 2 zeta_mean/R = {p_exact:.6g} (node-area mean of the nodal zeta: {zeta_mean_discrete:.6g})")
    all_met = True
    for k, mode in enumerate(MODE_CHOICES):
        fixed = mode == "fixed"
        _, v_exact, _ = exact.sphere_test_case(
            mesh.points, fixed, args.eta_s, args.eta_b, args.eta_cb, seed=args.seed)
        flow = solve_flow(mesh, zeta, eta_s=args.eta_s, eta_b=args.eta_b, eta_cb=args.eta_cb,
                          fixed_shape=fixed, method=args.method)
        e2, einf = exact.error_norms(flow.velocity, v_exact, mesh.node_areas)
        t = flow.timings
        print(f"\n{mode} sphere ({flow.info['size']} unknowns, nnz {flow.info['nnz']}, LU nnz {flow.info['lu_fill']})")
        print(f"  E_2   = {e2:.3e}")
        print(f"  E_inf = {einf:.3e}")
        print(f"  pressure P = {flow.pressure:.6g}  vs 2 zeta_mean/R = {p_exact:.6g}  "
              f"(rel. diff {(flow.pressure - p_exact) / p_exact:+.2e})")
        print(f"  residual = {flow.residual:.2e}")
        print(f"  timings: geometry {t['geometry'] * 1e3:.1f} ms, assembly {t['assembly'] * 1e3:.1f} ms, "
              f"solve {t['solve'] * 1e3:.1f} ms")
        if targets is None:
            print(f"  target: none at N={mesh.n_nodes} (MODEL targets at "
                  f"{', '.join(map(str, sorted(E2_TARGETS)))} nodes)")
        else:
            target = targets[k]
            met = e2 <= target
            all_met &= met
            print(f"  target E_2 <= {target:.1e}: {'met' if met else 'NOT MET'}")
    if targets is not None:
        print(f"\nMODEL targets at N={mesh.n_nodes}: {'all met' if all_met else 'NOT all met'}")
    return 0


# --------------------------------------------------------------------------- bench


def _cmd_bench_flow(args) -> int:
    from cortex.bench import DEFAULT_SIZES, LARGE_SIZE, bench_flow

    sizes = list(args.sizes) if args.sizes is not None else list(DEFAULT_SIZES)
    if args.large and LARGE_SIZE not in sizes:
        sizes.append(LARGE_SIZE)
    rows = bench_flow(sizes=tuple(sizes), repeats=args.repeats, methods=tuple(dict.fromkeys(args.methods)),
                      modes=tuple(dict.fromkeys(args.modes)), eta_cb=args.eta_cb, csv_path=args.csv,
                      progress=not args.quiet)
    return 1 if any(r.get("error") for r in rows) else 0


def _cmd_bench_furrow(args) -> int:
    from cortex.bench import FURROW_SIZES, bench_furrow, format_furrow_table

    rows = bench_furrow(sizes=tuple(args.sizes or FURROW_SIZES), steps=args.steps, integrator=args.integrator,
                        csv_path=args.csv)
    print(format_furrow_table(rows))
    return 0 if all(r["status"] == "completed" for r in rows) else 1


def _cmd_bench_scaling(args) -> int:
    from cortex import bench

    if args.solvers:
        rows = bench.bench_solvers(sizes=tuple(args.sizes or (642, 2562, 10242)), steps=args.steps or 16,
                                   csv_path=args.csv)
        print(bench.format_solver_table(rows))
    else:
        rows = bench.bench_scaling(sizes=tuple(args.sizes or bench.SCALING_SIZES), steps=args.steps or 10,
                                   csv_path=args.csv)
        print(bench.format_scaling_table(rows))
    return 0


def _cmd_bench_axisym(args) -> int:
    from cortex.axisym.bench import bench_axisym

    rows = bench_axisym(repeats=args.repeats, csv_path=args.csv)
    return 0 if all(r.get("meets_target") is not False for r in rows) else 1


# --------------------------------------------------------------------------- simulate

#: exit status per run status (cortex.simulation.run's Dataset attribute ``status``)
EXIT_STATUS = {"completed": 0, "stopped": 0, "unstable": 0, "failed": 1, "interrupted": 130}


def _one_line(text) -> str:
    return "; ".join(line.strip() for line in str(text).splitlines() if line.strip())


class ProgressBar:
    """``progress(info)`` callback of cortex.simulation.run drawing a tqdm bar on stderr.

    ``info`` holds the keys of cortex.config.PROGRESS_FIELDS (step, time, t_end, furrow_radius,
    step_wall_time). The bar's total is t_end; it shows the simulated time, the furrow radius
    and the steps per second (wall clock since the first step). A disabled bar does nothing;
    a callback error disables the bar instead of stopping the run.
    """

    def __init__(self, t_end: float, enabled: bool, file=None, min_interval: float = 0.2):
        self.t_end = float(t_end)
        self.enabled = enabled
        self.file = file
        self.min_interval = min_interval
        self.bar = None
        self._first = None  # (perf_counter, step) at the first call
        self._last_draw = 0.0

    def __call__(self, info) -> None:
        if not self.enabled:
            return
        try:
            import math
            import time

            now = time.perf_counter()
            step = int(info.get("step", 0))
            t = float(info.get("time", 0.0))
            if self.bar is None:
                from tqdm import tqdm

                self.bar = tqdm(total=self.t_end, file=self.file or sys.stderr, unit="t_a", dynamic_ncols=True,
                                bar_format="{l_bar}{bar}| t = {n:.4g}/{total:.4g} t_a [{elapsed}<{remaining}{postfix}]")
                self._first = (now - float(info.get("step_wall_time", 0.0) or 0.0), step - 1)
            elapsed = now - self._first[0]
            rate = (step - self._first[1]) / elapsed if elapsed > 0 else math.nan
            radius = info.get("furrow_radius")
            radius = f"{float(radius):.4f}" if radius is not None else "n/a"
            self.bar.n = min(max(t, 0.0), self.t_end)
            self.bar.set_postfix_str(f"step {step}, furrow radius {radius}, {rate:.3g} steps/s", refresh=False)
            if now - self._last_draw >= self.min_interval:
                self.bar.refresh()
                self._last_draw = now
        except Exception:  # never let drawing stop a run
            self.close()
            self.enabled = False

    def write(self, line: str) -> None:
        """A message line that does not break the bar."""
        if self.bar is not None:
            self.bar.write(line, file=self.file or sys.stderr)
        else:
            print(line, file=self.file or sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            try:
                self.bar.refresh()
                self.bar.close()
            except Exception:
                pass
            self.bar = None


def _check_output(output: str, config_path: str) -> str | None:
    """Why ``output`` cannot be written (a message), or None."""
    import os
    from pathlib import Path

    path = Path(output)
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        return f"-o {output}: is a folder, not a file name"
    if not folder.is_dir():
        return f"-o {output}: folder {str(folder)!r} does not exist"
    if not os.access(folder, os.W_OK):
        return f"-o {output}: folder {str(folder)!r} is not writable"
    try:
        if path.exists() and Path(config_path).exists() and path.samefile(config_path):
            return f"-o {output}: is the config file itself"
    except OSError:
        pass
    return None


def _cmd_simulate(args) -> int:
    from cortex.config import ConfigError, config_hash, resolve, to_yaml

    try:
        resolved = resolve(args.config, overrides=args.overrides)
    except ConfigError as exc:
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        return 2
    if args.dry_run:
        sys.stdout.write(to_yaml(resolved))
        print(f"# model: {resolved['model']} ({resolved['model_reason']})")
        print(f"# config_hash: {config_hash(resolved)}")
        return 0
    if args.output is None:
        print("error: -o/--output RUN.nc is required (or --dry-run)", file=sys.stderr)
        return 2
    problem = _check_output(args.output, args.config)
    if problem is not None:
        print(f"error: {problem}", file=sys.stderr)
        return 2

    try:
        from cortex.simulation import run
    except ImportError as exc:
        print(f"error: the simulation layer is not available ({_one_line(exc)})", file=sys.stderr)
        return 1
    bar = ProgressBar(resolved["time"]["t_end"], enabled=not args.quiet and (args.progress or sys.stderr.isatty()))
    try:
        ds = run(resolved, output=args.output, progress=bar, resume=args.resume, log=bar.write)
    except KeyboardInterrupt:
        bar.close()
        print("interrupted", file=sys.stderr)
        return 130
    except ValueError as exc:  # an input refused by the simulation layer (e.g. the mesh file)
        bar.close()
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - one line, no traceback
        bar.close()
        print(f"error: internal error: {type(exc).__name__}: {_one_line(exc)}", file=sys.stderr)
        return 1
    bar.close()
    attrs = getattr(ds, "attrs", {}) or {}
    status = attrs.get("status")
    code = EXIT_STATUS.get(status, 1)
    if status not in EXIT_STATUS:
        print(f"error: internal error: the run returned no known status (got {status!r}); "
              f"output {args.output}", file=sys.stderr)
    elif code != 0 or not args.quiet:
        when = attrs.get("status_time")
        when = f" at t = {float(when):.6g}" if when is not None else ""
        reason = attrs.get("status_reason")
        reason = f" ({reason})" if reason else ""
        message = attrs.get("status_message")
        message = f": {_one_line(message)}" if message else ""
        prefix = "error: " if code == 1 else ""
        print(f"{prefix}{status}{reason}{when}{message}; wrote {args.output}", file=sys.stderr)
    return code

# --------------------------------------------------------------------------- stability


def _cmd_stability(args) -> int:
    from cortex import checks
    from cortex.config import ConfigError, resolve

    try:
        resolved = resolve(args.config, overrides=args.overrides)
        checks.positive("--t-end", args.t_end)
        checks.positive("--rtol", args.rtol)
        if checks.positive("--growth", args.growth) <= 1:
            raise ValueError(f"--growth must be > 1, got {args.growth!r}")
        checks.integer("--max-trials", args.max_trials, 2)
        checks.integer("--min-steps", args.min_steps, 1)
        if checks.nonnegative("--divergence", args.divergence) and args.divergence <= 1:
            raise ValueError(f"--divergence must be > 1 (or 0: off), got {args.divergence!r}")
        if args.linear and resolved["model"] != "3d":
            raise ValueError(f"model: the linear estimate needs the 3d model, got {resolved['model']!r} "
                             "(use --no-linear)")
        if args.linear and resolved["physics"].get("fixed_shape"):
            raise ValueError("physics.fixed_shape: a fixed shape has no time-step limit")
    except (ConfigError, ValueError) as exc:
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        return 2
    problem = _check_output(args.output, args.config)
    if problem is not None:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    from cortex.io import save_dataset
    from cortex.stability import max_stable_dt

    def show(row):
        if not args.quiet:
            when = f" at t = {row['failure_time']:.4g}" if row["outcome"] == "unstable" else ""
            print(f"dt = {row['dt']:.6g}: {row['outcome']} ({row['status']}, {row['reason']}{when}; "
                  f"{row['steps']} steps, {row['wall_time']:.3g} s)", file=sys.stderr, flush=True)

    try:
        ds = max_stable_dt(resolved, t_end=args.t_end, rtol=args.rtol, growth=args.growth,
                           max_trials=args.max_trials, min_steps=args.min_steps,
                           divergence=args.divergence or None, progress=show,
                           linear=args.linear)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    save_dataset(ds, args.output)
    a = ds.attrs
    line = (f"dt_max = {a['dt_max']:.4g}, dt_unstable = {a['dt_unstable']:.4g} "
            f"({'bracketed' if a['bracketed'] else 'not bracketed'}; {a['model']} {a['integrator']}, "
            f"{'N' if a['model'] == '3d' else 'intervals'} = {a['resolution']}, "
            f"eta_cb = {a['eta_cb']:g})")
    if "dt_linear" in a:
        line += (f"; linear estimate (explicit Euler) {a['dt_linear']:.4g} on the initial shape, "
                 f"{a['dt_linear_end']:.4g} at t_end (smallest stable dt)")
    print(f"{line}; wrote {args.output}", file=sys.stderr)
    return 0


# --------------------------------------------------------------------------- export


def _cmd_export_vtk(args) -> int:
    from cortex.export import export_vtk

    pvd = export_vtk(args.run, args.out, n_phi=args.n_phi)
    print(pvd)
    return 0


# --------------------------------------------------------------------------- main


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    """Warnings of a command as one line each, ``warning: …`` (as errors are ``error: …``),
    without the source line Python's default shows."""
    kind = "" if issubclass(category, UserWarning) else f" ({category.__name__})"
    print(f"warning{kind}: {message}", file=sys.stderr if file is None else file)


def main(argv=None) -> int:
    """Run the ``cortex`` command line; returns the exit status (0 ok, 1 error, 2 usage)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) and usage errors (2)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    with warnings.catch_warnings():
        warnings.showwarning = _one_line_warning
        return _run(args)


def _run(args) -> int:
    try:
        return int(args.func(args))
    except (ValueError, OSError) as exc:  # ValueError includes numpy.linalg.LinAlgError
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
