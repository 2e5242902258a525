"""One sphere validation case -> NetCDF (rule validate_sphere)."""
from cortex.io import save_dataset
from cortex.validation import validate_case

w, p = snakemake.wildcards, snakemake.params  # noqa: F821 (injected by snakemake)
ds = validate_case(int(w.n), w.method, w.mode, float(w.ratio), seed=p.seed, eta_cb=p.eta_cb)
save_dataset(ds, snakemake.output[0])  # noqa: F821
