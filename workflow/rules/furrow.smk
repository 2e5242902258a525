# Trajectories: one cortex.simulate run per file (as `cortex simulate run.yaml --set ...`), its
# run config written once per base (results/runs/<base>/run.yaml), the swept keys set as
# overrides. The furrow, accuracy and stability studies share this rule (a run with the same
# parameters is computed once). A run that ends unstable or failed is a result (its status is
# in the file), not a failed job; only a refused config or a crash stops the pipeline.


rule run_config:
    output:
        RUN_BASE,
    params:
        run=lambda w: BASES[w.base],
    log:
        log_of(RUN_BASE),
    benchmark:
        benchmark_of(RUN_BASE)
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/write_run_config.py"


rule simulate:
    input:
        config=RUN_BASE,
    output:
        RUN,
    params:
        overrides=run_overrides,
    log:
        log_of(RUN),
    benchmark:
        benchmark_of(RUN)
    threads: 1
    resources:
        **resources_of("simulate"),
    script:
        "../scripts/simulate.py"


rule accuracy_table:
    input:
        runs=lambda w: study_paths("accuracy"),
        reference=lambda w: accuracy_reference(),
    output:
        "results/accuracy/accuracy.csv",
    params:
        time=config["accuracy"]["time"],
    log:
        "results/logs/accuracy/accuracy_table.log",
    benchmark:
        "results/benchmarks/accuracy/accuracy_table.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/accuracy_table.py"
