# Trajectories: one `cortex simulate` run per file, its run config written once per base
# (results/runs/<base>/run.yaml) and the swept keys set with --set. The furrow, accuracy and
# stability studies share this rule (a run with the same parameters is computed once).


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
        python=sys.executable,
        sets=cli_overrides,
    log:
        log_of(RUN),
    benchmark:
        benchmark_of(RUN)
    threads: 1
    resources:
        **resources_of("simulate"),
    shell:
        "{params.python} -m cortex simulate {input.config} -o {output} {params.sets} > {log} 2>&1"


rule accuracy_table:
    input:
        runs=lambda w: study_paths("accuracy"),
        reference=lambda w: accuracy_reference(),
    output:
        RESULTS + "/accuracy/accuracy.csv",
    params:
        time=config["accuracy"]["time"],
    log:
        RESULTS + "/logs/accuracy/accuracy_table.log",
    benchmark:
        RESULTS + "/benchmarks/accuracy/accuracy_table.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/accuracy_table.py"
