"""Log-log figure of the scaling study (``cortex bench scaling --csv FILE``): wall and CPU time of a
cold deformable flow solve and of a warm furrow step, and the peak memory, against N, with the
exponents fitted from 2562 nodes up (:func:`cortex.bench.fit_exponent`).

Usage: python benchmarks/scaling_figure.py results/bench_scaling.csv results/figures/scaling.png
"""

from __future__ import annotations

import csv
import sys


def scaling_figure(csv_path: str, out_path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cortex.bench import fit_exponent

    with open(csv_path, newline="") as fh:
        rows = [{k: (v if k == "load" else float(v)) for k, v in r.items()} for r in csv.DictReader(fh)]
    n = [r["n_nodes"] for r in rows]
    fig, (ax_t, ax_m) = plt.subplots(1, 2, figsize=(10, 4))
    for key, label, style in (("flow_s", "cold flow solve", "o-"), ("flow_cpu_s", "cold flow solve (CPU)", "o--"),
                              ("step_s", "warm furrow step", "s-"), ("step_cpu_s", "warm furrow step (CPU)", "s--")):
        ax_t.loglog(n, [r[key] for r in rows], style, label=f"{label}: N^{fit_exponent(rows, key):.2f}")
    ax_t.set_xlabel("nodes N")
    ax_t.set_ylabel("time [s]")
    ax_t.legend(fontsize=8)
    ax_t.grid(True, which="both", alpha=0.3)
    ax_m.loglog(n, [r["rss_peak_mib"] for r in rows], "o-", label=f"peak RSS: N^{fit_exponent(rows, 'rss_peak_mib'):.2f}")
    ax_m.axhline(2048, color="grey", ls=":", label="2 GiB target")
    ax_m.set_xlabel("nodes N")
    ax_m.set_ylabel("memory [MiB]")
    ax_m.legend(fontsize=8)
    ax_m.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"cortex bench scaling (load {rows[-1]['load']})", fontsize=9)
    fig.tight_layout()
    fig.savefig(out_path, dpi=120)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    scaling_figure(sys.argv[1], sys.argv[2])
