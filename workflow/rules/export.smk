# The shape-evolution summary of every run (CSV + NetCDF) and the exported dataset.


rule export:
    input:
        furrow=lambda w: study_paths("furrow"),
        accuracy=lambda w: study_paths("accuracy") + [accuracy_reference()],
        stability=lambda w: study_paths("stability"),
    output:
        dataset=RESULTS + "/export/cortex_dataset.nc",
        csv=report(RESULTS + "/export/summary.csv", caption="../report/summary.rst",
                   category="Furrow", subcategory="Summary"),
        nc=RESULTS + "/export/summary.nc",
    log:
        RESULTS + "/logs/export/export.log",
    benchmark:
        RESULTS + "/benchmarks/export/export.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/export.py"
