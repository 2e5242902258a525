"""Time evolution of the axisymmetric cortex: ``simulate`` -> xarray Dataset.

Explicit Euler in time (AXISYM.md section 10): at each step the flow is solved
on the current shape (warm-started from the previous solution), the shape is
moved with the full velocity (S4.9) and re-parametrised to arc length, and the
active tension is re-mapped along the normal-only (Euler) correspondence (S4.10),
see :mod:`cortex.axisym.update`. The run stops when the furrow radius reaches
``furrow_stop`` or at ``t_end``; a failing solve or an invalid shape ends it with
``status = "failed: <reason>"``, keeping every saved step.

Units: lengths R, times t_a = eta_s / zeta_0, viscosities eta_s.
"""

from __future__ import annotations

import datetime
import math
import sys
import time as _time
from typing import Callable

import numpy as np

from cortex import checks

from .shape import Shape, sphere
from .solve import DEFAULT_ATOL, DEFAULT_MAX_NODES, DEFAULT_RTOL, FlowSolution, SolveError, active_tension_spline, check_viscosities, solve_flow
from .update import advance_shape

__all__ = ["simulate", "furrow_tension"]



def furrow_tension(s, zeta0: float = 1.0, zeta_hat: float = 3.0, sigma: float = 10.0, p: float = 2.0):
    """Initial furrow profile zeta0 + zeta_hat exp(-sigma |s - pi/2|^p) (MODEL.md section 5).

    s : arc length from the pole on the initial unit sphere (R); sigma in R^-p.
    """
    s = np.asarray(s, dtype=float)
    return zeta0 + zeta_hat * np.exp(-sigma * np.abs(s - 0.5 * np.pi) ** p)


def _check_number(name: str, value, *, positive: bool = False, nonnegative: bool = False) -> float:
    if positive:
        return checks.positive(name, value)
    if nonnegative:
        return checks.nonnegative(name, value)
    return checks.finite(name, value)


def _check_count(name: str, value, minimum: int) -> int:
    return checks.integer(name, value, minimum)


class _Recorder:
    """Collects the saved steps (scalars and sampled shapes) of a trajectory."""

    SCALARS = ("time", "furrow_radius", "pole_distance", "volume", "area", "pressure",
               "solve_time", "bvp_nodes", "half_length")
    PROFILES = ("arc_length", "x", "z", "zeta", "v_s", "v_n")

    def __init__(self, n_samples: int):
        self.n_samples = n_samples
        self.rows: dict[str, list] = {k: [] for k in self.SCALARS + self.PROFILES}
        self.steps: list[int] = []

    def record(self, step: int, t: float, shape: Shape, zeta: np.ndarray, flow: FlowSolution) -> None:
        if self.steps and self.steps[-1] == step:
            return
        s_full, x, z = shape.sample_meridian(self.n_samples)
        s_half = np.minimum(s_full, 2.0 * shape.half_length - s_full)
        upper = s_full > shape.half_length
        state = flow.state(s_half)
        zeta_spline = active_tension_spline(shape, zeta)
        values = dict(time=t, furrow_radius=shape.furrow_radius, pole_distance=shape.pole_distance,
                      volume=shape.volume, area=shape.area, pressure=flow.pressure,
                      solve_time=flow.solve_time, bvp_nodes=flow.n_nodes, half_length=shape.half_length,
                      arc_length=s_full, x=x, z=z, zeta=zeta_spline(s_half),
                      v_s=np.where(upper, -state[0], state[0]), v_n=state[2])
        for key, value in values.items():
            self.rows[key].append(value)
        self.steps.append(step)


_ATTRS = {
    "time": ("time", "t_a"),
    "furrow_radius": ("equatorial (furrow) radius of the cell", "R"),
    "pole_distance": ("distance between the two poles along the division axis", "R"),
    "volume": ("enclosed cell volume", "R3"),
    "area": ("cortex surface area", "R2"),
    "pressure": ("pressure difference inside minus outside (volume-constraint multiplier)", "eta_s R-1 t_a-1"),
    "solve_time": ("wall time of the instantaneous flow solve", "s"),
    "bvp_nodes": ("size of the final collocation mesh of the BVP solve", "1"),
    "half_length": ("meridian arc length from pole to equator", "R"),
    "arc_length": ("arc length along the meridian from the lower pole", "R"),
    "x": ("cylindrical radius of the meridian", "R"),
    "z": ("axial coordinate of the meridian (equator at z = 0)", "R"),
    "zeta": ("active tension", "eta_s t_a-1"),
    "v_s": ("tangential velocity along the meridian (direction of increasing arc_length)", "R t_a-1"),
    "v_n": ("outward normal velocity", "R t_a-1"),
    "s_index": ("index of the meridian sample, lower pole to upper pole", "1"),
}


def _build_dataset(rec: _Recorder, attrs: dict):
    import xarray as xr

    data_vars = {}
    for key in rec.SCALARS[1:]:
        data_vars[key] = (("time",), np.asarray(rec.rows[key], dtype=float if key != "bvp_nodes" else np.int64))
    for key in rec.PROFILES:
        arr = np.asarray(rec.rows[key], dtype=float).reshape(-1, rec.n_samples)
        data_vars[key] = (("time", "s_index"), arr)
    coords = {"time": ("time", np.asarray(rec.rows["time"], dtype=float)),
              "s_index": ("s_index", np.arange(rec.n_samples))}
    ds = xr.Dataset(data_vars, coords=coords, attrs=attrs)
    ds["step"] = (("time",), np.asarray(rec.steps, dtype=np.int64))
    _ATTRS["step"] = ("time step index", "1")
    for name in ds.variables:
        long_name, units = _ATTRS[name]
        ds[name].attrs.update(long_name=long_name, units=units)
    ds["time"].attrs["standard_name"] = "time"
    return ds


def _provenance(parameters: dict) -> dict:
    import scipy

    from cortex import __version__

    now = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    attrs = {
        "Conventions": "CF-1.11",
        "title": "Axisymmetric active viscous cortex trajectory",
        "model": "axisymmetric",
        "institution": "cortex",
        "source": f"cortex {__version__} cortex.axisym.simulate (scipy {scipy.__version__} solve_bvp, "
                  f"numpy {np.__version__}, python {sys.version.split()[0]})",
        "cortex_version": __version__,
        "date_created": now,
        "history": f"{now} created by cortex.axisym.simulate",
        "references": "Baecher, Khoromskaia, Salbreux, Gekle, Front. Phys. 2021, supplement S4",
        "units_note": "lengths in R, times in t_a = eta_s/zeta_0, viscosities in eta_s",
    }
    attrs.update(parameters)
    return attrs


def simulate(zeta_hat: float = 3.0, p: float = 2.0, sigma: float = 10.0, zeta0: float = 1.0,
             eta_s: float = 1.0, eta_b: float = 1.0, eta_cb: float = 1e-6, dt: float = 1e-4,
             t_end: float = 5.0, furrow_stop: float = 0.3, *, save_every: int | None = None,
             n_intervals: int = 200, n_shape_samples: int = 201, rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL,
             max_nodes: int = DEFAULT_MAX_NODES, shape: Shape | None = None, zeta=None,
             progress: bool | Callable[[dict], None] | None = None):
    """Furrow (cleavage) trajectory of the axisymmetric cortex.

    Parameters
    ----------
    zeta_hat, p, sigma, zeta0 : float
        Initial active tension zeta0 + zeta_hat exp(-sigma |s - pi R/2|^p) with s the
        arc length from the pole on the initial unit sphere (MODEL.md section 5).
    eta_s, eta_b, eta_cb : float
        Shear, bulk and bending viscosities (eta_s; eta_cb in eta_s R^2), all > 0.
    dt : float
        Time step (t_a), > 0. Default 1e-4 (S4).
    t_end : float
        Final time (t_a).
    furrow_stop : float
        Stop once the furrow radius is <= furrow_stop (R); 0 disables it.
    save_every : int, optional
        Save every n-th step (the first and last are always saved). Default:
        every 0.01 t_a (round(0.01 / dt) steps, at least 1).
    n_intervals : int
        Knot intervals of the half meridian (N; N + 1 knots uniform in arc length).
    n_shape_samples : int
        Samples of the full meridian (pole to pole, odd) stored per saved step.
    rtol, atol, max_nodes : BVP residual tolerances (default 1e-4, 1e-6 as S4) and mesh limit.
    shape, zeta : optional
        A different initial Shape and/or active tension (number, callable of the arc
        length from the pole, or knot values) instead of the unit sphere / furrow
        profile.
    progress : bool or callable, optional
        True prints a progress line to stderr about every 5 % of t_end; a callable
        receives a dict (step, time, t_end, furrow_radius, solve_time) after every step.

    Returns
    -------
    xarray.Dataset with dimensions ``time`` (saved steps) and ``s_index`` (meridian
    samples): time series ``furrow_radius``, ``pole_distance``, ``volume``, ``area``,
    ``pressure``, ``solve_time``, ``bvp_nodes``, ``half_length``, ``step``; profiles
    ``arc_length``, ``x``, ``z``, ``zeta``, ``v_s``, ``v_n`` (time, s_index); all
    parameters, provenance and ``status`` ("completed: ..." or "failed: <reason>")
    as attributes.
    """
    zeta_hat = _check_number("zeta_hat", zeta_hat)
    p = _check_number("p", p, positive=True)
    sigma = _check_number("sigma", sigma, positive=True)
    zeta0 = _check_number("zeta0", zeta0)
    check_viscosities(_check_number("eta_s", eta_s), _check_number("eta_b", eta_b),
                      _check_number("eta_cb", eta_cb))
    dt = _check_number("dt", dt, positive=True)
    t_end = _check_number("t_end", t_end, positive=True)
    furrow_stop = _check_number("furrow_stop", furrow_stop, nonnegative=True)
    rtol = _check_number("rtol", rtol, positive=True)
    if rtol >= 1:
        raise ValueError(f"rtol must be in (0, 1), got {rtol!r}")
    atol = _check_number("atol", atol, positive=True)
    n_intervals = _check_count("n_intervals", n_intervals, 8)
    n_shape_samples = _check_count("n_shape_samples", n_shape_samples, 3)
    if n_shape_samples % 2 == 0:
        raise ValueError(f"n_shape_samples: must be odd (the equator is a sample), got {n_shape_samples}")
    save_every = max(1, round(0.01 / dt)) if save_every is None else _check_count("save_every", save_every, 1)
    initial_shape = "unit sphere" if shape is None else "custom"
    if shape is None:
        shape = sphere(1.0, n_intervals)
    elif not isinstance(shape, Shape):
        raise ValueError(f"shape: need a cortex.axisym.Shape, got {type(shape).__name__}")
    max_nodes = _check_count("max_nodes", max_nodes, shape.n_intervals + 1)
    if furrow_stop >= shape.furrow_radius:
        raise ValueError(f"furrow_stop must be below the initial furrow radius {shape.furrow_radius:.4g}, got {furrow_stop!r}")
    if zeta is None:
        zeta_knots = furrow_tension(shape.s, zeta0, zeta_hat, sigma, p)
    else:
        zeta_knots = active_tension_spline(shape, zeta).values.copy()
    n_steps = int(math.ceil(t_end / dt - 1e-9))

    parameters = dict(zeta0=zeta0, zeta_hat=zeta_hat, sigma=sigma, p=p, eta_s=float(eta_s), eta_b=float(eta_b),
                      eta_cb=float(eta_cb), dt=dt, t_end=t_end, furrow_stop=furrow_stop, save_every=save_every,
                      n_intervals=shape.n_intervals, n_shape_samples=n_shape_samples, bvp_rtol=rtol, bvp_atol=atol,
                      bvp_max_nodes=int(max_nodes), time_integrator="explicit Euler (S4.9, S4.10)",
                      initial_shape=initial_shape if zeta is None else f"{initial_shape}, custom zeta")
    recorder = _Recorder(n_shape_samples)
    report = _progress_reporter(progress, t_end)
    status = None
    flow = None
    step = 0
    wall_start = _time.perf_counter()
    last = None  # (step, t, shape, zeta, flow) of the last solved state
    try:
        while True:
            t = step * dt
            try:
                flow = solve_flow(shape, zeta_knots, eta_s=eta_s, eta_b=eta_b, eta_cb=eta_cb, rtol=rtol, atol=atol,
                                  max_nodes=max_nodes, guess=flow)
            except SolveError as exc:
                status = f"failed: {exc} at t={t:.6g}"
                break
            last = (step, t, shape, zeta_knots, flow)
            if shape.furrow_radius <= furrow_stop:
                status = f"completed: furrow radius {shape.furrow_radius:.6g} <= furrow_stop at t={t:.6g}"
            elif step >= n_steps:
                status = f"completed: t_end reached at t={t:.6g}"
            if step % save_every == 0 or status is not None:
                recorder.record(step, t, shape, zeta_knots, flow)
            report(dict(step=step, time=t, t_end=t_end, furrow_radius=shape.furrow_radius,
                        solve_time=flow.solve_time))
            if status is not None:
                break
            try:
                shape, zeta_knots = advance_shape(shape, zeta_knots, flow, dt)
            except ValueError as exc:
                status = f"failed: invalid shape after the step from t={t:.6g}: {exc}"
                break
            step += 1
    except KeyboardInterrupt:
        status = f"failed: interrupted at step {step}"
    except Exception as exc:  # never lose the trajectory computed so far
        status = f"failed: {type(exc).__name__}: {exc} at step {step}"
    if last is not None:
        recorder.record(*last)
    attrs = _provenance(parameters)
    attrs.update(status=status, n_steps=int(last[0]) if last else 0,
                 final_time=float(last[1]) if last else 0.0,
                 wall_time=float(_time.perf_counter() - wall_start))
    ds = _build_dataset(recorder, attrs)
    if ds.sizes["time"] > 0:
        ds.attrs["volume_drift"] = float(ds.volume[-1] / ds.volume[0] - 1.0)
    return ds


def _progress_reporter(progress, t_end: float):
    if callable(progress):
        return progress
    if not progress:
        return lambda info: None
    state = {"next": 0.0}

    def report(info: dict) -> None:
        if info["time"] + 1e-12 >= state["next"]:
            print(f"[cortex.axisym] t = {info['time']:.4g} / {t_end:.4g} t_a, "
                  f"furrow radius {info['furrow_radius']:.4f} R", file=sys.stderr, flush=True)
            state["next"] = info["time"] + 0.05 * t_end

    return report
