"""Validation Dataset + accuracy table -> error against wall time (rule plot_accuracy_speed)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

from cortex.io import load_dataset
from cortex.plotting import plot_accuracy_speed

i, p = snakemake.input, snakemake.params  # noqa: F821
plot_accuracy_speed(load_dataset(i.validation), i.accuracy, snakemake.output[0], time=p.time, dpi=p.dpi)  # noqa: F821
