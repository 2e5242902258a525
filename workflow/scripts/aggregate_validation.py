"""All validation cases -> one Dataset + the convergence table (rule aggregate_validation)."""
from cortex.io import save_dataset
from cortex.validation import aggregate_validation, convergence_table, write_convergence_csv

ds = aggregate_validation(snakemake.input)  # noqa: F821 (injected by snakemake)
save_dataset(ds, snakemake.output.nc)  # noqa: F821
write_convergence_csv(convergence_table(ds), snakemake.output.csv)  # noqa: F821
