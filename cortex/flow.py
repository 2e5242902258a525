"""The instantaneous flow of the active cortex on a given surface: ``cortex.solve_flow``.

Ties together the geometry (:mod:`cortex.fit`), the assembly (:mod:`cortex.assembly`) and the
constrained solve (:mod:`cortex.solve`), after checking every argument.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from cortex import checks
from cortex.assembly import BULK_FORMULATIONS, MIXED_BULK_RATIO, assemble, bulk_formulation, velocity_bases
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
    bulk_tension : (N,) σ = (η_b − η_s) u_γ^γ [η_s/t_a] with the mixed bulk formulation, else None.
    """

    velocity: np.ndarray
    pressure: float
    residual: float
    timings: dict
    moment: np.ndarray
    multipliers: dict
    geometry: Geometry = field(repr=False)
    info: dict = field(default_factory=dict)
    bulk_tension: np.ndarray | None = field(default=None, repr=False)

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
    bulk: str = "auto",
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
    bulk : discretisation of the bulk viscous tension, one of
        :data:`cortex.assembly.BULK_FORMULATIONS`: "auto" (default) is "direct" up to
        η_b/η_s = :data:`cortex.assembly.MIXED_BULK_RATIO` and "mixed" (the bulk tension as its
        own nodal unknown, free of the locking of "direct") above.  Outside the measured usable
        range (:func:`bulk_accuracy_warning`) a ``UserWarning`` names the limit and the measured
        E2.
    """
    zeta, eta_s, eta_b, eta_cb, friction, external_flow = validate_flow_arguments(
        mesh, zeta, eta_s, eta_b, eta_cb, method, friction, external_flow, reference_neighbour,
        fixed_shape, geometry,
    )
    if bulk not in BULK_FORMULATIONS:
        raise ValueError(f"bulk must be one of {BULK_FORMULATIONS}, got {bulk!r}")
    reason = bulk_accuracy_warning(eta_s, eta_b, bool(fixed_shape), bulk)
    if reason is not None:
        warnings.warn(reason, UserWarning, stacklevel=2)
    timings = {}
    t0 = time.perf_counter()
    geo = geometry if geometry is not None else Geometry(mesh, int(reference_neighbour))
    timings["geometry"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    system = assemble(geo, zeta, eta_s, eta_b, eta_cb, bool(fixed_shape), friction, external_flow, bulk)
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
    scalars = x[n * d :].reshape(-1, n)
    moment = scalars[0] if system.has_moment else np.zeros(n)
    bulk_tension = scalars[-1] if system.has_bulk_tension else None
    multipliers = dict(zip(system.multiplier_names, p.tolist()))
    if "pressure" in multipliers:
        pressure = multipliers["pressure"]
    else:
        # Mixed bulk: the coefficients are the shear part's and σ acts like ζ (isotropic tension).
        isotropic = zeta if bulk_tension is None else zeta + bulk_tension
        force = internal_force(geo, system.coefficients, velocity, moment, isotropic)
        normal_force = np.einsum("ni,ni->n", force, geo.normal)
        pressure = float(-np.average(normal_force, weights=geo.mesh.node_areas))
    info.update(system.info)
    return Flow(velocity, float(pressure), info["residual"], timings, moment, multipliers, geo, info,
                bulk_tension)


def internal_force(geo, coefficients, velocity, moment, zeta) -> np.ndarray:
    """div_s T (N,3) of given nodal fields: velocity (N,3), moment (N,), zeta (N,).

    ``coefficients``: :func:`cortex.forces.force_coefficients` of ``geo`` (viscosities included).
    """
    vn = np.einsum("ni,ni->n", velocity, geo.normal)
    vt = velocity - vn[:, None] * geo.normal
    d = geo.derivatives
    return force_density(coefficients, d(vt), d(vn), d(moment), d(zeta))


# --------------------------------------------------------------------------- usable η_b/η_s range

#: E2 of the sphere validation case (MODEL §3: ζ = 1 + the l = 2..4 mixture of seed 1, η_cb = 0,
#: collocation) measured outside the usable η_b/η_s range, per (mode, bulk formulation, mesh):
#: {η_b/η_s: E2}; meshes "icosphere" (2562 nodes) and "irregular" (irregular_sphere(2500, seed=0)).
#: Reproduce with ``cortex.validation.viscosity_ratio_map``.
MEASURED_E2 = {
    ("fixed", "mixed", "icosphere"): {100.0: 8.1e-3, 1000.0: 8.3e-3},
    ("fixed", "mixed", "irregular"): {100.0: 0.43, 1000.0: 0.69},
    ("deformable", "mixed", "icosphere"): {100.0: 1.34e-2, 300.0: 3.96e-2, 1000.0: 0.131},
    ("deformable", "mixed", "irregular"): {100.0: 1.87e-2, 1000.0: 0.185},
    ("fixed", "direct", "icosphere"): {0.01: 6.3e-3, 0.1: 5.9e-3, 10.0: 4.1e-3, 30.0: 7.3e-3, 100.0: 2.08e-2, 300.0: 0.132, 1000.0: 0.415},
    ("fixed", "direct", "irregular"): {0.01: 6.06e-2, 0.1: 1.01e-2, 5.0: 1.14e-2, 10.0: 1.98e-2, 20.0: 0.71, 30.0: 0.77, 100.0: 19.7},
}

#: Largest η_b/η_s of the usable range: E2 ≤ 1e-2 at about 2500 nodes on both the icosphere
#: and the irregular sphere, both modes, with "auto" (measured at 30: fixed 7.6e-3 / 9.6e-3,
#: deformable 4.3e-3 / 5.8e-3).  Above it the mixed formulation stays second order on the
#: fixed icosphere (8.3e-3 at 1e3) but not on irregular meshes (fixed 0.43 at 100), and the
#: deformable shell carries flows ∝ ζ̄/η_s driven by the uniform part of ζ on the fitted
#: mean curvature (which varies by O(h²) between nodes), whose size relative to the true flow
#: (∝ 1/η_b) grows like η_b/η_s.
USABLE_RATIO = 30.0

#: Smallest η_b/η_s of the usable range of a fixed shape (the deformable shell is unaffected:
#: E2 = 1.6e-3 at 0.01 on the irregular sphere).  Below it the irregular sphere loses accuracy
#: (fixed, 2500 nodes: 1.0e-2 at 0.1, 6.1e-2 at 0.01; 10000 nodes: 1.8e-2 at 0.01) while the
#: icosphere does not (6.3e-3 at 0.01, 2562 nodes).
USABLE_RATIO_MIN = 0.1


def bulk_accuracy_warning(eta_s: float, eta_b: float, fixed_shape: bool, bulk: str = "auto") -> str | None:
    """Why a solve at this η_b/η_s is outside the measured usable range, or None inside it.

    Usable: η_b/η_s ≤ :data:`USABLE_RATIO` (and ≥ :data:`USABLE_RATIO_MIN` for a fixed shape)
    with the mixed formulation ("auto" above
    :data:`cortex.assembly.MIXED_BULK_RATIO`); η_b/η_s ≤ MIXED_BULK_RATIO with "direct", which
    locks above it (see :data:`MEASURED_E2`).

    >>> bulk_accuracy_warning(1.0, 30.0, fixed_shape=False) is None
    True
    >>> bulk_accuracy_warning(1.0, 1e3, fixed_shape=True, bulk="direct").split(":")[0]
    'eta_b/eta_s = 1000 with the direct bulk formulation locks'
    """
    ratio = eta_b / eta_s
    used = bulk_formulation(eta_s, eta_b, bulk)
    mode = "fixed" if fixed_shape else "deformable"
    if used == "direct" and ratio > MIXED_BULK_RATIO:
        return (f"eta_b/eta_s = {ratio:g} with the direct bulk formulation locks: "
                f"{_measured('fixed', 'direct', ratio)} on the fixed validation sphere, and "
                "E2 = 4.5e-2 at eta_b/eta_s = 10 on the deformable one with eta_cb = 0.01 "
                f"(icosphere, 2562 nodes); usable up to eta_b/eta_s = {MIXED_BULK_RATIO:g} "
                "(use bulk='auto' or 'mixed')")
    if fixed_shape and ratio < USABLE_RATIO_MIN:
        return (f"eta_b/eta_s = {ratio:g} is below the usable range eta_b/eta_s >= {USABLE_RATIO_MIN:g} "
                f"of a fixed shape (E2 <= 1e-2 at ~2500 nodes): {_measured(mode, used, ratio)} on the "
                "fixed validation sphere")
    if ratio > USABLE_RATIO:
        return (f"eta_b/eta_s = {ratio:g} is above the usable range eta_b/eta_s <= {USABLE_RATIO:g} "
                f"(E2 <= 1e-2 at ~2500 nodes): {_measured(mode, used, ratio)} on the {mode} "
                "validation sphere")
    return None


def _measured(mode: str, bulk: str, ratio: float) -> str:
    """'measured E2 = … (icosphere) and … (irregular) at η_b/η_s = …' for the nearest measured ratio."""
    parts = []
    for mesh in ("icosphere", "irregular"):
        table = MEASURED_E2[(mode, bulk, mesh)]
        key = min(table, key=lambda r: abs(np.log(r / ratio)))
        parts.append(f"{table[key]:.2g} at eta_b/eta_s = {key:g} ({mesh}, ~2500 nodes)")
    return "measured E2 = " + " and ".join(parts)
