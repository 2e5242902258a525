# cortex pipeline (ROADMAP.md section 2). Run from the repository: `snakemake -j2`
# (or `snakemake --profile workflow/profiles/local`; a cluster: --profile workflow/profiles/slurm).
# Physics lives in the `cortex` package; the rules only map the configured sweeps to files
# (patterns in workflow/rules/common.smk) and the scripts only call the package.
#
# The default config and the schema are found next to this Snakefile, so
# `snakemake --snakefile /path/to/Snakefile --directory OUT` also works (results go to OUT).
# `--configfile` files are merged over config/config.yaml; the result is validated below
# (closed at every level; run sections against the package's cortex/schemas/run.yaml).
# Schema defaults are not injected (set_default=False): run sections must keep the scene's
# defaults for missing keys, and every pipeline default is written in config/config.yaml.

import os
import sys

from snakemake.exceptions import WorkflowError
from snakemake.utils import min_version, validate

min_version("8.0")


configfile: os.path.join(workflow.basedir, "config", "config.yaml")


try:
    validate(config, os.path.join(workflow.basedir, "config", "schema.yaml"), set_default=False)
except WorkflowError as error:  # one line naming the key instead of the schema dump
    import jsonschema

    cause = error.__context__  # validate() raises WorkflowError while handling the ValidationError
    if not isinstance(cause, jsonschema.ValidationError):
        raise
    key = ".".join(str(part) for part in cause.absolute_path) or "(top level)"
    raise WorkflowError(f"Error validating config file: {key}: {cause.message}") from None


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/validation.smk"
include: "workflow/rules/furrow.smk"
include: "workflow/rules/stability.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/depth.smk"
include: "workflow/rules/performance.smk"
include: "workflow/rules/export.smk"


# cheap jobs run on the submitting node under a cluster profile
localrules:
    all,
    run_config,
    aggregate_validation,
    aggregate_reference_neighbour,
    aggregate_viscosity_ratio,
    accuracy_table,
    stability_table,
    depth_table,
    plot_reachable_depth,
    plot_scaling,
    export,
    plot_convergence,
    plot_reference_neighbour,
    plot_accuracy_speed,
    plot_furrow_radius,
    plot_meridians,
    plot_stability_map,
    plot_viscosity_ratio,
    render_shapes,
    animate,


rule all:
    input:
        rules.aggregate_validation.output,
        rules.aggregate_reference_neighbour.output,
        rules.aggregate_viscosity_ratio.output,
        rules.accuracy_table.output,
        rules.stability_table.output,
        rules.depth_table.output,
        rules.plot_reachable_depth.output,
        rules.export.output,
        figure_files(),
        render_files(),
    default_target: True
