"""Viscosity-ratio validation -> E2 against eta_b/eta_s (rule plot_viscosity_ratio)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

from cortex.plotting import plot_viscosity_ratio

plot_viscosity_ratio(snakemake.input[0], snakemake.output[0], dpi=snakemake.params.dpi)  # noqa: F821
