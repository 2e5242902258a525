"""Time evolution of the axisymmetric cortex: ``simulate`` -> xarray Dataset.

A thin front end of the generic simulation layer: the arguments become a run config
(``scene: furrow``, ``model: axisymmetric``) that :func:`cortex.simulation.run` steps with the
:class:`~cortex.axisym.model.AxisymmetricModel` and the chosen integrator
(:mod:`cortex.axisym.integrators`): ``explicit-euler`` (the paper's rule, S4.9 and S4.10,
see :mod:`cortex.axisym.update`), ``linearly-implicit`` or ``rosenbrock2``. The run stops
when the furrow radius reaches ``furrow_stop`` or at ``t_end``; a failing solve or an
invalid shape ends it with the status of the simulation layer (``failed``/``unstable`` and
``status_reason``), keeping every step computed.

The Dataset has the common layout (``cortex.trajectory``): every step's scalars on
dimension ``time``, the meridian profiles of every ``save_every``-th step on dimension
``frame`` (coordinate ``frame_time``) x ``s_index``.

Units: lengths R, times t_a = eta_s / zeta_0, viscosities eta_s.
"""

from __future__ import annotations

import sys
from typing import Callable

from cortex import checks

from .model import AxisymmetricModel, furrow_tension
from .shape import Shape
from .solve import DEFAULT_ATOL, DEFAULT_MAX_NODES, DEFAULT_METHOD, DEFAULT_RTOL, active_tension_spline, check_viscosities

__all__ = ["simulate", "furrow_tension", "run_config"]


def _check_number(name: str, value, *, positive: bool = False, nonnegative: bool = False) -> float:
    if positive:
        return checks.positive(name, value)
    if nonnegative:
        return checks.nonnegative(name, value)
    return checks.finite(name, value)


def run_config(zeta_hat: float = 3.0, p: float = 2.0, sigma: float = 10.0, zeta0: float = 1.0,
               eta_s: float = 1.0, eta_b: float = 1.0, eta_cb: float = 1e-6, dt: float = 1e-4,
               t_end: float = 5.0, furrow_stop: float = 0.3, *, save_every: int | None = None,
               n_intervals: int = 200, n_shape_samples: int = 201, rtol: float = DEFAULT_RTOL,
               atol: float = DEFAULT_ATOL, max_nodes: int = DEFAULT_MAX_NODES,
               integrator: str = "explicit-euler", bvp_method: str = DEFAULT_METHOD,
               volume_correction: bool = False) -> dict:
    """The run config (before :func:`cortex.config.resolve`) equivalent to :func:`simulate`'s arguments."""
    save_every = max(1, round(0.01 / dt)) if save_every is None else save_every
    return {
        "scene": "furrow", "model": "axisymmetric",
        "physics": {"eta_s": eta_s, "eta_b": eta_b, "eta_cb": eta_cb},
        "active": {"zeta0": zeta0, "zeta_hat": zeta_hat, "sigma": sigma, "p": p},
        "mesh": {"n_intervals": n_intervals},
        "time": {"integrator": integrator, "dt": dt, "t_end": t_end, "furrow_stop": furrow_stop,
                 "save_every": save_every, "volume_correction": volume_correction},
        "solver": {"rtol": rtol, "atol": atol, "max_nodes": max_nodes, "bvp_method": bvp_method},
        "output": {"n_shape_samples": n_shape_samples},
    }


def simulate(zeta_hat: float = 3.0, p: float = 2.0, sigma: float = 10.0, zeta0: float = 1.0,
             eta_s: float = 1.0, eta_b: float = 1.0, eta_cb: float = 1e-6, dt: float = 1e-4,
             t_end: float = 5.0, furrow_stop: float = 0.3, *, save_every: int | None = None,
             n_intervals: int = 200, n_shape_samples: int = 201, rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL,
             max_nodes: int = DEFAULT_MAX_NODES, shape: Shape | None = None, zeta=None,
             integrator: str = "explicit-euler", bvp_method: str = DEFAULT_METHOD, volume_correction: bool = False,
             progress: bool | Callable[[dict], None] | None = None, output=None):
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
        Save the profiles every n-th step (dimension ``frame``; the first and last are
        always saved). Default: every 0.01 t_a (round(0.01 / dt) steps, at least 1).
    n_intervals : int
        Knot intervals of the half meridian (N; N + 1 knots uniform in arc length).
    n_shape_samples : int
        Samples of the full meridian (pole to pole, odd) stored per frame.
    rtol, atol, max_nodes : BVP residual tolerances (default 1e-4, 1e-6 as S4) and mesh limit.
    shape, zeta : optional
        A different initial Shape and/or active tension (number, callable of the arc
        length from the pole, or knot values) instead of the unit sphere / furrow
        profile.
    integrator : "explicit-euler" (default, the paper's rule), "linearly-implicit" or "rosenbrock2"
        (second order, stable beyond the explicit limit; cortex.axisym.integrators).
    bvp_method : "linear" (default) or "solve_bvp" (explicit-euler only).
    volume_correction : bool
        Restore the initial volume after every step (a normal shift, AxisymmetricModel.corrected).
    progress : bool or callable, optional
        True prints a progress line to stderr about every 5 % of t_end; a callable
        receives after every step the simulation layer's dict (step, time, t_end, dt,
        furrow_radius, step_wall_time).
    output : path, optional
        Also write the Dataset there (NetCDF, atomically).

    Returns
    -------
    xarray.Dataset in the common layout of ``cortex.trajectory``: every step's ``furrow_radius``,
    ``pole_distance``, ``volume``, ``area``, ``pressure``, ``max_speed``, ``residual``, ``bvp_residual``,
    ``solve_time``, ``bvp_nodes``, ``half_length``, ``step``, ... on ``time``; the profiles
    ``arc_length``, ``x``, ``z``, ``zeta``, ``v_s``, ``v_n`` on (``frame``, ``s_index``); the
    parameters (also under their own names: ``zeta_hat``, ``dt``, ...), provenance and the
    status (``status``, ``status_reason``, ``status_message``, ``volume_drift``) as attributes.
    """
    from cortex import config as config_mod
    from cortex.simulation import run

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
    n_intervals = checks.integer("n_intervals", n_intervals, 8)
    n_shape_samples = checks.integer("n_shape_samples", n_shape_samples, 3)
    if n_shape_samples % 2 == 0:
        raise ValueError(f"n_shape_samples: must be odd (the equator is a sample), got {n_shape_samples}")
    save_every = max(1, round(0.01 / dt)) if save_every is None else checks.integer("save_every", save_every, 1)
    if shape is not None and not isinstance(shape, Shape):
        raise ValueError(f"shape: need a cortex.axisym.Shape, got {type(shape).__name__}")
    initial_radius = 1.0 if shape is None else shape.furrow_radius
    max_nodes = checks.integer("max_nodes", max_nodes, (n_intervals if shape is None else shape.n_intervals) + 1)
    if furrow_stop >= initial_radius:
        raise ValueError(f"furrow_stop must be below the initial furrow radius {initial_radius:.4g}, got {furrow_stop!r}")
    if zeta is not None:
        active_tension_spline(shape if shape is not None else _sphere(n_intervals), zeta)  # checks it
    cfg = run_config(zeta_hat, p, sigma, zeta0, eta_s, eta_b, eta_cb, dt, t_end, furrow_stop, save_every=save_every,
                     n_intervals=n_intervals if shape is None else shape.n_intervals, n_shape_samples=n_shape_samples,
                     rtol=rtol, atol=atol, max_nodes=max_nodes, integrator=integrator, bvp_method=bvp_method,
                     volume_correction=volume_correction)
    if furrow_stop >= 1.0:  # a larger custom shape: the schema only knows the unit sphere
        cfg["time"]["furrow_stop"] = 0.0
    resolved = config_mod.resolve(cfg)
    if furrow_stop >= 1.0:
        resolved["time"]["furrow_stop"] = furrow_stop
    model = AxisymmetricModel(resolved, shape=shape, zeta=zeta)
    ds = run(resolved, model=model, progress=_progress_reporter(progress, t_end), output=output)
    initial = "unit sphere" if shape is None else "custom"
    ds.attrs.update(zeta0=zeta0, zeta_hat=zeta_hat, sigma=sigma, p=p, eta_s=float(eta_s), eta_b=float(eta_b),
                    eta_cb=float(eta_cb), dt=dt, t_end=t_end, furrow_stop=furrow_stop, save_every=save_every,
                    n_shape_samples=n_shape_samples, bvp_rtol=rtol, bvp_atol=atol, bvp_max_nodes=int(max_nodes),
                    initial_shape=initial if zeta is None else f"{initial}, custom zeta")
    return ds


def _sphere(n_intervals: int) -> Shape:
    from .shape import sphere

    return sphere(1.0, n_intervals)


def _progress_reporter(progress, t_end: float):
    if callable(progress):
        return progress
    if not progress:
        return None
    state = {"next": 0.0}

    def report(info: dict) -> None:
        if info["time"] + 1e-12 >= state["next"]:
            print(f"[cortex.axisym] t = {info['time']:.4g} / {t_end:.4g} t_a, "
                  f"furrow radius {info['furrow_radius']:.4f} R", file=sys.stderr, flush=True)
            state["next"] = info["time"] + 0.05 * t_end

    return report
