"""Stability cells -> one Dataset + one CSV row per cell (rule stability_table)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

from cortex.io import atomic_output, save_dataset
from cortex.stability import cell_table, gather

ds = gather(snakemake.input)  # noqa: F821
save_dataset(ds, snakemake.output.nc)  # noqa: F821
table = cell_table(ds)
with atomic_output(snakemake.output.csv) as tmp:  # noqa: F821
    table.to_csv(tmp, index=False)
print(table.to_string())
