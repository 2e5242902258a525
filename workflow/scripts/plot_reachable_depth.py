"""Depth runs -> reachable-depth figure (rule plot_reachable_depth)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

from cortex.plotting import plot_reachable_depth

plot_reachable_depth(list(snakemake.input.runs), snakemake.output[0], dpi=snakemake.params.dpi,  # noqa: F821
                     reference=snakemake.input.reference)  # noqa: F821
