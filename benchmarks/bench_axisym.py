"""Axisymmetric solver benchmark (same as `cortex bench axisym`).

Usage: python benchmarks/bench_axisym.py [--repeats 3] [--csv results/bench_axisym.csv]
"""

import argparse

from cortex.axisym.bench import bench_axisym


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--csv", default=None, help="also write the rows as CSV")
    args = parser.parse_args(argv)
    rows = bench_axisym(repeats=args.repeats, csv_path=args.csv)
    return 0 if all(r["meets_target"] is not False for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
