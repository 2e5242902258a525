# Sphere validation sweep: N x method x mode x eta_b/eta_s, one NetCDF per case,
# then one aggregate Dataset, the fitted convergence orders and a figure.

VALIDATION = config["validation"]


wildcard_constraints:
    n=r"\d+",
    method=r"[a-z-]+",
    mode=r"fixed|deformable",
    ratio=r"[0-9.eE+-]+",


def validation_cases(wildcards=None):
    """Every case file of the configured sweep."""
    return expand(
        "results/validation/N{n}_{method}_{mode}_eb{ratio}.nc",
        n=VALIDATION["sizes"],
        method=VALIDATION["methods"],
        mode=VALIDATION["modes"],
        ratio=VALIDATION["eta_b_ratios"],
    )


rule validate_sphere:
    output:
        "results/validation/N{n}_{method}_{mode}_eb{ratio}.nc",
    params:
        seed=VALIDATION["seed"],
        eta_cb=VALIDATION["eta_cb"],
    threads: 1
    script:
        "../scripts/validate_sphere.py"


rule aggregate_validation:
    input:
        validation_cases,
    output:
        nc="results/validation/validation.nc",
        csv="results/validation/convergence.csv",
    script:
        "../scripts/aggregate_validation.py"


rule plot_convergence:
    input:
        rules.aggregate_validation.output.nc,
    output:
        "results/figures/convergence.png",
    script:
        "../scripts/plot_convergence.py"
