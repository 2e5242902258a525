"""Where a time integrator fails: the largest stable time step of a run, by bisection.

``max_stable_dt(config)`` runs the configured trajectory (to ``t_end``, default 0.3 t_a, the
furrow's early phase) at trial steps Δt: first widening a bracket by factors of ``growth`` from
the config's Δt, then bisecting it geometrically until the largest stable and the smallest
unstable Δt are within ``rtol``.  A trial is *unstable* when the run ends ``unstable`` or
``failed`` (a blown-up step can surface as a failed solve), or when it completed but diverged
from the stable trial of smallest Δt (max|v^n| more than :data:`DIVERGENCE` × its; the run's
limits see grid-scale modes only), *stable* otherwise.  Every trial runs at a fixed step
(``time.adaptive`` off).  Every trial is
kept: one Dataset per (model, N, η_cb, integrator) — one pipeline job.

The linear estimate (:func:`linear_spectrum`, :func:`linear_estimate`): the eigenvalues λ of
largest modulus of A = ∂v^n/∂w, the response of the normal velocity to normal displacements w
of the nodes (X = X_0 + w n_0, ζ attached to the nodes), by Arnoldi iterations (ARPACK) whose
products A·w are one-sided finite differences of the flow solve.  One step of an integrator
multiplies a mode of A by its amplification factor R(Δt λ) (:data:`AMPLIFICATION`); explicit
Euler is stable while |1 + Δt λ| ≤ 1, i.e. Δt ≤ −2 Re λ / |λ|² (:func:`explicit_limit`).
``max_stable_dt(..., linear=True)`` evaluates it on the initial shape and on the last shape of
the stable trial of smallest Δt (the furrow at ``t_end``) and stores both with their ratios to the bisection's Δt_max.

Measured (furrow ζ̂ = 9, t_end = 0.3, rtol 0.15, divergence 2; ``config/config.yaml``'s stability
grid and 2562 nodes): explicit Euler Δt_max = 0.0113 (162 nodes), 3.4e-3 (642), 7.7e-4 (2562) at
η_cb = 0, i.e. 0.56, 0.66, 0.64 × the initial-shape estimate (λ_max = −100, −400, −1665, −7113 at
162 … 10242 nodes: ∝ 1/h²; 10242: estimate 2.8e-4) and 0.82, 0.85, 0.91 × the estimate on the
shape at t_end: the spectrum stiffens as the furrow forms.  A bending viscosity lowers |λ_max|
(η_cb = 1e-3: −46 at 162, −41 at 642 nodes; 1e-4: −129, 1e-2: −15 at 2562), so the limit stops
falling with h (642, 1e-3: 0.025; 2562, 1e-4: 4.0e-3), but its fastest mode is not grid-scale:
the run's ``grid_mode`` limit misses it and only the ``divergence`` check flags it.

>>> ds = max_stable_dt({"mesh": {"n_nodes": 42}, "time": {"integrator": "explicit-euler", "dt": 0.01}},
...                    t_end=0.05, rtol=0.5)   # doctest: +SKIP
"""

from __future__ import annotations

import math

import numpy as np

from cortex import checks

__all__ = ["max_stable_dt", "linear_spectrum", "linear_estimate", "explicit_limit", "amplification",
           "AMPLIFICATION"]


def _bdf2_root(z):
    """The larger root modulus of (3/2 − z) ρ² − 2ρ + 1/2 = 0 (BDF2 on y' = λy, z = Δt λ)."""
    z = np.asarray(z, dtype=complex)
    root = np.sqrt(1.0 + 2.0 * z)
    return np.maximum(np.abs((2.0 + root) / (3.0 - 2.0 * z)), np.abs((2.0 - root) / (3.0 - 2.0 * z)))


#: Amplification factor |R(z)| of one step on y' = λy, z = Δt λ, per 3D integrator (the ideal
#: scheme with the exact Jacobian; the linearly implicit steps of cortex.integrators use the
#: lagged-tension linearisation of cortex.implicit instead).
AMPLIFICATION = {
    "explicit-euler": lambda z: np.abs(1.0 + z),
    "linearly-implicit": lambda z: np.abs(1.0 / (1.0 - z)),
    "implicit-midpoint": lambda z: np.abs((1.0 + 0.5 * z) / (1.0 - 0.5 * z)),
    "bdf2": _bdf2_root,
}


def amplification(eigenvalues, dt: float, integrator: str) -> float:
    """The largest amplification factor max |R(Δt λ)| of one step over ``eigenvalues`` [1/t_a].

    >>> round(amplification([-100.0], 0.02, "explicit-euler"), 6), round(amplification([-100.0], 0.02, "bdf2"), 4)
    (1.0, 0.378)
    """
    if integrator not in AMPLIFICATION:
        raise ValueError(f"integrator must be one of {', '.join(AMPLIFICATION)}, got {integrator!r}")
    dt = checks.positive("dt", dt)
    lam = np.asarray(eigenvalues, dtype=complex)
    return float(np.max(AMPLIFICATION[integrator](dt * lam))) if lam.size else math.nan


def explicit_limit(eigenvalues) -> float:
    """The largest Δt [t_a] with |1 + Δt λ| ≤ 1 for every λ with Re λ < 0: min −2 Re λ/|λ|²
    (NaN without such λ; a λ with Re λ ≥ 0 grows physically at any Δt and is not counted).

    >>> explicit_limit([-400.0, -100.0 + 0j, 2.0])
    0.005
    """
    lam = np.asarray(eigenvalues, dtype=complex)
    lam = lam[lam.real < 0]
    return float(np.min(-2.0 * lam.real / np.abs(lam) ** 2)) if lam.size else math.nan


def linear_spectrum(config, points=None, *, k: int = 4, tol: float = 1e-2, ncv: int | None = None,
                    eps: float = 1e-5, max_products: int = 2000):
    """The ``k`` eigenvalues of largest modulus of A = ∂v^n/∂w on a shape of a 3D config [1/t_a].

    A·w = (n_0·(v^n n)(X_0 + ε w n_0) − n_0·(v^n n)(X_0)) / ε with ε = ``eps`` · h̄ / max|w|
    (h̄ the mean edge length), each product one flow solve (fresh factorisation) at fixed ζ.

    Parameters
    ----------
    config : dict or YAML path of a ``model: 3d`` run (resolved with :func:`cortex.config.resolve`).
    points : (N, 3) node positions of the shape [R] (default: the initial shape); the active
        tension is the initial one (ζ stays attached to the nodes).
    k, tol, ncv : ARPACK's number of eigenvalues, relative tolerance and Krylov dimension
        (default max(2k + 1, 20)).
    eps : finite-difference step in units of the mean edge length.
    max_products : at most this many products (ARPACK's partial result is returned then).

    Returns
    -------
    (eigenvalues, info): complex array sorted by increasing Re λ; info dict with ``products``
    (flow solves), ``wall_time`` [s] and ``converged`` (bool).
    """
    import time

    import scipy.sparse.linalg as sla

    from cortex import config as config_mod
    from cortex.dynamics import SurfaceModel

    k = checks.integer("k", k, 1)
    tol = checks.positive("tol", tol)
    eps = checks.positive("eps", eps)
    resolved = config_mod.resolve(config)
    if resolved["model"] != "3d":
        raise ValueError(f"model: the linear estimate needs the 3d model, got {resolved['model']!r}")
    if resolved["physics"].get("fixed_shape"):
        raise ValueError("physics.fixed_shape: a fixed shape does not move; no time-step limit to estimate")
    t0 = time.perf_counter()
    model = SurfaceModel(resolved)
    model.solver_reuse["krylov"] = False  # fresh factorisations: differences of exact solves
    start = model.initial_state()
    n = start.mesh.n_nodes
    if k > n - 2:
        raise ValueError(f"k must be <= n_nodes - 2 = {n - 2}, got {k}")
    if points is not None:
        points = np.asarray(points, dtype=float)
        if points.shape != start.mesh.points.shape or not np.all(np.isfinite(points)):
            raise ValueError(f"points must be a finite ({n}, 3) array, got shape {points.shape}")
        start = model.moved_to(start, points, 0.0)
        start.t, start.step = 0.0, 0
    x0 = start.mesh.points
    flow0 = model.solve(start, model.build(start))
    n0 = flow0.geometry.normal
    rate0 = flow0.normal_velocity * np.einsum("ni,ni->n", flow0.geometry.normal, n0)
    step = eps * start.mesh.mean_edge_length
    count = [0]

    def product(w):
        w = np.real(np.asarray(w)).ravel()
        scale = float(np.max(np.abs(w)))
        if scale == 0.0:
            return np.zeros(n)
        if count[0] >= max_products:
            raise _Budget()
        count[0] += 1
        state = model.moved_to(start, x0 + (step / scale) * w[:, None] * n0, 0.0)
        flow = model.solve(state, model.build(state))
        rate = flow.normal_velocity * np.einsum("ni,ni->n", flow.geometry.normal, n0)
        return (rate - rate0) * (scale / step)

    op = sla.LinearOperator((n, n), matvec=product, dtype=float)
    converged = True
    try:
        values = sla.eigs(op, k=k, which="LM", tol=tol, ncv=min(n - 1, ncv or max(2 * k + 1, 20)),
                          return_eigenvectors=False, v0=np.cos(np.arange(n) * 2.399963))
    except sla.ArpackNoConvergence as exc:
        values, converged = exc.eigenvalues, False
    except _Budget:
        values, converged = np.array([], dtype=complex), False
    values = np.asarray(values, dtype=complex)
    values = values[np.argsort(values.real)]
    return values, dict(products=count[0], wall_time=time.perf_counter() - t0, converged=converged)


class _Budget(Exception):
    """max_products reached."""


def linear_estimate(config, points=None, dt=None, **kwargs) -> dict:
    """The linear estimate of a 3D config's time-step limit on a shape (default: the initial one).

    Returns a dict: ``eigenvalues`` (:func:`linear_spectrum`), ``lambda_max`` (the one of largest
    modulus), ``dt_linear`` (:func:`explicit_limit`, the predicted Δt_max of explicit Euler),
    ``amplification`` (of the config's ``time.integrator`` at ``dt``, default its ``time.dt``),
    ``products`` and ``wall_time``.

    >>> est = linear_estimate({"mesh": {"n_nodes": 162}, "physics": {"eta_cb": 0.0}})  # doctest: +SKIP
    >>> round(est["dt_linear"], 4)  # doctest: +SKIP
    0.02
    """
    from cortex import config as config_mod

    resolved = config_mod.resolve(config)
    values, info = linear_spectrum(resolved, points, **kwargs)
    integrator = resolved["time"]["integrator"]
    dt = float(resolved["time"]["dt"]) if dt is None else checks.positive("dt", dt)
    lam = values[np.argmax(np.abs(values))] if values.size else complex(math.nan)
    amp = amplification(values, dt, integrator) if integrator in AMPLIFICATION and values.size else math.nan
    return dict(eigenvalues=values, lambda_max=complex(lam), dt_linear=explicit_limit(values), amplification=amp,
                integrator=integrator, dt=dt, **info)


#: Default ``divergence`` of :func:`max_stable_dt`: a completed trial whose max|v^n| exceeds that of
#: the stable trial of smallest Δt (interpolated to the same times) by this factor is unstable
#: ("diverged").  The run's own limits see grid-scale modes only (``grid_mode``); with a bending
#: viscosity the fastest-growing mode is longer (642 nodes, η_cb = 1e-3, Δt = 0.0375: max|v^n|
#: 2.54 at t = 0.3 against 0.29 at Δt = 2e-3, grid-mode indicator 0.24 < 0.5; at Δt = 0.02: 0.28).
DIVERGENCE = 2.0


def _trial(resolved: dict, dt: float, reference=None, divergence=None):
    """(last positions, row, (time, max|v^n|)) of one trial run; ``reference``: the (time, max|v^n|)
    of the stable trial of smallest Δt, against which a completed run is checked (``divergence``)."""
    from cortex.simulation import run

    cfg = {**resolved, "time": {**resolved["time"], "dt": float(dt), "adaptive": False}}  # a fixed step
    ds = run(cfg)
    status = ds.attrs["status"]
    reason = str(ds.attrs["status_reason"])
    unstable = status in ("unstable", "failed")
    failure_time = float(ds.attrs["status_time"]) if unstable else math.nan
    series = None
    if "max_normal_speed" in ds and ds.sizes.get("time"):
        series = (np.asarray(ds["time"].values, dtype=float), np.asarray(ds["max_normal_speed"].values, dtype=float))
    if not unstable and divergence and reference is not None and series is not None:
        t, speed = series
        ratio = speed / np.interp(t, *reference)
        over = np.flatnonzero(ratio > divergence)
        if over.size:
            unstable, reason, failure_time = True, "diverged", float(t[over[0]])
    last = np.array(ds["position"].isel(frame=-1).values) if "position" in ds and ds.sizes.get("frame") else None
    row = dict(dt=float(dt), outcome="unstable" if unstable else "stable", status=status, reason=reason,
               failure_time=failure_time, steps=int(ds.sizes["time"]), wall_time=float(ds.attrs["wall_time"]))
    return last, row, series


def max_stable_dt(config, *, t_end: float = 0.3, rtol: float = 0.15, growth: float = 4.0, max_trials: int = 12,
                  min_steps: int = 8, divergence: float | None = DIVERGENCE, progress=None, linear: bool = False,
                  linear_options: dict | None = None):
    """The largest stable Δt of a config's trajectory to ``t_end``, with every trial (Dataset).

    Parameters
    ----------
    config : dict or YAML path (resolved with :func:`cortex.config.resolve`); its ``time.dt`` is the
        first trial.
    t_end : simulated time of every trial [t_a].
    rtol : stop when (smallest unstable Δt) / (largest stable Δt) − 1 ≤ rtol.
    growth : factor by which the bracket is widened until a stable and an unstable Δt are found.
    max_trials : at most this many runs; a bracket not closed by then is reported as it is.
    min_steps : no trial Δt above ``t_end / min_steps`` (the cap, attribute ``dt_cap``): a run of
        a few steps cannot show a growing grid mode (two growing steps are needed), so a "stable"
        run of 2 steps would say nothing.
    divergence : a trial whose run completed is still *unstable* (reason ``diverged``, failure time
        the first time it happens) when its max|v^n| exceeds ``divergence`` × that of the stable
        trial of smallest Δt so far, interpolated to its times (:data:`DIVERGENCE`; None: off).
        The run's own limits flag grid-scale modes only.
    progress : callable receiving each trial's row (dict) when it ends.
    linear : also compute the linear estimate (3D model; :func:`linear_estimate`) on the initial
        shape and on the last shape of the stable trial of smallest Δt (the furrow at ``t_end``,
        free of the grid-scale growth a trial just below Δt_max carries); ``linear_options``:
        keyword arguments of :func:`linear_spectrum`.

    Returns
    -------
    xarray.Dataset on dimension ``trial`` (``dt``, ``outcome``, ``status``, ``reason``,
    ``failure_time``, ``steps``, ``wall_time``; ``status``/``reason`` of the run except ``reason`` "diverged", see
    ``divergence``) with attributes ``dt_max`` (largest stable Δt
    tried, NaN if none), ``dt_unstable`` (smallest unstable Δt tried, NaN if none), ``bracketed``
    (1 when both exist and are within ``rtol``), the integrator, the model, ``n_nodes``,
    ``resolution`` (3d: mesh.n_nodes, axisymmetric: mesh.n_intervals) and the
    config hash.  With ``linear``: variables ``eigenvalue_real``, ``eigenvalue_imag`` on
    (``shape``, ``eigenvalue``) (shape "initial", "end": the last shape of the smallest stable Δt)
    and attributes ``lambda_max``
    (real part, most negative), ``dt_linear``, ``dt_linear_end`` (the explicit-Euler limit of each
    shape), ``dt_ratio`` and ``dt_ratio_end`` (dt_max / them), ``amplification_dt_max`` and
    ``amplification_dt_unstable`` (of this integrator's ideal scheme on the initial shape),
    ``linear_products`` and ``linear_wall_time``.
    """
    import xarray as xr

    from cortex import config as config_mod

    t_end = checks.positive("t_end", t_end)
    rtol = checks.positive("rtol", rtol)
    growth = checks.positive("growth", growth)
    if growth <= 1:
        raise ValueError(f"growth must be > 1, got {growth!r}")
    max_trials = checks.integer("max_trials", max_trials, 2)
    min_steps = checks.integer("min_steps", min_steps, 1)
    resolved = config_mod.resolve(config, [f"time.t_end={t_end!r}"])
    if linear and resolved["model"] != "3d":
        raise ValueError(f"model: the linear estimate needs the 3d model, got {resolved['model']!r}")
    trials = []
    shapes = {}

    if divergence is not None:
        divergence = checks.positive("divergence", divergence)
        if divergence <= 1:
            raise ValueError(f"divergence must be > 1, got {divergence!r}")

    def attempt(dt):
        last, row, series = _trial(resolved, dt, shapes.get("series"), divergence)
        if row["outcome"] == "stable" and dt <= shapes.get("dt", math.inf):
            shapes.update(dt=dt, points=last, series=series)
        trials.append(row)
        if progress is not None:
            progress(row)
        return row["outcome"] == "stable"

    cap = t_end / min_steps  # a trial of fewer steps cannot show a growing mode (GRID_MODE_STEPS, its growth)
    dt = min(float(resolved["time"]["dt"]), cap)
    stable, unstable = (dt, math.inf) if attempt(dt) else (0.0, dt)
    while len(trials) < max_trials and (stable == 0.0 or math.isinf(unstable)):
        if math.isinf(unstable) and stable >= cap:  # stable at the largest meaningful step: nothing to find
            break
        dt = min(stable * growth, cap) if math.isinf(unstable) else unstable / growth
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
            "status": ("status of the trial run", "1"), "reason": ("status_reason of the trial run, or diverged", "1"),
            "failure_time": ("time at which an unstable trial ended, in units of t_a", "1"),
            "steps": ("time points recorded (steps + 1 when t_end is reached)", "1"),
            "wall_time": ("wall time of the trial", "s"),
            "trial": ("trial index", "1")}
    for name, (long_name, units) in meta.items():
        ds[name].attrs.update(long_name=long_name, units=units)
    bracketed = stable > 0 and not math.isinf(unstable) and unstable / stable - 1 <= rtol
    ds.attrs.update(
        title="cortex stability: largest stable time step", dt_max=float(stable) if stable > 0 else math.nan,
        dt_unstable=float(unstable) if not math.isinf(unstable) else math.nan, bracketed=np.int64(bracketed),
        rtol=float(rtol), t_end=float(t_end), dt_cap=float(cap), min_steps=np.int64(min_steps),
        divergence=float(divergence) if divergence else math.nan,
        integrator=resolved["time"]["integrator"], model=resolved["model"],
        n_nodes=np.int64((resolved["mesh"]["n_nodes"] if resolved["model"] == "3d" else None) or -1),
        resolution=np.int64((resolved["mesh"]["n_nodes"] if resolved["model"] == "3d" else
                             resolved["mesh"].get("n_intervals")) or -1), eta_cb=float(resolved["physics"]["eta_cb"]),
        config_hash=config_mod.config_hash(resolved), Conventions="CF-1.11",
    )
    if linear:
        ds = _add_linear(ds, resolved, shapes.get("points"), dict(linear_options or {}))
    return ds


def _add_linear(ds, resolved, last_points, options):
    """The linear estimates of :func:`max_stable_dt` (``linear=True``) added to ``ds``."""
    import xarray as xr

    spectra, products, wall = [], 0, 0.0
    for points in (None, last_points):
        if points is None and spectra:
            values = np.array([], dtype=complex)
        else:
            values, info = linear_spectrum(resolved, points, **options)
            products, wall = products + info["products"], wall + info["wall_time"]
        spectra.append(values)
    size = max(len(v) for v in spectra)
    table = np.full((2, size), complex(math.nan, math.nan))
    for i, values in enumerate(spectra):
        table[i, :len(values)] = values
    dims = ("shape", "eigenvalue")
    ds["eigenvalue_real"] = xr.Variable(dims, table.real, attrs=dict(
        long_name="real part of an eigenvalue of largest modulus of dv^n/dw (normal displacements)", units="1/t_a"))
    ds["eigenvalue_imag"] = xr.Variable(dims, table.imag, attrs=dict(
        long_name="imaginary part of an eigenvalue of largest modulus of dv^n/dw", units="1/t_a"))
    ds = ds.assign_coords(shape=["initial", "end"])
    dt_max, dt_bad = ds.attrs["dt_max"], ds.attrs["dt_unstable"]
    lin = [explicit_limit(v) for v in spectra]
    integrator = ds.attrs["integrator"]

    def amp(dt):
        return amplification(spectra[0], dt, integrator) if math.isfinite(dt) and spectra[0].size else math.nan

    ds.attrs.update(
        lambda_max=float(np.min(spectra[0].real)) if spectra[0].size else math.nan,
        dt_linear=lin[0], dt_linear_end=lin[1],
        dt_ratio=dt_max / lin[0] if lin[0] > 0 else math.nan,
        dt_ratio_end=dt_max / lin[1] if lin[1] > 0 else math.nan,
        amplification_dt_max=amp(dt_max), amplification_dt_unstable=amp(dt_bad),
        linear_products=np.int64(products), linear_wall_time=float(wall),
    )
    return ds


# --------------------------------------------------------------------------- the map of many cells

#: Per-cell scalars of :func:`gather` (from each cell's attributes): name -> (long_name, units).
CELL_ATTRS = {
    "dt_max": ("largest stable time step tried", "t_a"),
    "dt_unstable": ("smallest unstable time step tried", "t_a"),
    "bracketed": ("1 when dt_max and dt_unstable are within rtol", "1"),
    "dt_linear": ("linear estimate of the explicit-Euler limit on the initial shape", "t_a"),
    "dt_linear_end": ("linear estimate of the explicit-Euler limit on the shape at t_end (smallest stable dt)", "t_a"),
    "dt_ratio": ("dt_max / dt_linear", "1"),
    "dt_ratio_end": ("dt_max / dt_linear_end", "1"),
    "lambda_max": ("most negative real part of the eigenvalues of dv^n/dw on the initial shape", "1/t_a"),
    "amplification_dt_max": ("amplification factor of the integrator's ideal scheme at dt_max (initial shape)", "1"),
    "amplification_dt_unstable": ("the same at dt_unstable", "1"),
    "eta_cb": ("bending viscosity", "eta_s R^2"),
    "n_nodes": ("mesh nodes (3d; -1 otherwise)", "1"),
    "resolution": ("mesh.n_nodes (3d) or mesh.n_intervals (axisymmetric)", "1"),
    "t_end": ("simulated time of every trial", "t_a"),
    "dt_cap": ("largest trial time step, t_end / min_steps", "t_a"),
}


def cell_reason(ds) -> str:
    """Why a cell's Δt_max is where it is, in words: the reason and time of the failure at
    ``dt_unstable``, or why there is no bracket."""
    a = ds.attrs
    outcome, dt = ds["outcome"].values, ds["dt"].values
    bad = np.flatnonzero(outcome == "unstable")
    if bad.size == 0:
        largest = float(np.max(dt))
        capped = " = the cap t_end/min_steps" if largest >= float(a.get("dt_cap", math.inf)) * (1 - 1e-12) else ""
        return f"stable at every trial (largest dt {largest:.3g}{capped})"
    k = bad[np.argmin(dt[bad])]
    text = f"{ds['reason'].values[k]} at t = {float(ds['failure_time'].values[k]):.3g}"
    if not np.any(outcome == "stable"):
        text += " (no stable trial)"
    elif not int(a.get("bracketed", 0)):
        text += " (bracket not closed)"
    return text


def gather(paths):
    """The cells of a stability study (files of :func:`max_stable_dt`) in one Dataset on
    dimension ``cell`` (integrator, model, n_nodes, eta_cb, dt_max, ..., ``reason``: the
    failure's reason in words, :func:`cell_reason`) with every trial on (``cell``, ``trial``)
    (padded with NaN / "") and the eigenvalues on (``cell``, ``shape``, ``eigenvalue``)."""
    import xarray as xr

    from cortex.io import load_dataset

    cells = [load_dataset(p) for p in paths]
    if not cells:
        raise ValueError("paths: no stability cells given")
    cells.sort(key=lambda d: (str(d.attrs["model"]), str(d.attrs["integrator"]),
                              int(d.attrs.get("resolution", d.attrs.get("n_nodes", -1))), float(d.attrs["eta_cb"])))
    n_trial = max(d.sizes["trial"] for d in cells)
    data = {}
    for name in ("dt", "outcome", "status", "reason", "failure_time", "steps", "wall_time"):
        text = cells[0][name].dtype.kind in "US"
        table = np.full((len(cells), n_trial), "" if text else np.nan, dtype=object if text else float)
        for i, d in enumerate(cells):
            table[i, :d.sizes["trial"]] = d[name].values
        data[f"trial_{name}"] = xr.Variable(("cell", "trial"), table.astype(str) if text else table,
                                            attrs=dict(cells[0][name].attrs))
    for d in cells:  # cells written before the attribute existed: 3d, the node count
        d.attrs.setdefault("resolution", d.attrs.get("n_nodes", -1))
    for name, (long_name, units) in CELL_ATTRS.items():
        values = np.array([float(d.attrs.get(name, np.nan)) for d in cells])
        data[name] = xr.Variable(("cell",), values, attrs=dict(long_name=long_name, units=units))
    for name in ("integrator", "model"):
        data[name] = xr.Variable(("cell",), np.array([str(d.attrs[name]) for d in cells]))
    data["cell_reason"] = xr.Variable(("cell",), np.array([cell_reason(d) for d in cells]),
                                      attrs=dict(long_name="why dt_max is where it is"))
    data["n_trials"] = xr.Variable(("cell",), np.array([d.sizes["trial"] for d in cells]))
    data["wall_time"] = xr.Variable(("cell",), np.array([float(np.sum(d["wall_time"].values)) for d in cells]),
                                    attrs=dict(long_name="wall time of the trials", units="s"))
    if any("eigenvalue_real" in d for d in cells):
        n_eig = max(d.sizes.get("eigenvalue", 0) for d in cells)
        for part in ("real", "imag"):
            table = np.full((len(cells), 2, n_eig), np.nan)
            for i, d in enumerate(cells):
                if f"eigenvalue_{part}" in d:
                    values = d[f"eigenvalue_{part}"].values
                    table[i, :, :values.shape[1]] = values
            data[f"eigenvalue_{part}"] = xr.Variable(("cell", "shape", "eigenvalue"), table,
                                                     attrs=dict(cells[0].get(f"eigenvalue_{part}",
                                                                             xr.Variable((), 0)).attrs))
    ds = xr.Dataset(data, coords={"cell": np.arange(len(cells)), "trial": np.arange(n_trial)})
    if "eigenvalue_real" in ds:
        ds = ds.assign_coords(shape=["initial", "end"])
    ds.attrs.update(title="cortex stability map: largest stable time step per (integrator, N, eta_cb)",
                    Conventions="CF-1.11", rtol=float(cells[0].attrs["rtol"]))
    return ds


#: Columns of :func:`cell_table` (one row per cell).
TABLE_COLUMNS = ("model", "integrator", "resolution", "n_nodes", "eta_cb", "dt_max", "dt_unstable", "bracketed",
                 "cell_reason", "dt_linear", "dt_ratio", "dt_linear_end", "dt_ratio_end", "lambda_max",
                 "amplification_dt_max", "amplification_dt_unstable", "n_trials", "wall_time")


def cell_table(ds):
    """One row per cell of :func:`gather` (pandas DataFrame, columns :data:`TABLE_COLUMNS`)."""
    import pandas as pd

    table = pd.DataFrame({name: ds[name].values for name in TABLE_COLUMNS})
    table["n_nodes"] = table["n_nodes"].astype(int)
    table["resolution"] = table["resolution"].astype(int)
    table["bracketed"] = table["bracketed"].astype(int)
    return table
