"""The instantaneous flow of the active cortex on a given surface: ``cortex.solve_flow``.

Ties together the geometry (:mod:`cortex.fit`), the assembly (:mod:`cortex.assembly`) and the
constrained solve (:mod:`cortex.solve`), after checking every argument.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from cortex import checks
from cortex.assembly import assemble, velocity_bases
from cortex.fit import Geometry
from cortex.forces import force_density
from cortex.solve import METHODS, solve_system


@dataclass
class Flow:
    """Result of :func:`solve_flow`.

    velocity : (N, 3) Cartesian nodal velocity [R/t_a].
    pressure : uniform pressure difference P = inside − outside [η_s/(R t_a)]; for a fixed
        shape (no volume multiplier) the area-weighted mean normal reaction.
    residual : relative 2-norm of the discrete force-balance residual.
    timings : seconds spent in ``geometry``, ``assembly`` and ``solve``.
    moment : (N,) bending moment M = η_cb DH/Dt (zeros when η_cb = 0).
    multipliers : the Lagrange multipliers by name (pressure, force_x…, torque_x…, rotation_k).
    """

    velocity: np.ndarray
    pressure: float
    residual: float
    timings: dict
    moment: np.ndarray
    multipliers: dict
    geometry: Geometry = field(repr=False)
    info: dict = field(default_factory=dict)

    @property
    def normal_velocity(self) -> np.ndarray:
        """v^n = n·v at every node, (N,)."""
        return np.einsum("ni,ni->n", self.velocity, self.geometry.normal)

    @property
    def tangential_velocity(self) -> np.ndarray:
        """v_t = (I − n⊗n) v at every node, (N, 3)."""
        return self.velocity - self.normal_velocity[:, None] * self.geometry.normal


def _check_nodal(name, value, n, width=None):
    if value is not None and np.iscomplexobj(value):
        raise ValueError(f"{name} must be real, got a complex array")
    try:
        arr = np.asarray(value, dtype=float) if value is not None else None
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a numeric array, got {type(value).__name__}") from None
    expect = (n,) if width is None else (n, width)
    if arr is None or arr.shape != expect:
        got = None if arr is None else arr.shape
        raise ValueError(f"{name} must be an array of shape {expect} (one value per node), got shape {got}")
    bad = np.flatnonzero(~np.isfinite(arr).reshape(n, -1).all(axis=1))
    if bad.size:
        raise ValueError(f"{name} is not finite at nodes {bad[:10].tolist()}")
    return arr


def validate_flow_arguments(mesh, zeta, eta_s, eta_b, eta_cb, method, friction, external_flow,
                            reference_neighbour, fixed_shape=False, geometry=None):
    """Check the arguments of :func:`solve_flow`; returns the normalised values or raises ValueError."""
    from cortex.mesh import Mesh

    if not isinstance(mesh, Mesh):
        raise ValueError(f"mesh must be a cortex.Mesh, got {type(mesh).__name__}")
    if not isinstance(fixed_shape, (bool, np.bool_)):
        raise ValueError(f"fixed_shape must be True or False, got {fixed_shape!r}")
    if geometry is not None:
        if not isinstance(geometry, Geometry):
            raise ValueError(f"geometry must be a cortex.fit.Geometry, got {type(geometry).__name__}")
        if geometry.mesh is not mesh:
            raise ValueError("geometry was computed for a different mesh (pass geometry=Geometry(mesh))")
    zeta = _check_nodal("zeta", zeta, mesh.n_nodes)
    eta_s = checks.positive("eta_s", eta_s)
    eta_b = checks.positive("eta_b", eta_b)
    eta_cb = checks.nonnegative("eta_cb", eta_cb)
    friction = checks.nonnegative("friction", friction)
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if external_flow is not None:
        if friction == 0:
            raise ValueError("external_flow needs friction > 0 to act on the cortex, got friction=0")
        external_flow = _check_nodal("external_flow", external_flow, mesh.n_nodes, 3)
    checks.integer("reference_neighbour", reference_neighbour)
    return zeta, eta_s, eta_b, eta_cb, friction, external_flow


def solve_flow(
    mesh,
    zeta,
    eta_s: float = 1.0,
    eta_b: float = 1.0,
    eta_cb: float = 0.0,
    fixed_shape: bool = False,
    method: str = "collocation",
    friction: float = 0.0,
    external_flow=None,
    reference_neighbour: int = 0,
    geometry: Geometry | None = None,
) -> Flow:
    """Solve the force balance of the active viscous shell for the nodal velocities.

    Parameters
    ----------
    mesh : cortex.Mesh, closed and outward oriented; lengths in R.
    zeta : (N,) active tension at the nodes [η_s/t_a].
    eta_s, eta_b : shear and bulk viscosity (> 0) [η_s]; eta_cb ≥ 0 bending viscosity [η_s R²].
    fixed_shape : impose v^n ≡ 0 and solve the tangential problem only.
    method : "collocation" (square solve) or "least-squares" (minimisation ansatz).
    friction : γ ≥ 0 [η_s/R²]; with γ > 0 the rigid-mode constraints are dropped.
    external_flow : (N,3) outer-fluid velocity for the friction force −γ(v − u_ext).
    reference_neighbour : which 1-ring neighbour fixes each local frame (result independent).
    geometry : a precomputed :class:`cortex.fit.Geometry` of this mesh (reused between solves);
        its own reference neighbour, fit degree and stencil are used.
    """
    zeta, eta_s, eta_b, eta_cb, friction, external_flow = validate_flow_arguments(
        mesh, zeta, eta_s, eta_b, eta_cb, method, friction, external_flow, reference_neighbour,
        fixed_shape, geometry,
    )
    timings = {}
    t0 = time.perf_counter()
    geo = geometry if geometry is not None else Geometry(mesh, int(reference_neighbour))
    timings["geometry"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    system = assemble(geo, zeta, eta_s, eta_b, eta_cb, bool(fixed_shape), friction, external_flow)
    timings["assembly"] = time.perf_counter() - t0
    return solve_assembled(geo, system, zeta, method, timings)


def solve_assembled(geo: Geometry, system, zeta, method: str = "collocation", timings: dict | None = None,
                    reuse: dict | None = None) -> Flow:
    """Solve an assembled :class:`cortex.assembly.LinearSystem` of ``geo`` and return the :class:`Flow`.

    The lower half of :func:`solve_flow`, for callers that build (and possibly modify) the
    system themselves, as a time integrator does; no argument checks.  ``reuse``: see
    :func:`cortex.solve.solve_system` (a dict carried across the steps of a trajectory).
    """
    timings = dict(timings or {})
    t0 = time.perf_counter()
    x, p, info = solve_system(system, method, reuse=reuse)
    timings["solve"] = time.perf_counter() - t0

    n, d = system.n_nodes, system.dofs_per_node
    fixed_shape = d == 2
    coeffs = x[: n * d].reshape(n, d)
    velocity = np.einsum("nd,ndi->ni", coeffs, velocity_bases(geo, fixed_shape))
    moment = x[n * d :] if system.has_moment else np.zeros(n)
    multipliers = dict(zip(system.multiplier_names, p.tolist()))
    if "pressure" in multipliers:
        pressure = multipliers["pressure"]
    else:
        force = internal_force(geo, system.coefficients, velocity, moment, zeta)
        normal_force = np.einsum("ni,ni->n", force, geo.normal)
        pressure = float(-np.average(normal_force, weights=geo.mesh.node_areas))
    info.update(system.info)
    return Flow(velocity, float(pressure), info["residual"], timings, moment, multipliers, geo, info)


def internal_force(geo, coefficients, velocity, moment, zeta) -> np.ndarray:
    """div_s T (N,3) of given nodal fields: velocity (N,3), moment (N,), zeta (N,).

    ``coefficients``: :func:`cortex.forces.force_coefficients` of ``geo`` (viscosities included).
    """
    vn = np.einsum("ni,ni->n", velocity, geo.normal)
    vt = velocity - vn[:, None] * geo.normal
    d = geo.derivatives
    return force_density(coefficients, d(vt), d(vn), d(moment), d(zeta))
