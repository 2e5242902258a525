"""Where a time integrator fails: the largest stable time step of a run, by bisection.

``max_stable_dt(config)`` runs the configured trajectory (to ``t_end``, default 0.3 t_a, the
furrow's early phase) at trial steps Δt: first widening a bracket by factors of ``growth`` from
the config's Δt, then bisecting it geometrically until the largest stable and the smallest
unstable Δt are within ``rtol``.  A trial is *unstable* when the run ends ``unstable`` or
``failed`` (a blown-up step can surface as a failed solve), *stable* otherwise.  Every trial is
kept: one Dataset per (model, N, η_cb, integrator) — one pipeline job.

>>> ds = max_stable_dt({"mesh": {"n_nodes": 42}, "time": {"integrator": "explicit-euler", "dt": 0.01}},
...                    t_end=0.05, rtol=0.5)   # doctest: +SKIP
"""

from __future__ import annotations

import math

import numpy as np

from cortex import checks

__all__ = ["max_stable_dt"]


def _trial(resolved: dict, dt: float) -> dict:
    from cortex.simulation import run

    cfg = {**resolved, "time": {**resolved["time"], "dt": float(dt)}}
    ds = run(cfg)
    status = ds.attrs["status"]
    unstable = status in ("unstable", "failed")
    return dict(dt=float(dt), outcome="unstable" if unstable else "stable", status=status,
                reason=str(ds.attrs["status_reason"]),
                failure_time=float(ds.attrs["status_time"]) if unstable else math.nan,
                steps=int(ds.sizes["time"]), wall_time=float(ds.attrs["wall_time"]))


def max_stable_dt(config, *, t_end: float = 0.3, rtol: float = 0.15, growth: float = 4.0, max_trials: int = 12,
                  progress=None):
    """The largest stable Δt of a config's trajectory to ``t_end``, with every trial (Dataset).

    Parameters
    ----------
    config : dict or YAML path (resolved with :func:`cortex.config.resolve`); its ``time.dt`` is the
        first trial.
    t_end : simulated time of every trial [t_a].
    rtol : stop when (smallest unstable Δt) / (largest stable Δt) − 1 ≤ rtol.
    growth : factor by which the bracket is widened until a stable and an unstable Δt are found.
    max_trials : at most this many runs; a bracket not closed by then is reported as it is.

    Returns
    -------
    xarray.Dataset on dimension ``trial`` (``dt``, ``outcome``, ``status``, ``reason``,
    ``failure_time``, ``steps``, ``wall_time``) with attributes ``dt_max`` (largest stable Δt
    tried, NaN if none), ``dt_unstable`` (smallest unstable Δt tried, NaN if none), ``bracketed``
    (1 when both exist and are within ``rtol``), the integrator, the model, ``n_nodes`` and the
    config hash.
    """
    import xarray as xr

    from cortex import config as config_mod

    t_end = checks.positive("t_end", t_end)
    rtol = checks.positive("rtol", rtol)
    growth = checks.positive("growth", growth)
    if growth <= 1:
        raise ValueError(f"growth must be > 1, got {growth!r}")
    max_trials = checks.integer("max_trials", max_trials, 2)
    resolved = config_mod.resolve(config, [f"time.t_end={t_end!r}"])
    trials = []

    def attempt(dt):
        row = _trial(resolved, dt)
        trials.append(row)
        if progress is not None:
            progress(row)
        return row["outcome"] == "stable"

    dt = float(resolved["time"]["dt"])
    stable, unstable = (dt, math.inf) if attempt(dt) else (0.0, dt)
    while len(trials) < max_trials and (stable == 0.0 or math.isinf(unstable)):
        dt = stable * growth if math.isinf(unstable) else unstable / growth
        if min(dt, t_end) == t_end and math.isinf(unstable):  # a single step is stable: nothing to find
            break
        if attempt(dt):
            stable = dt
        else:
            unstable = dt
    while len(trials) < max_trials and stable > 0 and not math.isinf(unstable) and unstable / stable - 1 > rtol:
        dt = math.sqrt(stable * unstable)
        if attempt(dt):
            stable = dt
        else:
            unstable = dt

    data = {key: ("trial", np.asarray([row[key] for row in trials])) for key in trials[0]}
    ds = xr.Dataset(data, coords={"trial": np.arange(len(trials))})
    meta = {"dt": ("trial time step in units of t_a", "1"), "outcome": ("stable or unstable", "1"),
            "status": ("status of the trial run", "1"), "reason": ("status_reason of the trial run", "1"),
            "failure_time": ("time at which an unstable trial ended, in units of t_a", "1"),
            "steps": ("steps computed", "1"), "wall_time": ("wall time of the trial", "s"),
            "trial": ("trial index", "1")}
    for name, (long_name, units) in meta.items():
        ds[name].attrs.update(long_name=long_name, units=units)
    bracketed = stable > 0 and not math.isinf(unstable) and unstable / stable - 1 <= rtol
    ds.attrs.update(
        title="cortex stability: largest stable time step", dt_max=float(stable) if stable > 0 else math.nan,
        dt_unstable=float(unstable) if not math.isinf(unstable) else math.nan, bracketed=np.int64(bracketed),
        rtol=float(rtol), t_end=float(t_end), integrator=resolved["time"]["integrator"], model=resolved["model"],
        n_nodes=np.int64(resolved["mesh"]["n_nodes"] or -1), eta_cb=float(resolved["physics"]["eta_cb"]),
        config_hash=config_mod.config_hash(resolved), Conventions="CF-1.11",
    )
    return ds
