"""The axisymmetric (1D) model as the generic simulation layer sees it (``model: axisymmetric``).

:class:`AxisymmetricModel` wraps the meridian state, the flow solve and the explicit
Euler move behind the interface of :class:`cortex.simulation.Model` (build / solve /
advance / diagnostics / frame / checkpoint); the integrators of
:mod:`cortex.axisym.integrators` step it (registered in :mod:`cortex.integrators`).

The resolved config (``cortex/schemas/run.yaml``) is read under these keys; a partial dict
is accepted, missing keys take the defaults of :func:`cortex.axisym.simulate`:

* ``physics``: ``eta_s``, ``eta_b``, ``eta_cb`` (eta_s; eta_cb in eta_s R^2); ``friction``,
  ``shear_rate`` must be 0 and ``fixed_shape`` false (not in the 1D model);
* ``active``: the furrow profile (``zeta0``, ``zeta_hat``, ``sigma``, ``p``, ``rings``) through
  :func:`cortex.scenes.initial_tension` on the initial unit sphere (s = R theta);
* ``mesh``: ``n_intervals`` (knot intervals of the half meridian);
* ``solver``: ``rtol``, ``atol``, ``max_nodes`` (BVP residual control) and ``bvp_method``
  ("linear": the banded collocation solve, default; or "solve_bvp");
* ``output``: ``n_shape_samples`` (odd; samples of the full meridian per frame);
* ``time``: ``volume_correction`` (bool, default False; :meth:`AxisymmetricModel.corrected`).

Units: lengths R, times t_a = eta_s / zeta_0, viscosities eta_s.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from cortex import checks, scenes, trajectory
from cortex.simulation import Model

from . import kernels
from .shape import GL_NODES, GL_WEIGHTS, Shape, sphere
from .solve import (DEFAULT_ATOL, DEFAULT_MAX_NODES, DEFAULT_METHOD, DEFAULT_RTOL, METHODS, CollocationSystem,
                    FlowSolution, _solve_linear, active_tension_spline, check_viscosities, solve_flow)
from .splines import EVEN, ParitySpline
from .update import advance_shape

__all__ = ["AxisymmetricModel", "State", "Solution", "DIAGNOSTICS", "FRAME_FIELDS", "furrow_tension",
           "volume_and_area"]

#: Per-step scalars of :meth:`AxisymmetricModel.diagnostics` of the 1D model's own (the common
#: ones are in cortex.trajectory.VARIABLES): name -> (long name, units).
DIAGNOSTICS = {
    "bvp_residual": ("largest relative rms collocation residual of the BVP solve (solve_bvp's measure, "
                     "controlled to solver.rtol)", "1"),
}
for _name, (_long, _units) in DIAGNOSTICS.items():
    trajectory.describe(_name, _long, _units)

#: The collocation mesh of a step starts from the previous step's (:func:`next_mesh`): refined
#: ahead where the residual was above REFINE_AHEAD * rtol (else 35 % of the furrow run's steps
#: needed a second pass), coarsened every COARSEN_EVERY steps where it was below
#: COARSEN_BELOW * rtol on both sides of a node that is not a knot.
REFINE_AHEAD = 0.5
COARSEN_BELOW = 0.1
COARSEN_EVERY = 10


def next_mesh(flow: FlowSolution, shape: Shape, coarsen: bool) -> np.ndarray:
    """The collocation mesh to start the next step's solve with, in the new shape's label.

    ``flow``: the solve of the previous step (its mesh and rms residuals); ``shape``: the new
    shape (the mesh is rescaled by the ratio of the half lengths; the knots stay nodes).
    """
    mesh, rms, rtol = flow.mesh, flow.rms_residuals, flow.rtol
    h = np.diff(mesh)
    if coarsen:
        knots = flow.shape.s
        spacing = flow.shape.half_length / flow.shape.n_intervals
        index = np.clip(np.rint(mesh / spacing).astype(int), 0, knots.size - 1)
        at_knot = np.abs(mesh - knots[index]) <= 1e-10 * flow.shape.half_length
        quiet = rms < COARSEN_BELOW * rtol
        candidate = np.zeros(mesh.size, dtype=bool)
        candidate[1:-1] = quiet[:-1] & quiet[1:] & ~at_knot[1:-1]
        # every other node of a run of candidates (never two neighbours: merged intervals stay pairs)
        order = np.arange(mesh.size)
        start = candidate & ~np.concatenate([[False], candidate[:-1]])
        run_start = np.maximum.accumulate(np.where(start, order, 0))
        drop = candidate & ((order - run_start) % 2 == 0)
        mesh = mesh[~drop]
        h = np.diff(mesh)
        busy = np.zeros(h.size, dtype=bool)
    else:
        busy = rms > REFINE_AHEAD * rtol
    if np.any(busy):
        mesh = np.sort(np.concatenate([mesh, mesh[:-1][busy] + 0.5 * h[busy]]))
    mesh = mesh * (shape.half_length / flow.shape.half_length)
    mesh[0], mesh[-1] = 0.0, shape.half_length
    return mesh

#: Profiles of :meth:`AxisymmetricModel.frame`, each on dimension s_index.
FRAME_FIELDS = ("arc_length", "x", "z", "zeta", "v_s", "v_n")


def furrow_tension(s, zeta0: float = 1.0, zeta_hat: float = 3.0, sigma: float = 10.0, p: float = 2.0):
    """Initial furrow profile zeta0 + zeta_hat exp(-sigma |s - pi/2|^p) (MODEL.md section 5).

    s : arc length from the pole on the initial unit sphere (R); sigma in R^-p.

    >>> float(furrow_tension(np.pi / 2, zeta_hat=9.0))
    10.0
    """
    return scenes.initial_tension({"zeta0": zeta0, "zeta_hat": zeta_hat, "sigma": sigma, "p": p}, s)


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


class AxisymmetricModel(Model):
    """The axisymmetric furrow model for the generic simulation layer (``model: axisymmetric``).

    Parameters
    ----------
    config : dict
        A resolved run config (or a partial one: missing keys take their defaults), see
        the module docstring.
    shape, zeta : optional
        A different initial Shape and active tension (number, callable of the arc length
        from the pole, or knot values) instead of the unit sphere and the config's profile.

    >>> model = AxisymmetricModel({"active": {"zeta_hat": 9.0}, "mesh": {"n_intervals": 50}})
    >>> state = model.initial_state()
    >>> sol = model.solve(state, model.build(state))
    >>> round(model.diagnostics(state, sol)["furrow_radius"], 12)
    1.0
    """

    name = "axisymmetric"
    title = "Axisymmetric active viscous cortex trajectory (1D meridian model)"

    def __init__(self, config: dict | None = None, *, shape: Shape | None = None, zeta=None):
        cfg = config or {}
        super().__init__(cfg)
        self.eta_s = checks.finite("physics.eta_s", _get(cfg, "physics", "eta_s", 1.0))
        self.eta_b = checks.finite("physics.eta_b", _get(cfg, "physics", "eta_b", 1.0))
        self.eta_cb = checks.finite("physics.eta_cb", _get(cfg, "physics", "eta_cb", 1e-6))
        try:
            self.visc = check_viscosities(self.eta_s, self.eta_b, self.eta_cb)
        except ValueError as exc:
            raise ValueError(f"physics.{exc}") from None
        for key in ("friction", "shear_rate"):
            value = _get(cfg, "physics", key, 0.0)
            if value != 0:
                raise ValueError(f"physics.{key}: the axisymmetric model has none (must be 0), got {value!r}")
        if _get(cfg, "physics", "fixed_shape", False):
            raise ValueError("physics.fixed_shape: the axisymmetric model's trajectories move the shape "
                             "(use cortex.axisym.solve_flow(..., fixed=True) for the fixed-shape flow)")
        active = dict(cfg.get("active") or {})
        active.setdefault("zeta0", 1.0)
        active.setdefault("zeta_hat", 3.0)
        active.setdefault("sigma", 10.0)
        active.setdefault("p", 2.0)
        self.active = active
        self.zeta0 = checks.finite("active.zeta0", active["zeta0"])
        self.zeta_hat = checks.finite("active.zeta_hat", active["zeta_hat"])
        self.sigma = checks.positive("active.sigma", active["sigma"])
        self.p = checks.positive("active.p", active["p"])
        self.n_intervals = checks.integer("mesh.n_intervals", _get(cfg, "mesh", "n_intervals", 200), 8)
        self.rtol = checks.positive("solver.rtol", _get(cfg, "solver", "rtol", DEFAULT_RTOL))
        self.atol = checks.positive("solver.atol", _get(cfg, "solver", "atol", DEFAULT_ATOL))
        for key in ("rtol", "atol"):
            if getattr(self, key) >= 1:
                raise ValueError(f"solver.{key} must be in (0, 1), got {getattr(self, key)!r}")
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
            self.initial_zeta = np.asarray(scenes.initial_tension(active, shape.s), dtype=float)
        else:
            self.initial_zeta = active_tension_spline(shape, zeta).values.copy()
        self.initial_volume = volume_and_area(shape)[0]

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

        Raises cortex.axisym.SolveError (a RuntimeError) when the mesh limit is exceeded.
        """
        if self.bvp_method == "linear":
            if built is None:
                built = self.build(state)
            flow = _solve_linear(state.shape, built.zeta, self.visc, False, self.rtol, self.atol, self.max_nodes,
                                 built.mesh, system=built)
            residual = flow.system.equation_residual(*flow.nodal)
        else:
            flow = solve_flow(state.shape, state.zeta, eta_s=self.eta_s, eta_b=self.eta_b, eta_cb=self.eta_cb,
                              rtol=self.rtol, atol=self.atol, max_nodes=self.max_nodes,
                              guess=None if previous is None else previous.flow, method="solve_bvp")
            residual = float("nan")
        return Solution(flow=flow, pressure=flow.pressure, solve_time=flow.solve_time, residual=residual)

    def advance(self, state: State, solution: Solution, dt: float) -> State:
        """One explicit Euler move (S4.9, S4.10: cortex.axisym.update.advance_shape).

        Raises ValueError when the moved meridian is invalid.
        """
        start = _time.perf_counter()
        system = solution.flow.system if solution.flow.method == "linear" else None
        zeta_spline = system.zeta if system is not None and system.shape is state.shape else None
        shape, zeta = advance_shape(state.shape, state.zeta, solution.flow, dt, zeta_spline=zeta_spline)
        if self.volume_correction:
            shape, zeta = self.corrected(shape, zeta)
        return self.next_state(state, shape, zeta, solution, dt, update_time=_time.perf_counter() - start)

    def next_state(self, state: State, shape: Shape, zeta: np.ndarray, solution: Solution | None, dt: float,
                   **carry) -> State:
        """The state after a step of size dt, with the solve's mesh carried over as the next start."""
        mesh = None
        if solution is not None and solution.flow.method == "linear":
            mesh = next_mesh(solution.flow, shape, coarsen=(state.step + 1) % COARSEN_EVERY == 0)
        return State(shape=shape, zeta=zeta, t=state.t + dt, step=state.step + 1, mesh=mesh, carry=dict(carry))

    def corrected(self, shape: Shape, zeta: np.ndarray) -> tuple[Shape, np.ndarray]:
        """Conservative volume correction: move the shape along its normal by (V_0 - V)/A.

        One Newton step on the volume (the remaining error is O(correction^2)), within the
        re-parametrisation (cortex.axisym.stepping.reparametrise, target_volume).
        """
        from .stepping import reparametrise

        return reparametrise(shape.x, shape.z, zeta, shape.half_length, target_volume=self.initial_volume)

    def diagnostics(self, state: State, solution: Solution) -> dict:
        """Per-step scalars (names as cortex.trajectory.VARIABLES, plus DIAGNOSTICS).

        ``residual``: the collocation equations' relative residual after the banded solve (the
        discrete force balance; absent for solve_bvp); ``bvp_residual``: the rms collocation residual
        estimate that the mesh refinement keeps below solver.rtol; ``grid_mode``: the 1D analogue
        of the 3D indicator, max|v^n_i - (v^n_{i-1} + v^n_{i+1})/2| / max|v^n| over the knots.
        """
        shape = state.shape
        flow = solution.flow
        volume, area = volume_and_area(shape)
        speed = np.hypot(flow.v_s, flow.v_n)
        vn = flow.v_n
        ext = np.concatenate([vn[1:2], vn, vn[-2:-1]])  # even about pole and equator
        grid = np.max(np.abs(vn - 0.5 * (ext[:-2] + ext[2:]))) / max(np.max(np.abs(vn)), 1e-300)
        out = dict(volume=volume, area=area, furrow_radius=shape.furrow_radius, pole_distance=shape.pole_distance,
                   pressure=float(solution.pressure), max_speed=float(np.max(speed)),
                   max_normal_speed=float(np.max(np.abs(vn))), residual=float(solution.residual),
                   bvp_residual=float(flow.max_rms_residual), grid_mode=float(grid),
                   solve_time=float(solution.solve_time), bvp_nodes=int(flow.n_nodes),
                   half_length=shape.half_length, update_time=float(state.carry.get("update_time", 0.0)))
        if not np.isfinite(out["residual"]):  # solve_bvp: no equation residual
            del out["residual"]
        return out

    def frame(self, state: State, solution: Solution) -> dict:
        """Profiles on the full meridian (pole -> equator -> pole), each (s_index,)."""
        shape = state.shape
        s_full, x, z = shape.sample_meridian(self.n_shape_samples)
        s_half = np.minimum(s_full, 2.0 * shape.half_length - s_full)
        upper = s_full > shape.half_length
        values = solution.flow.state(s_half)
        zeta = self.zeta_spline(shape, state.zeta)(s_half)
        dims = ("s_index",)
        return dict(arc_length=(dims, s_full), x=(dims, x), z=(dims, z), zeta=(dims, zeta),
                    v_s=(dims, np.where(upper, -values[0], values[0])), v_n=(dims, values[2].copy()))

    def static(self) -> dict:
        return {"s_index": (("s_index",), np.arange(self.n_shape_samples), {})}

    def attributes(self) -> dict:
        return dict(n_intervals=int(self.initial_shape.n_intervals), bvp_method=self.bvp_method,
                    initial_volume=float(self.initial_volume))

    def checkpoint(self, state: State, history: dict) -> dict:
        out = {"x": (("knot",), np.array(state.shape.x)), "z": (("knot",), np.array(state.shape.z)),
               "zeta": (("knot",), np.array(state.zeta)), "half_length": np.float64(state.shape.half_length),
               "t": np.float64(state.t), "step": np.int64(state.step)}
        if state.mesh is not None:
            out["mesh"] = (("mesh_node",), np.array(state.mesh))
        return out

    def restore(self, variables: dict, history: dict) -> State:
        shape = Shape(variables["x"], variables["z"], float(variables["half_length"]))
        mesh = np.array(variables["mesh"], dtype=float) if "mesh" in variables else None
        return State(shape=shape, zeta=np.array(variables["zeta"], dtype=float), t=float(variables["t"]),
                     step=int(variables["step"]), mesh=mesh)

    def furrow_radius(self, state: State) -> float:
        """The stop criterion's observable (R)."""
        return state.shape.furrow_radius


def volume_and_area(shape: Shape) -> tuple[float, float]:
    """Enclosed volume 2 pi int x^2 z' and area 4 pi int x J (both halves; R^3, R^2) in one evaluation."""
    fast = kernels.volume_and_area(shape._xz_spline, GL_NODES, GL_WEIGHTS)
    if fast is not None:
        return fast
    wts = shape.quadrature_weights()
    (x, xp), (_, zp) = shape.gauss_derivatives(1)
    return float(2.0 * np.pi * np.sum(wts * x * x * zp)), float(4.0 * np.pi * np.sum(wts * x * np.hypot(xp, zp)))
