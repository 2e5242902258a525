"""Command-line interface: ``cortex`` (also ``python -m cortex``).

    cortex validate [--n-nodes 2562] [--method collocation] [--eta-b 1.0] [--eta-cb 1e-6]
    cortex bench flow [--sizes 162 642 ...] [--large] [--repeats 3] [--methods ...] [--modes ...] [--csv FILE]
    cortex bench axisym [--repeats 3] [--csv FILE]
    cortex bench furrow [--sizes 642 2562] [--steps 20] [--integrator NAME] [--csv FILE]

Bad arguments give an argparse usage message (exit 2); an invalid value rejected by the library
(ValueError) gives ``error: <message>`` on stderr (exit 1).
"""

from __future__ import annotations

import argparse
import sys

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
        description="Active viscous cortex of a cell on triangulated surfaces: validation and benchmarks.",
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
    bench.set_defaults(func=lambda args: _missing(bench, "a benchmark (flow, axisym or furrow)"))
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


def _cmd_bench_axisym(args) -> int:
    from cortex.axisym.bench import bench_axisym

    rows = bench_axisym(repeats=args.repeats, csv_path=args.csv)
    return 0 if all(r.get("meets_target") is not False for r in rows) else 1


# --------------------------------------------------------------------------- main


def main(argv=None) -> int:
    """Run the ``cortex`` command line; returns the exit status (0 ok, 1 error, 2 usage)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) and usage errors (2)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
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
