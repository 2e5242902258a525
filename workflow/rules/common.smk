# Path patterns, the run tables of the sweeps and helpers, in one place (ROADMAP.md section 2).
# No physics here: a run is a run config (cortex/schemas/run.yaml) plus the swept keys, and
# `cortex simulate` does the work.

import copy
import hashlib
import itertools
import json

import yaml

from cortex.config import schema as run_schema
from cortex.validation import MODES

RUN_SCHEMA = run_schema()  # the enums below come from the package (one source)


def _enum(*keys):
    node = RUN_SCHEMA
    for key in keys:
        node = node["properties"][key]
    return "|".join(str(v) for v in node["enum"] if v is not None)

# --------------------------------------------------------------------------- path patterns
# Every parameter that changes a result is part of a path (a second sweep never overwrites).

VALIDATION_CASE = "results/validation/cases/N{n}_{method}_{mode}_eb{eb}_fit{fit}_rn{rn}_seed{seed}_ecb{ecb}.nc"
# A trajectory: {base} names the run config without its swept keys (base-<sha256 prefix>, the
# config itself is written beside the runs as run.yaml); the swept parameters follow.
RUN_BASE = "results/runs/{base}/run.yaml"
RUN = "results/runs/{base}/{model}_N{res}/eb{eb}_zh{zh}_ecb{ecb}/{integrator}_dt{dt}.nc"


def log_of(pattern):
    """The log file of an output pattern: results/logs/<same path>.log."""
    return f"results/logs/{pattern.removeprefix('results/').rsplit('.', 1)[0]}.log"


def benchmark_of(pattern):
    """The benchmark file of an output pattern: results/benchmarks/<same path>.tsv."""
    return f"results/benchmarks/{pattern.removeprefix('results/').rsplit('.', 1)[0]}.tsv"


wildcard_constraints:
    n=r"\d+",
    res=r"\d+",
    method=_enum("solver", "method"),
    mode="|".join(MODES),
    fit=r"d\d+r\d+",
    rn=r"\d+",
    seed=r"\d+",
    eb=r"[0-9.eE+-]+",
    zh=r"[0-9.eE+-]+",
    ecb=r"[0-9.eE+-]+",
    dt=r"[0-9.eE+-]+",
    model="|".join(m for m in _enum("model").split("|") if m != "auto"),  # a run path names its model
    integrator=r"[a-z][a-z0-9-]*",
    base=r"base-[0-9a-f]{8}",


def num(x):
    """A number as it appears in paths: the shortest form that reads back exactly
    (0.002, 1e-06, 9, 0.00025)."""
    text = repr(float(x))
    return text[:-2] if text.endswith(".0") else text


def resources_of(kind):
    """mem_mb and runtime [min] of a rule kind (config resources.<kind>)."""
    res = config["resources"][kind]
    return dict(mem_mb=res["mem_mb"], runtime=res["runtime"])


# --------------------------------------------------------------------------- validation


def validation_cases(section):
    """Every case file of a validation grid (config section `validation` or `reference_neighbour`)."""
    grid = config[section]
    return expand(
        VALIDATION_CASE,
        n=grid["sizes"],
        method=grid["methods"],
        mode=grid["modes"],
        eb=[num(r) for r in grid["eta_b_ratios"]],
        fit=[f"d{f['degree']}r{f['rings']}" for f in grid["fits"]],
        rn=grid["reference_neighbours"],
        seed=grid["seed"],
        ecb=num(grid["eta_cb"]),
    )


# --------------------------------------------------------------------------- trajectories

#: The swept keys of a run: path wildcard -> key of the run config.
SWEPT_KEYS = {
    "model": "model",
    "eb": "physics.eta_b",
    "zh": "active.zeta_hat",
    "ecb": "physics.eta_cb",
    "dt": "time.dt",
    "integrator": "time.integrator",
}
#: The resolution key of each model.
RESOLUTION_KEY = {"3d": "mesh.n_nodes", "axisymmetric": "mesh.n_intervals"}


def merged(base, override):
    """`base` updated by `override`, recursively (dicts merged, anything else replaced)."""
    out = copy.deepcopy(base)
    for key, value in (override or {}).items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merged(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _get(cfg, dotted, default=None):
    for part in dotted.split("."):
        if not isinstance(cfg, dict) or part not in cfg:
            return default
        cfg = cfg[part]
    return cfg


def _pop(cfg, dotted):
    *parents, last = dotted.split(".")
    for part in parents:
        cfg = cfg.get(part, {}) if isinstance(cfg, dict) else {}
    if isinstance(cfg, dict):
        cfg.pop(last, None)


_RESOLVED = {}


def _value(run_cfg, dotted):
    """The value of a run key after the package's own resolution (scene and schema defaults):
    cortex.config.resolve is the one source of defaults; it also checks the run config."""
    from cortex.config import resolve

    key = json.dumps(run_cfg, sort_keys=True)
    if key not in _RESOLVED:
        _RESOLVED[key] = resolve(run_cfg)
    return _get(_RESOLVED[key], dotted)


BASES = {}  # base name -> run config without the swept keys


def base_name(study_run):
    """Name of a study's run config without its swept keys (registered in BASES)."""
    base = copy.deepcopy(study_run)
    for dotted in list(SWEPT_KEYS.values()) + list(RESOLUTION_KEY.values()):
        _pop(base, dotted)
    for section in list(base):
        if base[section] == {}:
            del base[section]
    text = json.dumps(base, sort_keys=True)
    name = f"base-{hashlib.sha256(text.encode()).hexdigest()[:8]}"
    BASES[name] = json.loads(text)  # keys sorted: the same params whatever the order in the config file
    return name


def study_run(study):
    """The run config of a study: the base `run` section updated by the study's own `run`."""
    return merged(config["run"], config[study].get("run"))


def grid_runs(study, entries, fixed=None):
    """Run wildcards (dicts) of grid entries: each entry a Cartesian product over its lists,
    a key left out taken from the study's run config; `fixed` sets keys for every run."""
    run_cfg = study_run(study)
    base = base_name(run_cfg)
    eta_s = float(_value(run_cfg, "physics.eta_s"))
    defaults = dict(
        eta_b_ratio=[float(_value(run_cfg, "physics.eta_b")) / eta_s],
        zeta_hat=[_value(run_cfg, "active.zeta_hat")],
        eta_cb=[_value(run_cfg, "physics.eta_cb")],
        integrator=[_value(run_cfg, "time.integrator")],
    )
    runs = []
    for entry in entries:
        lists = defaults | {k: v for k, v in entry.items() if k != "model"} | (fixed or {})
        keys = ["resolution", "eta_b_ratio", "zeta_hat", "eta_cb", "dt", "integrator"]
        lists = {k: lists[k] if isinstance(lists[k], list) else [lists[k]] for k in keys}
        for values in itertools.product(*(lists[k] for k in keys)):
            v = dict(zip(keys, values))
            runs.append(dict(base=base, model=entry["model"], res=str(int(v["resolution"])),
                             eb=num(v["eta_b_ratio"]), zh=num(v["zeta_hat"]), ecb=num(v["eta_cb"]),
                             dt=num(v["dt"]), integrator=v["integrator"]))
    return runs


def run_path(w):
    return RUN.format(**w)


def study_paths(study):
    """Every trajectory file of a study (furrow, accuracy, stability), without duplicates."""
    section = config[study]
    fixed = None
    if study == "accuracy":
        fixed = dict(eta_b_ratio=section["eta_b_ratio"], zeta_hat=section["zeta_hat"])
    paths = [run_path(w) for w in grid_runs(study, section["grid"], fixed)]
    return list(dict.fromkeys(paths))


def accuracy_reference():
    section = config["accuracy"]
    ref = dict(section["reference"])
    entry = dict(model=ref.pop("model"), resolution=[ref.pop("resolution")], dt=[ref.pop("dt")],
                 **{k: [v] for k, v in ref.items()})
    fixed = dict(eta_b_ratio=section["eta_b_ratio"], zeta_hat=section["zeta_hat"])
    return run_path(grid_runs("accuracy", [entry], fixed)[0])


def run_overrides(w):
    """The overrides ("key=value", as `cortex simulate --set`) of the run wildcards `w`."""
    eta_s = float(_value(BASES[w.base], "physics.eta_s"))
    sets = {
        "model": w.model,
        RESOLUTION_KEY[w.model]: int(w.res),
        "physics.eta_b": float(w.eb) * eta_s,
        "active.zeta_hat": float(w.zh),
        "physics.eta_cb": float(w.ecb),
        "time.dt": float(w.dt),
        "time.integrator": w.integrator,
    }
    return [f"{key}={value!r}" if isinstance(value, float) else f"{key}={value}"
            for key, value in sets.items()]


def meridian_runs():
    """The furrow trajectories of the meridian figure (config figures.meridians)."""
    fig = config["figures"]["meridians"]
    runs = [w for w in grid_runs("furrow", config["furrow"]["grid"])
            if w["eb"] == num(fig["eta_b_ratio"]) and w["zh"] == num(fig["zeta_hat"])]
    return list(dict.fromkeys(run_path(w) for w in runs))


def render_run():
    """The finest 3D furrow trajectory at the renders' (eta_b/eta_s, zeta_hat), or None."""
    ren = config["renders"]
    runs = [w for w in grid_runs("furrow", config["furrow"]["grid"])
            if w["model"] == "3d" and w["eb"] == num(ren["eta_b_ratio"]) and w["zh"] == num(ren["zeta_hat"])]
    if not runs:
        return None
    finest = max(runs, key=lambda w: (int(w["res"]), -float(w["dt"])))
    return run_path(finest)


# --------------------------------------------------------------------------- figures
def figure_files():
    files = [f"results/figures/{name}.png" for name in
             ("convergence", "reference_neighbour", "accuracy_speed", "furrow_radius", "stability_map",
              "viscosity_ratio", "scaling")]
    if meridian_runs():
        files.append("results/figures/meridians.png")
    return files


def render_files():
    """The renders, when enabled and the furrow grid has a 3D run at their parameters."""
    if not config["renders"]["enabled"] or render_run() is None:
        return []
    return ["results/figures/shapes.png", "results/figures/furrow.gif"]


def check_models():
    """Every model named by a sweep must exist in this cortex: refuse at start-up, not in a job."""
    from cortex.simulation import model_class

    used = {entry["model"] for study in ("furrow", "accuracy", "stability") for entry in config[study]["grid"]}
    used.add(config["accuracy"]["reference"]["model"])
    for name in sorted(used):
        try:
            model_class(name)
        except Exception as exc:
            raise WorkflowError(f"Error in config: model {name!r} is not available in this cortex "
                                f"({type(exc).__name__}: {exc})") from None


check_models()

# Register the run configs of every study now, so that any target can be built on its own.
for _study in ("furrow", "accuracy", "stability"):
    base_name(study_run(_study))
