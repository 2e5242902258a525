"""Trajectories -> one summary row each, CSV + NetCDF (rule stability_table)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

from cortex.summary import summary_table, write_summary

table = summary_table(snakemake.input, snakemake.params.study)  # noqa: F821
write_summary(table, snakemake.output.csv, snakemake.output.nc)  # noqa: F821
print(table.to_string())
