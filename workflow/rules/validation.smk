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
