# Scaling study (issue 10): `cortex bench scaling` over config scaling.sizes -> CSV -> log-log
# figure. The bench job takes every core of the run (threads: workflow.cores), so no other job
# shares the machine while it times; its numbers are this machine's, at the load it records.


rule bench_scaling:
    output:
        "results/performance/scaling.csv",
    params:
        sizes=config["scaling"]["sizes"],
        steps=config["scaling"]["steps"],
        repeats=config["scaling"]["repeats"],
    log:
        "results/logs/performance/bench_scaling.log",
    benchmark:
        "results/benchmarks/performance/bench_scaling.tsv"
    threads: workflow.cores
    resources:
        **resources_of("simulate"),
    script:
        "../scripts/bench_scaling.py"


rule plot_scaling:
    input:
        "results/performance/scaling.csv",
    output:
        report("results/figures/scaling.png", caption="../report/scaling.rst", category="Accuracy and speed"),
    params:
        dpi=config["figures"]["dpi"],
    log:
        "results/logs/figures/scaling.log",
    benchmark:
        "results/benchmarks/figures/scaling.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/plot_scaling.py"
