"""The run config of a base (without its swept keys) -> YAML (rule run_config)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

import yaml

from cortex.io import atomic_output

with atomic_output(snakemake.output[0]) as tmp, open(tmp, "w") as fh:  # noqa: F821
    fh.write("# run config of these trajectories without the swept keys (set per run by --set)\n")
    yaml.safe_dump(snakemake.params.run, fh, sort_keys=True)  # noqa: F821
print(open(snakemake.output[0]).read())  # noqa: F821
