"""3D flow solver benchmark (same as `cortex bench flow`).

Usage: python benchmarks/bench_flow.py [--sizes 162 642 2562 10242] [--large] [--repeats 3]
       [--methods collocation least-squares] [--modes fixed deformable] [--csv results/bench_flow.csv]
"""

import sys

from cortex.cli import main

if __name__ == "__main__":
    raise SystemExit(main(["bench", "flow", *sys.argv[1:]]))
