# cortex pipeline (ROADMAP.md §2). Run from the repository: `snakemake -j2`
# (or `snakemake --profile workflow/profiles/local`). Physics lives in the `cortex` package;
# the rules only map the configured sweep to files and the scripts only call the package.
#
# The default config and the schema are found next to this Snakefile, so
# `snakemake --snakefile /path/to/Snakefile --directory OUT` also works (results go to OUT).
# `--configfile` / `--config` override the defaults; the result is validated below.

import os

from snakemake.utils import validate

configfile: os.path.join(workflow.basedir, "config", "config.yaml")


validate(config, "config/schema.yaml")


include: "workflow/rules/validation.smk"


rule all:
    input:
        rules.aggregate_validation.output,
        rules.plot_convergence.output,
    default_target: True
