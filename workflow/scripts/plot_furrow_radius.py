"""Furrow trajectories -> furrow radius over time, small multiples (rule plot_furrow_radius)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

from cortex.io import load_dataset
from cortex.plotting import plot_furrow_radius

plot_furrow_radius([load_dataset(f) for f in snakemake.input], snakemake.output[0], dpi=snakemake.params.dpi)  # noqa: F821
