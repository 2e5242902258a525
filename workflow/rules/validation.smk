# Sphere validation against the exact flows: one NetCDF per case (every parameter in its path),
# aggregated per grid; the fitted convergence orders.


rule validate_sphere:
    output:
        VALIDATION_CASE,
    log:
        log_of(VALIDATION_CASE),
    benchmark:
        benchmark_of(VALIDATION_CASE)
    threads: 1
    resources:
        **resources_of("solve"),
    script:
        "../scripts/validate_sphere.py"


rule aggregate_validation:
    input:
        lambda w: validation_cases("validation"),
    output:
        nc="results/validation/validation.nc",
        csv="results/validation/convergence.csv",
    log:
        "results/logs/validation/aggregate_validation.log",
    benchmark:
        "results/benchmarks/validation/aggregate_validation.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/aggregate_validation.py"


rule aggregate_reference_neighbour:
    input:
        lambda w: validation_cases("reference_neighbour"),
    output:
        nc="results/validation/reference_neighbour.nc",
        csv="results/validation/reference_neighbour.csv",
    log:
        "results/logs/validation/aggregate_reference_neighbour.log",
    benchmark:
        "results/benchmarks/validation/aggregate_reference_neighbour.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/aggregate_validation.py"


# E2 against eta_b/eta_s (issue 11): the cases of the viscosity_ratio grid (rule validate_sphere,
# shared with the other grids), aggregated, and its figure.
rule aggregate_viscosity_ratio:
    input:
        lambda w: validation_cases("viscosity_ratio"),
    output:
        nc="results/validation/viscosity_ratio.nc",
        csv="results/validation/viscosity_ratio.csv",
    log:
        "results/logs/validation/aggregate_viscosity_ratio.log",
    benchmark:
        "results/benchmarks/validation/aggregate_viscosity_ratio.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/aggregate_validation.py"


rule plot_viscosity_ratio:
    input:
        "results/validation/viscosity_ratio.nc",
    output:
        report("results/figures/viscosity_ratio.png", caption="../report/viscosity_ratio.rst",
               category="Validation"),
    params:
        dpi=config["figures"]["dpi"],
    log:
        "results/logs/figures/viscosity_ratio.log",
    benchmark:
        "results/benchmarks/figures/viscosity_ratio.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/plot_viscosity_ratio.py"
