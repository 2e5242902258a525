"""Log-log figure of the scaling study (``cortex bench scaling --csv FILE``): wall and CPU time of a
cold deformable flow solve and of a warm furrow step, and the peak memory, against N, with the
exponents fitted from 2562 nodes up (:func:`cortex.bench.fit_exponent`).

Usage: python benchmarks/scaling_figure.py results/bench_scaling.csv results/figures/scaling.png
"""

from __future__ import annotations

import sys


def scaling_figure(csv_path: str, out_path: str) -> None:
    from cortex.plotting import plot_scaling

    plot_scaling(csv_path, out_path, dpi=120)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    scaling_figure(sys.argv[1], sys.argv[2])
