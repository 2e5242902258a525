# Reachable furrow depth (issue 11, item 2): one furrow run per (N, integrator, dt) x local fit x
# mesh regularisation (a label of cortex.depth.regularisation_label: the mesh.regularisation method,
# -flips, -remesh[-curvature], -flow<fraction>), run until it fails, reaches time.furrow_stop or
# t_end; the table (cortex.depth.reachable_depth) holds where and why each run ended and how far
# the regularised furrow-radius curve is from the unregularised one; the figure shows the curves.
# The runs are their own rule (not `simulate`): the regularisation is one more swept key.

DEPTH_RUN = "results/depth/{base}/N{res}_{integrator}_dt{dt}_fit{fit}_{reg}.nc"

from cortex.depth import label_pattern, regularisation_settings

for _reg in config["depth"]["regularisations"]:  # the depth table's labels: refused here, by name
    try:
        regularisation_settings(_reg)
    except ValueError as error:
        raise WorkflowError(f"Error validating config file: {error}") from None


def depth_runs():
    """Every trajectory file of the depth study (config section `depth`)."""
    section = config["depth"]
    base = base_name(study_run("depth"))
    fits = [f"d{f['degree']}r{f['rings']}" for f in section["fits"]]
    paths = []
    for entry in section["grid"]:
        for res, dt, integrator in itertools.product(entry["resolution"], entry["dt"], entry["integrator"]):
            for fit, reg in itertools.product(fits, section["regularisations"]):
                paths.append(DEPTH_RUN.format(base=base, res=int(res), integrator=integrator, dt=num(dt), fit=fit,
                                              reg=reg))
    return list(dict.fromkeys(paths))


def depth_overrides(w):
    degree, rings = w.fit[1:].split("r")
    settings = regularisation_settings(w.reg)
    return ["model=3d", f"mesh.n_nodes={int(w.res)}", f"time.dt={float(w.dt)!r}", f"time.integrator={w.integrator}",
            f"solver.fit_degree={int(degree)}", f"solver.fit_rings={int(rings)}",
            *(f"mesh.regularisation.{key}={str(value).lower() if isinstance(value, bool) else value}"
              for key, value in settings.items())]


rule depth_run:
    output:
        DEPTH_RUN,
    wildcard_constraints:
        reg=label_pattern(),
    params:
        run=lambda w: BASES[w.base],
        overrides=depth_overrides,
    log:
        log_of(DEPTH_RUN),
    benchmark:
        benchmark_of(DEPTH_RUN)
    threads: 1
    resources:
        **resources_of("simulate"),
    script:
        "../scripts/depth_run.py"


DEPTH_REFERENCE = "results/depth/{base}/axisymmetric_reference.nc"


def depth_reference():
    return DEPTH_REFERENCE.format(base=base_name(study_run("depth")))


# the 1D furrow of the same physics, the depths' reference (adaptive ROS2, tolerance 1e-5 R), on
# 400 intervals: on the default 200 the 1D run itself ends with a grid mode at t = 4.16, R_f = 0.112
# (its grid_mode measure 0.50; 0.23 at 400 intervals), on 400 it reaches the furrow stop 0.1 R at
# t = 4.31 (34 s against 26 s; the two agree to 2e-4 R in R_f up to t = 4.1)
rule depth_reference:
    output:
        DEPTH_REFERENCE,
    params:
        run=lambda w: BASES[w.base],
        overrides=["model=axisymmetric", "time.integrator=rosenbrock2", "time.dt=1e-3", "time.adaptive=true",
                   "time.tolerance=1e-5", "mesh.n_intervals=400"],
    log:
        log_of(DEPTH_REFERENCE),
    benchmark:
        benchmark_of(DEPTH_REFERENCE)
    threads: 1
    resources:
        **resources_of("simulate"),
    script:
        "../scripts/depth_run.py"


rule depth_table:
    input:
        runs=lambda w: depth_runs(),
        reference=lambda w: depth_reference(),
    output:
        csv="results/depth/depth.csv",
        nc="results/depth/depth.nc",
    log:
        "results/logs/depth/depth_table.log",
    benchmark:
        "results/benchmarks/depth/depth_table.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/depth_table.py"


rule plot_reachable_depth:
    input:
        runs=lambda w: depth_runs(),
        reference=lambda w: depth_reference(),
    output:
        report("results/figures/reachable_depth.png", caption="../report/reachable_depth.rst", category="Furrow"),
    params:
        dpi=DPI,
    log:
        "results/logs/figures/reachable_depth.log",
    benchmark:
        "results/benchmarks/figures/reachable_depth.tsv"
    threads: 1
    resources:
        **resources_of("light"),
    script:
        "../scripts/plot_reachable_depth.py"
