"""Every trajectory -> the shape-evolution summary (CSV + NetCDF) and
results/export/cortex_dataset.nc (rule export)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

from cortex.io import save_dataset
from cortex.summary import export_dataset, study_table, write_summary

table = study_table({name: snakemake.input[name] for name in ("furrow", "accuracy")})  # noqa: F821
write_summary(table, snakemake.output.csv, snakemake.output.nc)  # noqa: F821
save_dataset(export_dataset(table), snakemake.output.dataset)  # noqa: F821
print(table.to_string())
