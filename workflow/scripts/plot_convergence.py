"""Aggregated validation Dataset -> convergence figure (rule plot_convergence)."""
from cortex.io import load_dataset
from cortex.plotting import plot_convergence

plot_convergence(load_dataset(snakemake.input[0]), snakemake.output[0])  # noqa: F821
