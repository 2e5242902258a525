"""Scaling CSV -> log-log figure (rule plot_scaling)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

from cortex.plotting import plot_scaling

plot_scaling(snakemake.input[0], snakemake.output[0], dpi=snakemake.params.dpi)  # noqa: F821
