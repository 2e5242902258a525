"""Summaries of simulated trajectories: one row per run, accuracy against speed, the export.

Reads the trajectory Datasets of :func:`cortex.simulate` (one NetCDF per run): per-step
diagnostics on dimension ``time`` (``furrow_radius``, ``volume``, ``step_wall_time``, ...), the
resolved run config as YAML text in the attribute ``config`` and the attributes ``status``,
``status_reason``, ``status_time``.

* :func:`run_parameters` — the swept parameters (:data:`SWEPT`) of one run, from its config;
* :func:`run_summary` — one row: parameters, final furrow radius, time to R_f = 0.5 R, volume
  drift, wall time, status;
* :func:`summary_table` / :func:`summary_dataset` / :func:`write_summary` — the shape-evolution
  summary of many runs as a table, a Dataset along ``run``, CSV + NetCDF;
* :func:`accuracy_table` and :func:`pareto_front` — error against wall time;
* :func:`export_dataset` — every run's time series on (run, step), each run on its own time grid.

Units: lengths in R, viscosities in η_s, times in t_a = η_s/ζ0, wall times in s.
"""

from __future__ import annotations

import csv
import math

import numpy as np

from cortex.io import atomic_output, creation_date

__all__ = [
    "SWEPT", "SUMMARY", "run_parameters", "run_summary", "furrow_radius_at", "time_to_radius",
    "summary_table", "study_table", "summary_dataset", "write_summary", "accuracy_table",
    "pareto_front", "export_dataset",
]

#: Swept parameters of a run: name -> (key in the run config, units, long_name).
#: ``eta_b_ratio`` is physics.eta_b / physics.eta_s; the resolution of a run is ``n_nodes``
#: (3d; 0 for the axisymmetric model) or ``n_intervals`` (axisymmetric; 0 for the 3d model).
SWEPT = {
    "model": ("model", None, "simulation model (3d: triangulated surface, axisymmetric: 1D meridian)"),
    "n_nodes": ("mesh.n_nodes", "1", "number of mesh nodes of the 3D model (0: axisymmetric model)"),
    "n_intervals": ("mesh.n_intervals", "1",
                    "knot intervals of the half meridian of the axisymmetric model (0: 3D model)"),
    "eta_b_ratio": (None, "1", "bulk to shear viscosity ratio eta_b/eta_s"),
    "zeta_hat": ("active.zeta_hat", "1", "furrow amplitude of the active tension in units of zeta0"),
    "eta_cb": ("physics.eta_cb", "1", "bending viscosity in units of eta_s R^2"),
    "dt": ("time.dt", "1", "time step in units of t_a = eta_s/zeta0"),
    "integrator": ("time.integrator", None, "time integrator"),
}

#: Results of one run (besides the parameters): name -> (units, long_name).
SUMMARY = {
    "final_time": ("1", "last simulated time in units of t_a"),
    "final_furrow_radius": ("1", "furrow radius at the last simulated time in units of R"),
    "min_furrow_radius": ("1", "smallest furrow radius of the run in units of R"),
    "time_to_half": ("1", "first time the furrow radius reaches 0.5 R, in units of t_a (NaN: not reached)"),
    "volume_drift": ("1", "relative volume change V(final_time)/V(0) - 1"),
    "max_volume_drift": ("1", "largest |V(t)/V(0) - 1| of the run"),
    "wall_time": ("s", "wall time of the run (set-up and every step)"),
    "n_steps": ("1", "number of time steps taken"),
    "status_time": ("1", "time at which the run ended, in units of t_a"),
}

_TEXT = ("status", "status_reason", "path", "study")



def _get(config: dict, dotted: str):
    value = config
    for part in dotted.split("."):
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    return value


def run_config(ds) -> dict:
    """The resolved run config of a trajectory (its ``config`` attribute, YAML text)."""
    import yaml

    text = ds.attrs.get("config")
    if not isinstance(text, str):
        raise ValueError("run_config: the Dataset has no 'config' attribute (YAML text of the run config)")
    config = yaml.safe_load(text)
    if not isinstance(config, dict):
        raise ValueError(f"run_config: the 'config' attribute is not a YAML mapping: {text[:80]!r}")
    return config


def run_parameters(ds) -> dict:
    """The swept parameters (:data:`SWEPT`) of one trajectory, read from its resolved config.

    >>> import xarray as xr
    >>> ds = xr.Dataset(attrs={"config": "model: 3d\\nmesh: {n_nodes: 642}\\n"
    ...     "physics: {eta_s: 2.0, eta_b: 1.0, eta_cb: 1.0e-6}\\nactive: {zeta_hat: 9.0}\\n"
    ...     "time: {dt: 0.002, integrator: explicit-euler}\\n"})
    >>> run_parameters(ds)["eta_b_ratio"], run_parameters(ds)["n_nodes"]
    (0.5, 642)
    """
    config = run_config(ds)
    out = {}
    for name, (key, _, _) in SWEPT.items():
        if key is not None:
            out[name] = _get(config, key)
    physics = config.get("physics", {})
    out["eta_b_ratio"] = float(physics["eta_b"]) / float(physics.get("eta_s", 1.0))
    out["model"] = str(out["model"])
    out["n_nodes"] = int(out["n_nodes"] or 0) if out["model"] == "3d" else 0
    out["n_intervals"] = int(out["n_intervals"] or 0) if out["model"] == "axisymmetric" else 0
    for name in ("zeta_hat", "eta_cb", "dt"):
        out[name] = float(out[name])
    out["integrator"] = str(out["integrator"])
    return out


def time_to_radius(time, radius, target: float = 0.5) -> float:
    """First time at which ``radius`` falls to ``target``, linearly interpolated; NaN if never.

    >>> time_to_radius([0.0, 1.0, 2.0], [1.0, 0.6, 0.4])
    1.5
    """
    time, radius = np.asarray(time, dtype=float), np.asarray(radius, dtype=float)
    below = np.flatnonzero(np.isfinite(radius) & (radius <= target))
    if below.size == 0:
        return math.nan
    i = int(below[0])
    if i == 0:
        return float(time[0])
    r0, r1 = radius[i - 1], radius[i]
    return float(time[i - 1] + (time[i] - time[i - 1]) * (r0 - target) / (r0 - r1))


def furrow_radius_at(ds, t: float) -> float:
    """Furrow radius [R] of a trajectory at time ``t`` [t_a], linearly interpolated between
    steps; NaN if the run ended before ``t``."""
    time = ds["time"].values.astype(float)
    if not time.size or t > time[-1] + 1e-9 * max(1.0, abs(t)) or t < time[0]:
        return math.nan
    return float(np.interp(t, time, ds["furrow_radius"].values.astype(float)))


def run_summary(ds, path: str = "", study: str = "") -> dict:
    """One row of the shape-evolution summary of a trajectory Dataset.

    Returns a dict with the parameters of :func:`run_parameters`, the results of
    :data:`SUMMARY`, ``status`` and ``status_reason`` (attributes of the run), ``path`` and
    ``study`` (as given).
    """
    row = run_parameters(ds)
    time = ds["time"].values.astype(float)
    radius = ds["furrow_radius"].values.astype(float)
    volume = ds["volume"].values.astype(float)
    drift = volume / volume[0] - 1.0 if volume.size else np.array([math.nan])
    if "wall_time" in ds.attrs:
        wall = float(ds.attrs["wall_time"])
    else:
        wall = float(np.nansum(ds["step_wall_time"].values)) if "step_wall_time" in ds else math.nan
    row.update(
        final_time=float(time[-1]) if time.size else math.nan,
        final_furrow_radius=float(radius[-1]) if radius.size else math.nan,
        min_furrow_radius=float(np.nanmin(radius)) if radius.size else math.nan,
        time_to_half=time_to_radius(time, radius, 0.5),
        volume_drift=float(drift[-1]),
        max_volume_drift=float(np.nanmax(np.abs(drift))),
        wall_time=wall,
        n_steps=int(np.count_nonzero(time > time[0])) if time.size else 0,
        status_time=float(ds.attrs.get("status_time", time[-1] if time.size else math.nan)),
        status=str(ds.attrs.get("status", "")),
        status_reason=str(ds.attrs.get("status_reason", "")),
        path=str(path),
        study=str(study),
    )
    return row


def _load(path):
    from cortex.io import load_dataset

    return load_dataset(path)


def summary_table(paths, study: str = ""):
    """The summary rows (:func:`run_summary`) of saved trajectories as a pandas DataFrame,
    one row per path, in the order given."""
    import pandas as pd

    paths = [str(p) for p in paths]
    if not paths:
        raise ValueError("summary_table: paths must not be empty")
    rows = [run_summary(_load(p), p, study) for p in paths]
    return pd.DataFrame(rows, columns=list(SWEPT) + list(SUMMARY) + list(_TEXT))


def summary_dataset(table):
    """A summary DataFrame as an ``xarray.Dataset`` along dimension ``run``: the swept
    parameters as coordinates, the results as variables, CF ``units`` / ``long_name``."""
    import xarray as xr

    n = len(table)
    coords = {"run": ("run", np.arange(n), {"long_name": "run index"})}
    for name, (_, units, long_name) in SWEPT.items():
        values = table[name].to_numpy()
        if values.dtype == object:
            values = values.astype(str)
        attrs = {"long_name": long_name} | ({"units": units} if units else {})
        coords[name] = ("run", values, attrs)
    data = {}
    for name, (units, long_name) in SUMMARY.items():
        data[name] = ("run", table[name].to_numpy(), {"units": units, "long_name": long_name})
    text_names = {"status": "how the run ended: completed, stopped, unstable, failed or interrupted",
                  "status_reason": "why the run ended (e.g. t_end, furrow_stop, grid_mode)",
                  "path": "path of the run's own NetCDF file (node fields, every step)",
                  "study": "sweep the run belongs to"}
    for name in _TEXT:
        target = coords if name == "study" else data
        target[name] = ("run", table[name].to_numpy().astype(str), {"long_name": text_names[name]})
    from cortex import __version__

    return xr.Dataset(data, coords=coords,
                      attrs=dict(Conventions="CF-1.11", title="cortex shape-evolution summary",
                                 source=f"cortex {__version__} (cortex.summary)", n_runs=n, created=creation_date(), nondeterministic="created"))


def write_summary(table, csv_path, nc_path=None) -> None:
    """Write a summary DataFrame as CSV (and as NetCDF through :func:`summary_dataset`), atomically."""
    from cortex.io import save_dataset

    with atomic_output(csv_path) as tmp, open(tmp, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(table.columns))
        writer.writeheader()
        for row in table.to_dict("records"):
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    if nc_path is not None:
        save_dataset(summary_dataset(table), nc_path)


# --------------------------------------------------------------------------- accuracy vs speed


def accuracy_table(paths, reference, t: float, study: str = "accuracy"):
    """Error of the furrow radius at time ``t`` against a reference run, with the wall time.

    Parameters
    ----------
    paths : saved trajectories (3D or axisymmetric, any resolution, time step, integrator).
    reference : path of the reference trajectory (e.g. the finest axisymmetric run).
    t : comparison time [t_a].

    Returns the summary table (:func:`summary_table`) with the columns ``furrow_radius``
    (R_f(t) of the run), ``reference_radius`` and ``error`` = |R_f(t)/R_ref(t) − 1| (NaN for
    runs that ended before ``t``), and ``pareto`` (on the front of :func:`pareto_front`).
    """
    ref = furrow_radius_at(_load(reference), t)
    if not np.isfinite(ref):
        raise ValueError(f"accuracy_table: the reference {reference} does not reach t = {t:g}")
    table = summary_table(paths, study)
    table["furrow_radius"] = [furrow_radius_at(_load(p), t) for p in table["path"]]
    table["reference_radius"] = ref
    table["error"] = np.abs(table["furrow_radius"] / ref - 1.0)
    table["pareto"] = pareto_front(table["wall_time"].to_numpy(), table["error"].to_numpy())
    return table


def pareto_front(cost, error) -> np.ndarray:
    """Mask of the points no other point beats in both cost and error (the Pareto front).

    A point is on the front when no other point has a cost ≤ and an error ≤ with one of
    them strictly smaller. Non-finite points are never on the front.

    >>> pareto_front([1.0, 2.0, 3.0, 2.5], [0.5, 0.1, 0.05, 0.2]).tolist()
    [True, True, True, False]
    """
    cost, error = np.asarray(cost, dtype=float), np.asarray(error, dtype=float)
    ok = np.isfinite(cost) & np.isfinite(error)
    front = np.zeros(cost.shape, dtype=bool)
    for i in np.flatnonzero(ok):
        beaten = ok & (cost <= cost[i]) & (error <= error[i]) & ((cost < cost[i]) | (error < error[i]))
        front[i] = not beaten.any()
    return front


# --------------------------------------------------------------------------- export

#: Per-step variables copied into the export (those a run has; NaN where it has none).
SERIES = ("furrow_radius", "pole_distance", "volume", "area", "pressure", "max_speed",
          "max_normal_speed", "residual", "fit_condition", "triangle_quality", "solve_time",
          "step_wall_time")

DATA_DICTIONARY = """\
cortex_dataset.nc: every run of the pipeline's sweeps in one file.
Dimensions: run (one simulated trajectory), step (index of a computed time step of that run).
Coordinates along run: the swept parameters model, n_nodes (3D mesh nodes; 0 for the
axisymmetric model), n_intervals (meridian knot intervals of the axisymmetric model; 0 for 3D),
eta_b_ratio (eta_b/eta_s), zeta_hat (zeta_hat/zeta0), eta_cb (eta_s R^2), dt (t_a),
integrator, and study (the sweep that asked for the run: furrow, accuracy, stability).
time(run, step): each run keeps its own time grid (runs differ in time step and end time;
nothing is interpolated); entries past a run's last step are NaN (n_times(run) are valid).
Time series (run, step): the per-step diagnostics of the run files (furrow_radius [R],
pole_distance [R], volume [R^3], area [R^2], pressure [zeta0/R], max_speed and
max_normal_speed [R/t_a], residual, fit_condition, triangle_quality [1], solve_time and
step_wall_time [s]); a variable a model does not compute is NaN for its runs.
Summary (run): final_time, final_furrow_radius, min_furrow_radius, time_to_half (first time
R_f = 0.5 R), volume_drift (V_end/V_0 - 1), max_volume_drift, wall_time [s], n_steps,
status, status_reason, status_time.
path(run): the run's own NetCDF file (node fields on frame: positions, velocities, zeta,
UGRID mesh topology), relative to the directory the pipeline ran in.
Units: lengths in R (initial cell radius), time in t_a = eta_s/zeta0, viscosities in eta_s.
"""


def study_table(studies: dict):
    """Summary rows of the runs of several sweeps, each run once.

    Parameters
    ----------
    studies : mapping study name -> iterable of trajectory paths (a run listed under two
        studies appears once, under the first).

    Returns the concatenated :func:`summary_table` (column ``study`` set).
    """
    import pandas as pd

    seen, tables = set(), []
    for study, paths in studies.items():
        paths = [str(p) for p in paths if str(p) not in seen]
        seen.update(paths)
        if paths:
            tables.append(summary_table(paths, study))
    if not tables:
        raise ValueError("study_table: no run paths given")
    return pd.concat(tables, ignore_index=True)


def export_dataset(table):
    """All runs of a summary table in one Dataset on (run, step).

    Parameters
    ----------
    table : a :func:`study_table` / :func:`summary_table` (its ``path`` column is read).

    Returns
    -------
    xarray.Dataset: the summary of :func:`summary_dataset` on ``run`` (swept parameters as
    coordinates), ``time(run, step)`` and the per-step series of :data:`SERIES` on
    (run, step), NaN-padded: every run keeps its own time grid (nothing is interpolated),
    ``n_times(run)`` entries are valid. :data:`DATA_DICTIONARY` is the attribute
    ``data_dictionary``; CF attributes throughout.
    """
    out = summary_dataset(table)
    runs = [_load(p) for p in table["path"]]
    n_step = max(ds.sizes["time"] for ds in runs)
    pad = np.full((len(runs), n_step), np.nan)
    time = pad.copy()
    n_times = np.zeros(len(runs), dtype=np.int64)
    series = {name: pad.copy() for name in SERIES}
    attrs = {}
    for i, ds in enumerate(runs):
        k = ds.sizes["time"]
        n_times[i] = k
        time[i, :k] = ds["time"].values
        for name in SERIES:
            if name in ds:
                series[name][i, :k] = ds[name].values
                attrs.setdefault(name, {a: ds[name].attrs[a] for a in ("units", "long_name")
                                        if a in ds[name].attrs})
    out["step"] = ("step", np.arange(n_step), {"long_name": "index of a computed time step within its run"})
    out["time"] = (("run", "step"), time,
                   {"units": "1", "long_name": "time in units of t_a = eta_s/zeta0 (each run its own grid; NaN past its end)"})
    out["n_times"] = ("run", n_times, {"units": "1", "long_name": "number of valid entries along step"})
    for name in SERIES:
        if np.isfinite(series[name]).any():
            out[name] = (("run", "step"), series[name], attrs.get(name, {"long_name": name}))
    out.attrs.update(title="cortex dataset: furrow trajectories of the pipeline's sweeps",
                     data_dictionary=DATA_DICTIONARY,
                     studies=", ".join(dict.fromkeys(str(x) for x in table["study"])))
    return out
