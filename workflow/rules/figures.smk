# Figures (cortex.plotting), each marked for `snakemake --report` with its caption.

FIGURES = RESULTS + "/figures"
DPI = config["figures"]["dpi"]


rule plot_convergence:
    input:
        RESULTS + "/validation/validation.nc",
    output:
        report(FIGURES + "/convergence.png", caption="../report/convergence.rst",
               category="Validation"),
    params:
        dpi=DPI,
    log:
        RESULTS + "/logs/figures/convergence.log",
    benchmark:
        RESULTS + "/benchmarks/figures/convergence.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/plot_convergence.py"


rule plot_reference_neighbour:
    input:
        RESULTS + "/validation/reference_neighbour.nc",
    output:
        report(FIGURES + "/reference_neighbour.png", caption="../report/reference_neighbour.rst",
               category="Validation"),
    params:
        dpi=DPI,
    log:
        RESULTS + "/logs/figures/reference_neighbour.log",
    benchmark:
        RESULTS + "/benchmarks/figures/reference_neighbour.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/plot_reference_neighbour.py"


rule plot_accuracy_speed:
    input:
        validation=RESULTS + "/validation/validation.nc",
        accuracy=RESULTS + "/accuracy/accuracy.csv",
    output:
        report(FIGURES + "/accuracy_speed.png", caption="../report/accuracy_speed.rst",
               category="Accuracy and speed"),
    params:
        dpi=DPI,
        time=config["accuracy"]["time"],
    log:
        RESULTS + "/logs/figures/accuracy_speed.log",
    benchmark:
        RESULTS + "/benchmarks/figures/accuracy_speed.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/plot_accuracy_speed.py"


rule plot_furrow_radius:
    input:
        lambda w: study_paths("furrow"),
    output:
        report(FIGURES + "/furrow_radius.png", caption="../report/furrow_radius.rst",
               category="Furrow"),
    params:
        dpi=DPI,
    log:
        RESULTS + "/logs/figures/furrow_radius.log",
    benchmark:
        RESULTS + "/benchmarks/figures/furrow_radius.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/plot_furrow_radius.py"


rule plot_meridians:
    input:
        lambda w: meridian_runs(),
    output:
        report(FIGURES + "/meridians.png", caption="../report/meridians.rst", category="Furrow"),
    params:
        dpi=DPI,
        times=config["figures"]["meridians"]["times"],
    log:
        RESULTS + "/logs/figures/meridians.log",
    benchmark:
        RESULTS + "/benchmarks/figures/meridians.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/plot_meridians.py"


rule plot_stability_map:
    input:
        RESULTS + "/stability/stability.csv",
    output:
        report(FIGURES + "/stability_map.png", caption="../report/stability_map.rst",
               category="Stability"),
    params:
        dpi=DPI,
    log:
        RESULTS + "/logs/figures/stability_map.log",
    benchmark:
        RESULTS + "/benchmarks/figures/stability_map.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/plot_stability_map.py"


def figure_files():
    files = [FIGURES + f"/{name}.png" for name in
             ("convergence", "reference_neighbour", "accuracy_speed", "furrow_radius", "stability_map")]
    if meridian_runs():
        files.append(FIGURES + "/meridians.png")
    return files


# --------------------------------------------------------------------------- renders (pyvista)

RENDERS = config["renders"]


rule render_shapes:
    input:
        lambda w: render_run(),
    output:
        report(FIGURES + "/shapes.png", caption="../report/shapes.rst", category="Furrow",
               subcategory="Renders"),
    params:
        times=RENDERS["times"],
    log:
        RESULTS + "/logs/figures/shapes.log",
    benchmark:
        RESULTS + "/benchmarks/figures/shapes.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/render_shapes.py"


rule animate:
    input:
        lambda w: render_run(),
    output:
        report(FIGURES + "/furrow.gif", caption="../report/animation.rst", category="Furrow",
               subcategory="Renders"),
    params:
        fps=RENDERS["fps"],
    log:
        RESULTS + "/logs/figures/animate.log",
    benchmark:
        RESULTS + "/benchmarks/figures/animate.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/animate.py"


def render_files():
    """The renders, when enabled and the furrow grid has a 3D run at their parameters."""
    if not RENDERS["enabled"] or render_run() is None:
        return []
    return [FIGURES + "/shapes.png", FIGURES + "/furrow.gif"]
