"""The instantaneous flow: the boundary value problem on the half meridian.

``solve_flow(shape, zeta, ...)`` solves the linear first-order system of
:mod:`cortex.axisym.ode` by 4th-order Lobatto IIIA collocation with residual
control (the algorithm of MATLAB's bvp4c used by the seed) on 0 <= s <= L_h:
``method="linear"`` (default) writes the collocation equations of this linear
system down directly and solves them by one banded LU per mesh
(:mod:`cortex.axisym.collocation`); ``method="solve_bvp"`` hands the same
discretisation to ``scipy.integrate.solve_bvp`` (a general nonlinear solver: Newton,
its own Jacobian assembly, sparse LU), kept as the cross-check. The boundary
conditions (S4.7, S4.8) are

    pole    s = 0:    v^s = 0,  v^n' = 0,  M' = 0,  V = 0
    equator s = L_h:  v^s = 0,  v^n' = 0,  M' = 0,  V = 0

(7 ODEs + the unknown pressure P = 8 conditions; V(L_h) = 0 is the volume
constraint). The fixed-shape variant (v^n = 0) solves [v^s, T] with v^s = 0 at
both ends and no pressure.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .collocation import CollocationSystem, HermiteSolution, refined_mesh
from .ode import N_STATE, Q, STATE_NAMES, V, VN, VS, W, Viscosities, deformable_coefficients, fixed_coefficients
from .shape import Shape
from .splines import EVEN, ParitySpline

__all__ = ["FlowSolution", "SolveError", "solve_flow", "active_tension_spline", "check_viscosities", "METHODS"]

METHODS = ("linear", "solve_bvp")
DEFAULT_METHOD = "linear"
DEFAULT_RTOL = 1e-4
DEFAULT_ATOL = 1e-6
DEFAULT_MAX_NODES = 5000


class SolveError(np.linalg.LinAlgError, RuntimeError):
    """The boundary value problem did not converge (or produced non-finite values).

    A LinAlgError, so that the simulation layer reports it as ``status = failed``,
    ``status_reason = solver``.
    """


@dataclass
class FlowSolution:
    """Flow on a half meridian, from :func:`solve_flow`.

    Arrays are given at the shape knots ``s`` (shape (N + 1,), units of R).

    Attributes
    ----------
    s : knot positions, arc length from the pole (R)
    v_s, v_n : tangential (along e_s, pole -> equator) and normal (outward)
        velocity (R / t_a)
    tension_ss : meridional tension t_s^s (zeta_0 units, eta_s / t_a)
    bending_moment : M = eta_cb DH/Dt (eta_s R / t_a); zeros for a fixed shape
    normal_tension : t_n^s = M'; zeros for a fixed shape
    volume_rate : V(s) = 2 pi int_0^s x v^n ds, the volume rate of the cap (R^3/t_a)
    pressure : P, inside minus outside (eta_s / (R t_a)); NaN for a fixed shape
    fixed : True for the fixed-shape variant
    n_nodes : size of the final collocation mesh
    max_rms_residual : largest relative rms residual over the mesh intervals
    solve_time : wall time of the solve (seconds)
    message : the solver's message
    rms_residuals : relative rms residual per final mesh interval (solve_bvp's estimate)
    method : "linear" or "solve_bvp"
    system : the CollocationSystem of the final mesh (method "linear"; None otherwise)
    nodal : (Y (k, n), F (k, n)) the collocation unknowns [y, P] and their derivative at
        the mesh nodes (method "linear"; None otherwise)
    """

    shape: Shape
    s: np.ndarray
    v_s: np.ndarray
    v_n: np.ndarray
    tension_ss: np.ndarray
    bending_moment: np.ndarray
    normal_tension: np.ndarray
    volume_rate: np.ndarray
    pressure: float
    fixed: bool
    n_nodes: int
    max_rms_residual: float
    solve_time: float
    message: str
    rtol: float
    atol: float
    viscosities: Viscosities = field(repr=False)
    interpolant: Callable = field(repr=False)
    mesh: np.ndarray = field(repr=False)
    rms_residuals: np.ndarray | None = field(default=None, repr=False)
    method: str = "solve_bvp"
    system: object = field(default=None, repr=False)
    nodal: tuple | None = field(default=None, repr=False)

    def state(self, s) -> np.ndarray:
        """The state vector at points s: array (7, m) (fixed: (2, m)), rows as in ode.STATE_NAMES."""
        return self.interpolant(np.asarray(s, dtype=float))

    @property
    def dH_dt(self) -> np.ndarray:
        """Material rate of the mean curvature DH/Dt = M / eta_cb at the knots (1/(R t_a))."""
        return self.bending_moment / self.viscosities.eta_cb


def check_viscosities(eta_s, eta_b, eta_cb, fixed: bool = False) -> Viscosities:
    """Validate the viscosities (ValueError naming the bad one) and bundle them."""
    for name, value in (("eta_s", eta_s), ("eta_b", eta_b)):
        if not (isinstance(value, (int, float, np.floating, np.integer)) and np.isfinite(value) and value > 0):
            raise ValueError(f"{name}: must be a positive finite number, got {value!r}")
    if not (isinstance(eta_cb, (int, float, np.floating, np.integer)) and np.isfinite(eta_cb)):
        raise ValueError(f"eta_cb: must be a finite number, got {eta_cb!r}")
    if eta_cb < 0 or (eta_cb == 0 and not fixed):
        raise ValueError(f"eta_cb: must be positive for a deformable shape (it regularises the "
                         f"normal balance), got {eta_cb!r}")
    return Viscosities(eta_s, eta_b, eta_cb if eta_cb > 0 else 1.0)


def active_tension_spline(shape: Shape, zeta) -> ParitySpline:
    """The active tension zeta(s) on the shape as an even/even parity spline.

    ``zeta`` is a number, a callable of the arc length from the pole (vectorised,
    units of R), or an array of values at the shape knots (N + 1,).
    """
    if callable(zeta):
        values = np.asarray(zeta(shape.s), dtype=float)
        values = np.broadcast_to(values, shape.s.shape).copy()
    else:
        values = np.asarray(zeta, dtype=float)
        if values.ndim == 0:
            values = np.full(shape.s.shape, float(values))
    if values.shape != shape.s.shape:
        raise ValueError(f"zeta: need a number, a callable or {shape.s.size} knot values, got shape {values.shape}")
    if not np.all(np.isfinite(values)):
        raise ValueError("zeta: active tension must be finite (found NaN or inf)")
    return ParitySpline(values, shape.half_length, EVEN, EVEN)


class _CoefficientCache:
    """Geometry and ODE coefficients at the last few point sets solve_bvp asks for.

    For a new mesh x solve_bvp asks, per pass, for the nodes, the interval midpoints
    and the two inner 5-point Lobatto points of each interval (its residual
    estimate). When the nodes arrive, the coefficients at all four point sets are
    computed in one vectorised evaluation and stored under the exact bytes of the
    points solve_bvp will pass (the same arithmetic as scipy's); any other point
    set is computed on demand.
    """

    def __init__(self, shape: Shape, zeta: ParitySpline, visc: Viscosities, fixed: bool, size: int = 8):
        self.shape, self.zeta, self.visc, self.fixed = shape, zeta, visc, fixed
        self.size = size
        self.entries: dict = {}

    def _compute(self, s: np.ndarray):
        geom = self.shape.geometry(s)
        zeta = self.zeta(s)
        if self.fixed:
            A, b = fixed_coefficients(geom, zeta, self.visc)
            return A, b, None
        return deformable_coefficients(geom, zeta, self.visc)

    def _store(self, s: np.ndarray, coeffs) -> None:
        while len(self.entries) >= self.size:
            self.entries.pop(next(iter(self.entries)))
        self.entries[(s.size, s.tobytes())] = coeffs

    def __call__(self, s: np.ndarray):
        hit = self.entries.get((s.size, s.tobytes()))
        if hit is not None:
            return hit
        if s.size < 2 or s[0] != 0.0 or not np.all(np.diff(s) > 0):
            coeffs = self._compute(s)
            self._store(s, coeffs)
            return coeffs
        # the nodes of a (new) mesh: also the midpoints and the Lobatto points
        h = np.diff(s)
        middle = s[:-1] + 0.5 * h
        offset = 0.5 * h * (3 / 7) ** 0.5  # as scipy.integrate._bvp.estimate_rms_residuals
        sets = (s, middle, middle + offset, middle - offset)
        batch = self._compute(np.concatenate(sets))
        start = 0
        for points in sets:
            stop = start + points.size
            part = tuple(None if c is None else np.ascontiguousarray(c[..., start:stop]) for c in batch)
            self._store(points, part)
            start = stop
        return self.entries[(s.size, s.tobytes())]


def _deformable_problem(cache: _CoefficientCache, scale: float):
    """solve_bvp callbacks for the scaled state Y = y / scale and parameter P / scale."""
    def fun(s, y, p):
        A, b, d = cache(s)
        return np.einsum("ijm,jm->im", A, y) + b / scale + d * p[0]

    def fun_jac(s, y, p):
        A, _, d = cache(s)
        # copies: solve_bvp modifies the returned arrays in place (AXISYM.md section 7, pitfall 3)
        return A.copy(), d[:, None, :].copy()

    rows_a = (VS, W, Q, V)
    dbc_dya = np.zeros((N_STATE + 1, N_STATE))
    dbc_dyb = np.zeros((N_STATE + 1, N_STATE))
    for i, j in enumerate(rows_a):
        dbc_dya[i, j] = 1.0
        dbc_dyb[4 + i, j] = 1.0
    dbc_dp = np.zeros((N_STATE + 1, 1))

    def bc(ya, yb, p):
        return np.array([ya[VS], ya[W], ya[Q], ya[V], yb[VS], yb[W], yb[Q], yb[V]])

    def bc_jac(ya, yb, p):
        return dbc_dya.copy(), dbc_dyb.copy(), dbc_dp.copy()

    return fun, fun_jac, bc, bc_jac


def _fixed_problem(cache: _CoefficientCache, scale: float):
    """solve_bvp callbacks for the scaled state Y = y / scale."""
    def fun(s, y):
        A, b, _ = cache(s)
        return np.einsum("ijm,jm->im", A, y) + b / scale

    def fun_jac(s, y):
        A, _, _ = cache(s)
        return A.copy()

    dbc_dya = np.array([[1.0, 0.0], [0.0, 0.0]])
    dbc_dyb = np.array([[0.0, 0.0], [1.0, 0.0]])

    def bc(ya, yb):
        return np.array([ya[0], yb[0]])

    def bc_jac(ya, yb):
        return dbc_dya.copy(), dbc_dyb.copy()

    return fun, fun_jac, bc, bc_jac


class _ScaledInterpolant:
    """solve_bvp's interpolant of the scaled state, returned in physical units."""

    def __init__(self, sol, scale: float):
        self.sol, self.scale = sol, scale

    def __call__(self, s, nu: int = 0):
        return self.scale * self.sol(s, nu)


# A warm-start mesh drops a node where both neighbouring intervals of the previous solve
# had an rms residual below COARSEN_FRACTION * rtol (solve_bvp only ever adds nodes, so
# without this the mesh ratchets up as the refined region moves: 558 nodes at the end of
# the furrow run against 413 from the knots). 1/10 keeps the extra refinement passes rare.
COARSEN_FRACTION = 0.1


def _coarsened(mesh: np.ndarray, rms: np.ndarray, rtol: float, spacing: float) -> np.ndarray:
    """Remove every other node between two intervals with residual < COARSEN_FRACTION rtol.

    Merged intervals never exceed the knot spacing (the shape knots are the coarsest mesh).
    """
    h = np.diff(mesh)
    quiet = rms < COARSEN_FRACTION * rtol
    candidates = np.flatnonzero(quiet[:-1] & quiet[1:] & (h[:-1] + h[1:] <= spacing * (1.0 + 1e-9))) + 1
    if candidates.size == 0:
        return mesh
    keep = np.ones(mesh.size, dtype=bool)
    last = -2
    for i in candidates.tolist():  # no two neighbouring nodes: merged intervals stay adjacent pairs
        if i > last + 1:
            keep[i] = False
            last = i
    return mesh[keep]


def _initial_mesh(shape: Shape, guess: FlowSolution | None) -> np.ndarray:
    if guess is None:
        return shape.s.copy()
    mesh = guess.mesh * (shape.half_length / guess.shape.half_length)
    mesh[0], mesh[-1] = 0.0, shape.half_length
    if guess.rms_residuals is not None and guess.rms_residuals.size == mesh.size - 1:
        mesh = _coarsened(mesh, guess.rms_residuals, guess.rtol, shape.half_length / shape.n_intervals)
    return mesh


def _checked_mesh(shape: Shape, mesh) -> np.ndarray:
    mesh = np.asarray(mesh, dtype=float)
    if (mesh.ndim != 1 or mesh.size < 3 or mesh[0] != 0.0 or abs(mesh[-1] - shape.half_length) > 1e-12
            or np.any(np.diff(mesh) <= 0)):
        raise ValueError(f"mesh: need an increasing 1D array from 0 to L_h = {shape.half_length!r}")
    mesh = mesh.copy()
    mesh[-1] = shape.half_length
    return mesh


def _initial_guess(shape: Shape, mesh: np.ndarray, n_state: int, guess: FlowSolution | None, zeta_mean: float):
    """Initial state on the mesh: the previous solution rescaled to the new L_h, or rest."""
    if guess is not None and guess.fixed == (n_state == 2):
        scale = guess.shape.half_length / shape.half_length
        y0 = guess.state(np.clip(mesh * scale, 0.0, guess.shape.half_length))
        p0 = guess.pressure
        return y0, p0
    y0 = np.zeros((n_state, mesh.size))
    y0[1] = zeta_mean  # uniform tension, Laplace pressure
    return y0, 2.0 * zeta_mean / max(shape.x[-1], -shape.z[0])


def solve_flow(shape: Shape, zeta, *, eta_s: float = 1.0, eta_b: float = 1.0, eta_cb: float = 1e-6,
               fixed: bool = False, rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL,
               max_nodes: int = DEFAULT_MAX_NODES,
               guess: FlowSolution | None = None, mesh=None, method: str = DEFAULT_METHOD) -> FlowSolution:
    """Solve the instantaneous flow on an axisymmetric, up-down symmetric shape.

    Parameters
    ----------
    shape : Shape
        The half meridian (e.g. :func:`~cortex.axisym.sphere`, :func:`~cortex.axisym.shape_from_samples`).
    zeta : float, callable or array (N + 1,)
        Active tension (eta_s / t_a): a constant, a vectorised function of the arc
        length from the pole, or values at the shape knots.
    eta_s, eta_b, eta_cb : float
        Shear, bulk and bending viscosity (eta_s; eta_cb in eta_s R^2). eta_cb > 0 for a
        deformable shape.
    fixed : bool
        Impose v^n = 0 (rigid shape; the normal balance and P are dropped).
    rtol, atol : float
        Relative and absolute tolerance on the collocation residual r = y' - f (as
        the seed's bvp4c, S4: 1e-4 and 1e-6 by default). solve_bvp's own test,
        |r| <= tol (1 + |f|) per component, is applied to the state scaled by
        atol / rtol, which turns it into |r| <= rtol |f| + atol; the boundary
        conditions hold to atol.
    max_nodes : int
        Largest collocation mesh allowed before the solve is declared failed.
    guess : FlowSolution, optional
        Warm start, e.g. the solution of the previous time step (rescaled to the
        new half length). Method "linear" needs no initial state and uses only the
        guess's mesh.
    mesh : array, optional
        Initial collocation mesh on [0, L_h]. Default: the mesh of ``guess``
        rescaled to the new half length (its refinement is usually still needed),
        without nodes where the previous residual was far below rtol (never
        coarser than the knots), else the shape knots.
    method : "linear" (default) or "solve_bvp"
        The linear banded collocation solve or scipy's solve_bvp (same
        discretisation, same residual control; see the module docstring).

    Returns
    -------
    FlowSolution

    Raises
    ------
    ValueError for bad input; SolveError when solve_bvp does not converge.
    """
    if not isinstance(shape, Shape):
        raise ValueError(f"shape: need a cortex.axisym.Shape, got {type(shape).__name__}")
    visc = check_viscosities(eta_s, eta_b, eta_cb, fixed)
    for name, value in (("rtol", rtol), ("atol", atol)):
        if not (np.isfinite(value) and 0 < value < 1):
            raise ValueError(f"{name}: must be in (0, 1), got {value!r}")
    scale = atol / rtol
    if int(max_nodes) != max_nodes or max_nodes < shape.s.size:
        raise ValueError(f"max_nodes: need an integer >= the number of knots {shape.s.size}, got {max_nodes!r}")
    if method not in METHODS:
        raise ValueError(f"method: must be one of {', '.join(METHODS)}, got {method!r}")
    zeta_spline = active_tension_spline(shape, zeta)
    mesh = _initial_mesh(shape, guess) if mesh is None else _checked_mesh(shape, mesh)
    if method == "linear":
        return _solve_linear(shape, zeta_spline, visc, bool(fixed), float(rtol), float(atol), int(max_nodes), mesh)
    from scipy.integrate import solve_bvp  # here: scipy.integrate costs ~0.4 s of import (scipy.special)

    n_state = 2 if fixed else N_STATE
    start = time.perf_counter()
    cache = _CoefficientCache(shape, zeta_spline, visc, fixed)
    y0, p0 = _initial_guess(shape, mesh, n_state, guess, float(np.mean(zeta_spline.values)))
    if fixed:
        fun, fun_jac, bc, bc_jac = _fixed_problem(cache, scale)
        result = solve_bvp(fun, bc, mesh, y0 / scale, fun_jac=fun_jac, bc_jac=bc_jac, tol=rtol,
                           max_nodes=int(max_nodes))
    else:
        fun, fun_jac, bc, bc_jac = _deformable_problem(cache, scale)
        result = solve_bvp(fun, bc, mesh, y0 / scale, p=np.array([p0 / scale]), fun_jac=fun_jac,
                           bc_jac=bc_jac, tol=rtol, max_nodes=int(max_nodes))
    elapsed = time.perf_counter() - start
    if result.status != 0:
        raise SolveError(f"solve_bvp did not converge ({result.message}; {result.x.size} nodes)")
    y = scale * result.sol(shape.s)
    pressure = float("nan") if fixed else scale * float(result.p[0])
    if not np.all(np.isfinite(y)) or (not fixed and not np.isfinite(pressure)):
        raise SolveError("solve_bvp returned non-finite values")
    zeros = np.zeros(shape.s.size)
    return FlowSolution(
        shape=shape, s=shape.s.copy(), v_s=y[VS],
        v_n=zeros if fixed else y[VN], tension_ss=y[1],
        bending_moment=zeros if fixed else y[4], normal_tension=zeros if fixed else y[Q],
        volume_rate=zeros if fixed else y[V],
        pressure=pressure, fixed=bool(fixed), rtol=float(rtol), atol=float(atol),
        n_nodes=int(result.x.size), max_rms_residual=float(np.max(result.rms_residuals)),
        solve_time=elapsed, message=str(result.message), viscosities=visc,
        interpolant=_ScaledInterpolant(result.sol, scale), mesh=result.x,
        rms_residuals=result.rms_residuals,
    )


class _LinearInterpolant:
    """The Hermite interpolant of the collocation solution without the P component."""

    def __init__(self, sol: HermiteSolution, n_state: int):
        self.sol, self.n_state = sol, n_state

    def __call__(self, s, nu: int = 0):
        return self.sol(s, nu)[:self.n_state]


def _solve_linear(shape: Shape, zeta_spline: ParitySpline, visc: Viscosities, fixed: bool, rtol: float,
                  atol: float, max_nodes: int, mesh: np.ndarray, system: CollocationSystem | None = None) -> FlowSolution:
    """Linear collocation with solve_bvp's residual control and mesh refinement.

    ``system``: an already built CollocationSystem on ``mesh`` (its first pass).
    """
    start = time.perf_counter()
    scale = atol / rtol
    passes = 0
    while True:
        passes += 1
        if system is None or passes > 1:
            system = CollocationSystem(shape, zeta_spline, visc, mesh, fixed)
        try:
            y, f = system.solve()
        except np.linalg.LinAlgError as exc:
            raise SolveError(f"linear collocation failed: {exc} ({mesh.size} nodes)") from exc
        if not np.all(np.isfinite(y)):
            raise SolveError(f"linear collocation returned non-finite values ({mesh.size} nodes)")
        rms = system.rms_residuals(y, f, scale)
        if np.max(rms) <= rtol:
            break
        mesh = refined_mesh(mesh, rms, rtol)
        if mesh.size > max_nodes:
            raise SolveError(f"linear collocation did not converge (the maximum number of mesh nodes "
                             f"{max_nodes} is exceeded; {mesh.size} nodes needed after {passes} passes)")
    elapsed = time.perf_counter() - start
    n_state = 2 if fixed else N_STATE
    interp = _LinearInterpolant(HermiteSolution(mesh, y, f), n_state)
    at_knots = system.at_knots(y, f)[:n_state]
    zeros = np.zeros(shape.s.size)
    pressure = float("nan") if fixed else float(y[N_STATE, 0])
    return FlowSolution(
        shape=shape, s=shape.s.copy(), v_s=at_knots[VS],
        v_n=zeros if fixed else at_knots[VN], tension_ss=at_knots[1],
        bending_moment=zeros if fixed else at_knots[4], normal_tension=zeros if fixed else at_knots[Q],
        volume_rate=zeros if fixed else at_knots[V],
        pressure=pressure, fixed=fixed, rtol=rtol, atol=atol,
        n_nodes=int(mesh.size), max_rms_residual=float(np.max(rms)), solve_time=elapsed,
        message=f"linear collocation converged ({passes} pass{'es' if passes > 1 else ''})",
        viscosities=visc, interpolant=interp, mesh=mesh, rms_residuals=rms,
        method="linear", system=system, nodal=(y, f),
    )


assert STATE_NAMES[VS] == "v_s" and STATE_NAMES[VN] == "v_n"
