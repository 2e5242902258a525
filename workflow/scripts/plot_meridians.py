"""Furrow trajectories at one parameter point -> meridian outlines (rule plot_meridians)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

from cortex.io import load_dataset
from cortex.plotting import plot_meridians

p = snakemake.params  # noqa: F821
plot_meridians([load_dataset(f) for f in snakemake.input], p.times, snakemake.output[0], dpi=p.dpi)  # noqa: F821
