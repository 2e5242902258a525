"""Validation cases -> one Dataset + the convergence table (rules aggregate_validation,
aggregate_reference_neighbour)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

from cortex.io import save_dataset
from cortex.validation import aggregate_validation, convergence_table, write_convergence_csv

ds = aggregate_validation(snakemake.input)  # noqa: F821
save_dataset(ds, snakemake.output.nc)  # noqa: F821
write_convergence_csv(convergence_table(ds), snakemake.output.csv)  # noqa: F821
print(ds)
