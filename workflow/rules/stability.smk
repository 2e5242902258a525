# Stability map (issue 11): one job per (model, N, eta_cb, integrator) of the stability grid, each
# the bisection of `cortex stability` (cortex.stability.max_stable_dt: every trial run to the
# study's time.t_end, the grid's dt as the first trial, plus the linear estimate on the initial
# and the last stable shape), gathered into one Dataset + CSV (cortex.stability.gather).

STABILITY_CELL = "results/stability/cells/{base}/{model}_N{res}/eb{eb}_zh{zh}_ecb{ecb}/{integrator}_dt{dt}.nc"


def stability_cells():
    """Every cell file of the stability grid (its dt: the first trial of the bisection)."""
    runs = grid_runs("stability", config["stability"]["grid"])
    return list(dict.fromkeys(STABILITY_CELL.format(**w) for w in runs))


rule stability_cell:
    input:
        config=RUN_BASE,
    output:
        STABILITY_CELL,
    params:
        overrides=run_overrides,
        t_end=lambda w: _value(BASES[w.base], "time.t_end"),
        bisection=config["stability"]["bisection"],
    log:
        log_of(STABILITY_CELL),
    benchmark:
        benchmark_of(STABILITY_CELL)
    threads: 1
    resources:
        **resources_of("simulate"),
    script:
        "../scripts/stability_cell.py"


rule stability_table:
    input:
        lambda w: stability_cells(),
    output:
        csv="results/stability/stability.csv",
        nc="results/stability/stability.nc",
    log:
        "results/logs/stability/stability_table.log",
    benchmark:
        "results/benchmarks/stability/stability_table.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/stability_table.py"
