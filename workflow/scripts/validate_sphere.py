"""One sphere validation case -> NetCDF (rule validate_sphere)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

from cortex.io import save_dataset
from cortex.validation import validate_case

w = snakemake.wildcards  # noqa: F821
degree, rings = (int(x) for x in w.fit[1:].split("r"))
ds = validate_case(int(w.n), w.method, w.mode, float(w.eb), seed=int(w.seed), eta_cb=float(w.ecb),
                   fit_degree=degree, fit_rings=rings, reference_neighbour=int(w.rn))
print(ds.attrs["title"], "E2 =", float(ds["E2"]), "Einf =", float(ds["Einf"]))
save_dataset(ds, snakemake.output[0])  # noqa: F821
