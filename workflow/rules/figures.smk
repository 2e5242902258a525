# Figures (cortex.plotting), each marked for `snakemake --report` with its caption.

DPI = config["figures"]["dpi"]


rule plot_convergence:
    input:
        "results/validation/validation.nc",
    output:
        report("results/figures/convergence.png", caption="../report/convergence.rst",
               category="Validation"),
    params:
        dpi=DPI,
    log:
        "results/logs/figures/convergence.log",
    benchmark:
        "results/benchmarks/figures/convergence.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/plot_convergence.py"


rule plot_reference_neighbour:
    input:
        "results/validation/reference_neighbour.nc",
    output:
        report("results/figures/reference_neighbour.png", caption="../report/reference_neighbour.rst",
               category="Validation"),
    params:
        dpi=DPI,
    log:
        "results/logs/figures/reference_neighbour.log",
    benchmark:
        "results/benchmarks/figures/reference_neighbour.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/plot_reference_neighbour.py"


rule plot_accuracy_speed:
    input:
        validation="results/validation/validation.nc",
        accuracy="results/accuracy/accuracy.csv",
    output:
        report("results/figures/accuracy_speed.png", caption="../report/accuracy_speed.rst",
               category="Accuracy and speed"),
    params:
        dpi=DPI,
        time=config["accuracy"]["time"],
    log:
        "results/logs/figures/accuracy_speed.log",
    benchmark:
        "results/benchmarks/figures/accuracy_speed.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/plot_accuracy_speed.py"


rule plot_furrow_radius:
    input:
        lambda w: study_paths("furrow"),
    output:
        report("results/figures/furrow_radius.png", caption="../report/furrow_radius.rst",
               category="Furrow"),
    params:
        dpi=DPI,
    log:
        "results/logs/figures/furrow_radius.log",
    benchmark:
        "results/benchmarks/figures/furrow_radius.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/plot_furrow_radius.py"


rule plot_meridians:
    input:
        lambda w: meridian_runs(),
    output:
        report("results/figures/meridians.png", caption="../report/meridians.rst", category="Furrow"),
    params:
        dpi=DPI,
        times=config["figures"]["meridians"]["times"],
    log:
        "results/logs/figures/meridians.log",
    benchmark:
        "results/benchmarks/figures/meridians.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/plot_meridians.py"


rule plot_stability_map:
    input:
        "results/stability/stability.nc",
    output:
        report("results/figures/stability_map.png", caption="../report/stability_map.rst",
               category="Stability"),
    params:
        dpi=DPI,
    log:
        "results/logs/figures/stability_map.log",
    benchmark:
        "results/benchmarks/figures/stability_map.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/plot_stability_map.py"


# --------------------------------------------------------------------------- renders (pyvista)



rule render_shapes:
    input:
        lambda w: render_run(),
    output:
        report("results/figures/shapes.png", caption="../report/shapes.rst", category="Furrow",
               subcategory="Renders"),
    params:
        times=config["renders"]["times"],
    log:
        "results/logs/figures/shapes.log",
    benchmark:
        "results/benchmarks/figures/shapes.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/render_shapes.py"


rule animate:
    input:
        lambda w: render_run(),
    output:
        report("results/figures/furrow.gif", caption="../report/animation.rst", category="Furrow",
               subcategory="Renders"),
    params:
        fps=config["renders"]["fps"],
    log:
        "results/logs/figures/animate.log",
    benchmark:
        "results/benchmarks/figures/animate.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/animate.py"
