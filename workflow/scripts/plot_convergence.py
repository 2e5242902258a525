"""Aggregated validation Dataset -> convergence figure (rule plot_convergence)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

from cortex.io import load_dataset
from cortex.plotting import plot_convergence

plot_convergence(load_dataset(snakemake.input[0]), snakemake.output[0], dpi=snakemake.params.dpi)  # noqa: F821
