"""One depth-study trajectory: the depth run config + (N, integrator, dt, regularisation) -> NetCDF
(rule depth_run). A run that ends unstable or failed is a result (its status is in the file)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

import cortex

overrides = list(snakemake.params.overrides)  # noqa: F821
print("overrides:", " ".join(overrides))
ds = cortex.simulate(dict(snakemake.params.run), output=snakemake.output[0], overrides=overrides)  # noqa: F821
print(f"status {ds.attrs['status']} ({ds.attrs['status_reason']}): {ds.attrs['status_message']}; "
      f"{ds.attrs['n_steps']} steps, wall time {ds.attrs['wall_time']:.3g} s")
