"""The axisymmetric (1D) model as the generic simulation layer sees it.

:class:`AxisymmetricModel` wraps the meridian state, the flow solve and the
explicit Euler move behind a small interface (build / solve / advance /
diagnostics / frame); the integrators of :mod:`cortex.axisym.integrators` step it.

The resolved config (ROADMAP.md section 1) is read under these keys, each with the
default of :func:`cortex.axisym.simulate`:

* ``physics``: ``eta_s``, ``eta_b``, ``eta_cb`` (eta_s; eta_cb in eta_s R^2);
* ``active``: ``zeta0``, ``zeta_hat``, ``sigma``, ``p`` (furrow profile, MODEL.md section 5);
* ``mesh``: ``n_intervals`` (knot intervals of the half meridian);
* ``solver``: ``rtol``, ``atol``, ``max_nodes`` (BVP residual control) and ``bvp_method``
  ("linear": the banded collocation solve, or "solve_bvp");
* ``output``: ``n_shape_samples`` (odd; samples of the full meridian per frame);
* ``time``: ``volume_correction`` (bool, default False; see :mod:`cortex.axisym.stepping`).

Units: lengths R, times t_a = eta_s / zeta_0, viscosities eta_s.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field, replace

import numpy as np

from cortex import checks

from .shape import GL_NODES, GL_WEIGHTS, Shape, sphere
from .solve import (DEFAULT_ATOL, DEFAULT_MAX_NODES, DEFAULT_METHOD, DEFAULT_RTOL, METHODS, FlowSolution,
                    CollocationSystem, _initial_mesh, _solve_linear, active_tension_spline, check_viscosities,
                    solve_flow)
from .splines import EVEN, ParitySpline
from .update import advance_shape

__all__ = ["AxisymmetricModel", "State", "Solution", "DIAGNOSTICS", "FRAME_FIELDS", "furrow_tension"]

#: Per-step scalars of :meth:`AxisymmetricModel.diagnostics` (name: (long name, units)).
DIAGNOSTICS = {
    "volume": ("enclosed cell volume", "R3"),
    "area": ("cortex surface area", "R2"),
    "furrow_radius": ("equatorial (furrow) radius of the cell", "R"),
    "pole_distance": ("distance between the two poles along the division axis", "R"),
    "pressure": ("pressure difference inside minus outside (volume-constraint multiplier)", "eta_s R-1 t_a-1"),
    "max_speed": ("largest speed |v| on the meridian knots", "R t_a-1"),
    "max_normal_speed": ("largest normal speed |v_n| on the meridian knots", "R t_a-1"),
    "residual": ("largest relative rms collocation residual of the flow solve (solve_bvp's measure)", "1"),
    "solve_time": ("wall time of the instantaneous flow solve", "s"),
    "bvp_nodes": ("size of the final collocation mesh of the BVP solve", "1"),
    "half_length": ("meridian arc length from pole to equator", "R"),
}

#: Profiles of :meth:`AxisymmetricModel.frame` (name: (long name, units)), each (s_index,).
FRAME_FIELDS = {
    "arc_length": ("arc length along the meridian from the lower pole", "R"),
    "x": ("cylindrical radius of the meridian", "R"),
    "z": ("axial coordinate of the meridian (equator at z = 0)", "R"),
    "zeta": ("active tension", "eta_s t_a-1"),
    "v_s": ("tangential velocity along the meridian (direction of increasing arc_length)", "R t_a-1"),
    "v_n": ("outward normal velocity", "R t_a-1"),
}


def furrow_tension(s, zeta0: float = 1.0, zeta_hat: float = 3.0, sigma: float = 10.0, p: float = 2.0):
    """Initial furrow profile zeta0 + zeta_hat exp(-sigma |s - pi/2|^p) (MODEL.md section 5).

    s : arc length from the pole on the initial unit sphere (R); sigma in R^-p.

    >>> float(furrow_tension(np.pi / 2, zeta_hat=9.0))
    10.0
    """
    s = np.asarray(s, dtype=float)
    return zeta0 + zeta_hat * np.exp(-sigma * np.abs(s - 0.5 * np.pi) ** p)


@dataclass
class State:
    """The 1D model's state at one time.

    shape : Shape, knots uniform in arc length
    zeta : array (N + 1,), active tension at the knots (eta_s / t_a)
    t : time (t_a); step : number of steps taken
    mesh : collocation mesh to start the next solve from (label units; None: the knots)
    carry : whatever an integrator keeps between steps (e.g. the adaptive step's next dt)
    """

    shape: Shape
    zeta: np.ndarray
    t: float = 0.0
    step: int = 0
    mesh: np.ndarray | None = None
    carry: dict = field(default_factory=dict)


@dataclass
class Solution:
    """The flow at one state: ``flow`` (FlowSolution), ``pressure``, ``solve_time`` (s), ``residual``."""

    flow: FlowSolution
    pressure: float
    solve_time: float
    residual: float


def _get(config: dict, section: str, key: str, default):
    value = (config.get(section) or {}).get(key, default)
    return default if value is None else value


class AxisymmetricModel:
    """The axisymmetric furrow model for the generic simulation layer.

    Parameters
    ----------
    resolved_config : dict
        Sections ``physics``, ``active``, ``mesh``, ``solver``, ``output``, ``time`` as in the
        module docstring; missing keys take their defaults.
    shape, zeta : optional
        A different initial Shape and active tension (number, callable of the arc length
        from the pole, or knot values) instead of the unit sphere and the furrow profile.

    >>> model = AxisymmetricModel({"active": {"zeta_hat": 9.0}, "mesh": {"n_intervals": 50}})
    >>> state = model.initial_state()
    >>> sol = model.solve(state, model.build(state))
    >>> round(model.diagnostics(state, sol)["furrow_radius"], 12)
    1.0
    """

    name = "axisymmetric"

    def __init__(self, resolved_config: dict | None = None, *, shape: Shape | None = None, zeta=None):
        cfg = resolved_config or {}
        self.eta_s = checks.finite("physics.eta_s", _get(cfg, "physics", "eta_s", 1.0))
        self.eta_b = checks.finite("physics.eta_b", _get(cfg, "physics", "eta_b", 1.0))
        self.eta_cb = checks.finite("physics.eta_cb", _get(cfg, "physics", "eta_cb", 1e-6))
        try:
            self.visc = check_viscosities(self.eta_s, self.eta_b, self.eta_cb)
        except ValueError as exc:
            raise ValueError(f"physics.{exc}") from None
        self.zeta0 = checks.finite("active.zeta0", _get(cfg, "active", "zeta0", 1.0))
        self.zeta_hat = checks.finite("active.zeta_hat", _get(cfg, "active", "zeta_hat", 3.0))
        self.sigma = checks.positive("active.sigma", _get(cfg, "active", "sigma", 10.0))
        self.p = checks.positive("active.p", _get(cfg, "active", "p", 2.0))
        self.n_intervals = checks.integer("mesh.n_intervals", _get(cfg, "mesh", "n_intervals", 200), 8)
        self.rtol = checks.positive("solver.rtol", _get(cfg, "solver", "rtol", DEFAULT_RTOL))
        if self.rtol >= 1:
            raise ValueError(f"solver.rtol must be in (0, 1), got {self.rtol!r}")
        self.atol = checks.positive("solver.atol", _get(cfg, "solver", "atol", DEFAULT_ATOL))
        if self.atol >= 1:
            raise ValueError(f"solver.atol must be in (0, 1), got {self.atol!r}")
        self.bvp_method = _get(cfg, "solver", "bvp_method", DEFAULT_METHOD)
        if self.bvp_method not in METHODS:
            raise ValueError(f"solver.bvp_method must be one of {', '.join(METHODS)}, got {self.bvp_method!r}")
        self.n_shape_samples = checks.integer("output.n_shape_samples",
                                              _get(cfg, "output", "n_shape_samples", 201), 3)
        if self.n_shape_samples % 2 == 0:
            raise ValueError(f"output.n_shape_samples must be odd (the equator is a sample), "
                             f"got {self.n_shape_samples}")
        correction = _get(cfg, "time", "volume_correction", False)
        if not isinstance(correction, (bool, np.bool_)):
            raise ValueError(f"time.volume_correction must be true or false, got {correction!r}")
        self.volume_correction = bool(correction)
        if shape is None:
            shape = sphere(1.0, self.n_intervals)
        elif not isinstance(shape, Shape):
            raise ValueError(f"shape: need a cortex.axisym.Shape, got {type(shape).__name__}")
        self.initial_shape = shape
        self.max_nodes = checks.integer("solver.max_nodes", _get(cfg, "solver", "max_nodes", DEFAULT_MAX_NODES),
                                        shape.n_intervals + 1)
        if zeta is None:
            self.initial_zeta = furrow_tension(shape.s, self.zeta0, self.zeta_hat, self.sigma, self.p)
        else:
            self.initial_zeta = active_tension_spline(shape, zeta).values.copy()
        self.initial_volume = shape.volume

    # ------------------------------------------------------------------ the interface
    def initial_state(self) -> State:
        """The state at t = 0: the initial shape and active tension."""
        return State(shape=self.initial_shape, zeta=self.initial_zeta.copy(), t=0.0, step=0)

    def zeta_spline(self, shape: Shape, zeta: np.ndarray) -> ParitySpline:
        """The active tension at the knots as an even/even parity spline in the shape's label."""
        return ParitySpline(zeta, shape.half_length, EVEN, EVEN)

    def build(self, state: State):
        """The collocation system on the state's shape (method "linear"; None for solve_bvp)."""
        if self.bvp_method != "linear":
            return None
        mesh = state.shape.s if state.mesh is None else state.mesh
        return CollocationSystem(state.shape, self.zeta_spline(state.shape, state.zeta), self.visc, mesh)

    def solve(self, state: State, built=None, previous: Solution | None = None) -> Solution:
        """The flow on the state's shape, with solve_bvp's residual control (mesh refined as needed).

        Raises cortex.axisym.SolveError when the mesh limit is exceeded.
        """
        if self.bvp_method == "linear":
            if built is None:
                built = self.build(state)
            flow = _solve_linear(state.shape, built.zeta, self.visc, False, self.rtol, self.atol, self.max_nodes,
                                 built.mesh, system=built)
        else:
            flow = solve_flow(state.shape, state.zeta, eta_s=self.eta_s, eta_b=self.eta_b, eta_cb=self.eta_cb,
                              rtol=self.rtol, atol=self.atol, max_nodes=self.max_nodes,
                              guess=None if previous is None else previous.flow, method="solve_bvp")
        return Solution(flow=flow, pressure=flow.pressure, solve_time=flow.solve_time,
                        residual=flow.max_rms_residual)

    def advance(self, state: State, solution: Solution, dt: float) -> State:
        """One explicit Euler move (S4.9, S4.10: cortex.axisym.update.advance_shape).

        Raises ValueError when the moved meridian is invalid.
        """
        shape, zeta = advance_shape(state.shape, state.zeta, solution.flow, dt)
        if self.volume_correction:
            shape, zeta = self.corrected(shape, zeta)
        return self.next_state(state, shape, zeta, solution, dt)

    def next_state(self, state: State, shape: Shape, zeta: np.ndarray, solution: Solution | None, dt: float,
                   **carry) -> State:
        """The state after a step of size dt, with the solve's mesh carried over as the next start."""
        mesh = None
        if solution is not None and solution.flow.method == "linear":
            mesh = _initial_mesh(shape, solution.flow)
        return State(shape=shape, zeta=zeta, t=state.t + dt, step=state.step + 1, mesh=mesh, carry=dict(carry))

    def corrected(self, shape: Shape, zeta: np.ndarray) -> tuple[Shape, np.ndarray]:
        """Conservative volume correction: move the shape along its normal by (V_0 - V)/A.

        One Newton step on the volume (the residual is O(correction^2)); zeta stays
        attached to the knots, which are re-parametrised to arc length.
        """
        from .stepping import reparametrise

        geom = shape.geometry(shape.s)
        volume, area = volume_and_area(shape)
        delta = (self.initial_volume - volume) / area
        x = shape.x + delta * geom.sin_psi
        z = shape.z - delta * geom.cos_psi
        return reparametrise(x, z, zeta, shape.half_length)

    def diagnostics(self, state: State, solution: Solution) -> dict:
        """Per-step scalars (names as DIAGNOSTICS)."""
        shape = state.shape
        flow = solution.flow
        volume, area = volume_and_area(shape)
        speed = np.hypot(flow.v_s, flow.v_n)
        return dict(volume=volume, area=area, furrow_radius=shape.furrow_radius, pole_distance=shape.pole_distance,
                    pressure=float(solution.pressure), max_speed=float(np.max(speed)),
                    max_normal_speed=float(np.max(np.abs(flow.v_n))), residual=float(solution.residual),
                    solve_time=float(solution.solve_time), bvp_nodes=int(flow.n_nodes),
                    half_length=shape.half_length)

    def frame(self, state: State, solution: Solution) -> dict:
        """Profiles on the full meridian (pole -> equator -> pole), each (n_shape_samples,)."""
        shape = state.shape
        s_full, x, z = shape.sample_meridian(self.n_shape_samples)
        s_half = np.minimum(s_full, 2.0 * shape.half_length - s_full)
        upper = s_full > shape.half_length
        values = solution.flow.state(s_half)
        zeta = self.zeta_spline(shape, state.zeta)(s_half)
        return dict(arc_length=s_full, x=x, z=z, zeta=zeta, v_s=np.where(upper, -values[0], values[0]),
                    v_n=values[2].copy())

    def furrow_radius(self, state: State) -> float:
        """The stop criterion's observable (R)."""
        return state.shape.furrow_radius

    def parameters(self) -> dict:
        """The model's parameters as flat attributes for the Dataset."""
        return dict(zeta0=self.zeta0, zeta_hat=self.zeta_hat, sigma=self.sigma, p=self.p, eta_s=self.eta_s,
                    eta_b=self.eta_b, eta_cb=self.eta_cb, n_intervals=self.initial_shape.n_intervals,
                    n_shape_samples=self.n_shape_samples, bvp_rtol=self.rtol, bvp_atol=self.atol,
                    bvp_max_nodes=int(self.max_nodes), bvp_method=self.bvp_method,
                    volume_correction=int(self.volume_correction))


def volume_and_area(shape: Shape) -> tuple[float, float]:
    """Enclosed volume 2 pi int x^2 z' and area 4 pi int x J (both halves; R^3, R^2) in one evaluation."""
    h = shape.half_length / shape.n_intervals
    pts = (shape.s[:-1, None] + h * GL_NODES[None, :]).ravel()
    wts = np.tile(h * GL_WEIGHTS, shape.n_intervals)
    (x, xp), (_, zp) = shape.derivatives(pts, 1)
    return float(2.0 * np.pi * np.sum(wts * x * x * zp)), float(4.0 * np.pi * np.sum(wts * x * np.hypot(xp, zp)))
