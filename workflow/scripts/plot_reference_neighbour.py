"""Reference-neighbour grid -> E2 against the neighbour index (rule plot_reference_neighbour)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

from cortex.io import load_dataset
from cortex.plotting import plot_reference_neighbour

plot_reference_neighbour(load_dataset(snakemake.input[0]), snakemake.output[0], dpi=snakemake.params.dpi)  # noqa: F821
