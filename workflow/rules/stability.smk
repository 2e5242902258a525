# Stability map: the short runs of the stability grid (rule simulate), one row each (status,
# reason and time of a failure).


rule stability_table:
    input:
        lambda w: study_paths("stability"),
    output:
        csv="results/stability/stability.csv",
        nc="results/stability/stability.nc",
    params:
        study="stability",
    log:
        "results/logs/stability/stability_table.log",
    benchmark:
        "results/benchmarks/stability/stability_table.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/summary_table.py"
