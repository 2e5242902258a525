# The shape-evolution summary of every run (CSV + NetCDF) and the exported dataset.


rule export:
    input:
        furrow=lambda w: study_paths("furrow"),
        accuracy=lambda w: study_paths("accuracy") + [accuracy_reference()],
    output:
        dataset="results/export/cortex_dataset.nc",
        csv=report("results/export/summary.csv", caption="../report/summary.rst",
                   category="Furrow", subcategory="Summary"),
        nc="results/export/summary.nc",
    log:
        "results/logs/export/export.log",
    benchmark:
        "results/benchmarks/export/export.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/export.py"
