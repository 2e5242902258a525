"""One trajectory: the base run config + the swept keys -> NetCDF (rule simulate).

The same as `cortex simulate run.yaml -o run.nc --set key=value ...`, except that a run which
ends failed is kept as a result (its status is in the file) instead of failing the job."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

import cortex

overrides = list(snakemake.params.overrides)  # noqa: F821
print("overrides:", " ".join(overrides))
ds = cortex.simulate(snakemake.input.config, output=snakemake.output[0], overrides=overrides)  # noqa: F821
print(f"status {ds.attrs['status']} ({ds.attrs['status_reason']}): {ds.attrs['status_message']}; "
      f"{ds.attrs['n_steps']} steps, wall time {ds.attrs['wall_time']:.3g} s")
