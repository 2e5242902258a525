"""Depth runs -> reachable-depth table, CSV and NetCDF (rule depth_table)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

from cortex.depth import reachable_depth

table = reachable_depth(list(snakemake.input.runs), snakemake.input.reference)  # noqa: F821
table.to_netcdf(snakemake.output.nc)  # noqa: F821
table.to_dataframe().to_csv(snakemake.output.csv, index=False)  # noqa: F821
print(table.to_dataframe().to_string())
