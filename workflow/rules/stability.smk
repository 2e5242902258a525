# Stability map: the short runs of the stability grid (rule simulate), one row each (status,
# reason and time of a failure).


rule stability_table:
    input:
        lambda w: study_paths("stability"),
    output:
        csv=RESULTS + "/stability/stability.csv",
        nc=RESULTS + "/stability/stability.nc",
    params:
        study="stability",
    log:
        RESULTS + "/logs/stability/stability_table.log",
    benchmark:
        RESULTS + "/benchmarks/stability/stability_table.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/summary_table.py"
