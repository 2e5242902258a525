"""Reference (test-only) implementation of the pointwise force balance, written as plain tensor calculus.

Everything here is pointwise: given, at each node, the fitted value and derivatives of the
nodal fields in the node's own chart (the output of :meth:`cortex.fit.Geometry.derivatives`,
six entries: value, ∂_ξ, ∂_η, ∂_ξξ, ∂_ηη, ∂_ξη), it evaluates

* the strain rate  u_αβ = sym(e_α·∂_β v_t) + C_αβ v^n  (tangential part v_t fitted, normal
  part treated through the curvature explicitly, as MODEL.md §2 requires);
* the tension  t^αβ = 2η_s(u^αβ − ½g^αβ u) + η_b u g^αβ + ζ g^αβ + M C^αβ  and the normal
  tension t_n^α = ∂^α M;
* the embedded force density  div_s T = Σ_α (∂_α T^α + Γ^β_βα T^α),  T^α = t^αβ e_β + t_n^α n,
  using the chart's first and second shape derivatives; the only derivatives of geometric
  fields (the curvature tensor) come from the stencil;
* the material rate of the mean curvature  DH/Dt = −Δ_s v^n − C:C v^n + v_t·∇_s H.

The functions are linear in the fields and broadcast over a batch axis: field arrays have
shape (N, P, 6, …) and geometry arrays are expanded to (N, 1, …).  The tests probe them with
random inputs and compare with the analytic coefficients of :mod:`cortex.forces` (which the
assembly uses).  Both take the chart geometry from :class:`cortex.fit.Geometry`, so this
checks the force algebra, not the fits; the fits are checked against exact sphere and
ellipsoid geometry in the tests.

Units: velocities in R/t_a, tensions in η_s/t_a, force densities in η_s/(R t_a).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_SECOND = np.array([[3, 5], [5, 4]])  # positions of ∂_ξξ, ∂_ξη / ∂_ξη, ∂_ηη


def split_derivatives(f: np.ndarray):
    """(N, P, 6, …) → value (N,P,…), gradient (N,P,2,…), Hessian (N,P,2,2,…) in chart coordinates."""
    return f[:, :, 0], f[:, :, 1:3], f[:, :, _SECOND]


@dataclass(frozen=True)
class ChartGeometry:
    """Geometry arrays of :class:`cortex.fit.Geometry` with a broadcast axis, (N, 1, …)."""

    e: np.ndarray  # e_α (N,1,2,3)
    x2: np.ndarray  # ∂_α∂_β X (N,1,2,2,3)
    n: np.ndarray  # (N,1,3)
    gi: np.ndarray  # g^αβ (N,1,2,2)
    dgi: np.ndarray  # ∂_γ g^αβ (N,1,γ,α,β)
    c: np.ndarray  # C_αβ (N,1,2,2)
    dc: np.ndarray  # ∂_γ C_δε (N,1,γ,δ,ε)
    cup: np.ndarray  # C^αβ (N,1,2,2)
    dcup: np.ndarray  # ∂_γ C^αβ (N,1,γ,α,β)
    dn: np.ndarray  # ∂_γ n (N,1,γ,3)
    christoffel: np.ndarray  # Γ^γ_αβ (N,1,γ,α,β)
    log_area_gradient: np.ndarray  # Γ^β_βα (N,1,α)
    grad_h: np.ndarray  # ∇_s H (N,1,3)

    @classmethod
    def from_geometry(cls, geo) -> "ChartGeometry":
        gi, dgi, c, dc = geo.inv_metric, geo.inv_metric_derivative, geo.curvature, geo.curvature_derivative
        cup = np.einsum("nam,nmv,nvb->nab", gi, c, gi)
        dcup = (
            np.einsum("ngam,nmv,nvb->ngab", dgi, c, gi)
            + np.einsum("nam,ngmv,nvb->ngab", gi, dc, gi)
            + np.einsum("nam,nmv,ngvb->ngab", gi, c, dgi)
        )
        arrays = dict(
            e=geo.tangents, x2=geo.second, n=geo.normal, gi=gi, dgi=dgi, c=c, dc=dc, cup=cup,
            dcup=dcup, dn=geo.normal_derivative, christoffel=geo.christoffel,
            log_area_gradient=geo.log_area_gradient, grad_h=geo.mean_curvature_gradient,
        )
        return cls(**{k: v[:, None] for k, v in arrays.items()})


def strain_rate(cg: ChartGeometry, vt: np.ndarray, vn: np.ndarray):
    """Strain rate u_αβ (N,P,2,2) and its chart derivative ∂_γ u_αβ (N,P,γ,α,β).

    ``vt`` (N,P,6,3): fitted Cartesian tangential velocity; ``vn`` (N,P,6): normal velocity.
    """
    _, vt1, vt2 = split_derivatives(vt)
    vn0, vn1, _ = split_derivatives(vn)
    grad = np.einsum("...di,...ei->...de", cg.e, vt1)  # e_δ·∂_ε v_t
    dgrad = np.einsum("...dgi,...ei->...gde", cg.x2, vt1) + np.einsum("...di,...gei->...gde", cg.e, vt2)
    u = 0.5 * (grad + np.swapaxes(grad, -1, -2)) + cg.c * vn0[..., None, None]
    du = (
        0.5 * (dgrad + np.swapaxes(dgrad, -1, -2))
        + cg.dc * vn0[..., None, None, None]
        + cg.c[:, :, None] * vn1[..., :, None, None]
    )
    return u, du


def tensions(cg: ChartGeometry, vt, vn, moment, zeta, eta_s: float, eta_b: float):
    """Tension t^αβ (N,P,2,2), its derivative ∂_γ t^αβ (N,P,γ,α,β), normal tension t_n^α
    (N,P,2) and its derivative ∂_γ t_n^α (N,P,γ,α).

    ``moment`` (N,P,6): bending moment M; ``zeta`` (N,P,6): active tension ζ.
    """
    u, du = strain_rate(cg, vt, vn)
    gi, dgi = cg.gi, cg.dgi
    u_up = np.einsum("...am,...mv,...vb->...ab", gi, u, gi)
    du_up = (
        np.einsum("...gam,...mv,...vb->...gab", dgi, u, gi)
        + np.einsum("...am,...gmv,...vb->...gab", gi, du, gi)
        + np.einsum("...am,...mv,...gvb->...gab", gi, u, dgi)
    )
    trace = np.einsum("...ab,...ab->...", gi, u)
    dtrace = np.einsum("...gab,...ab->...g", dgi, u) + np.einsum("...ab,...gab->...g", gi, du)
    z0, z1, _ = split_derivatives(zeta)
    m0, m1, m2 = split_derivatives(moment)
    lam = eta_b - eta_s
    t = 2 * eta_s * u_up + (lam * trace + z0)[..., None, None] * gi + m0[..., None, None] * cg.cup
    dt = (
        2 * eta_s * du_up
        + (lam * dtrace + z1)[..., None, None] * gi[:, :, None]
        + (lam * trace + z0)[..., None, None, None] * dgi
        + m1[..., None, None] * cg.cup[:, :, None]
        + m0[..., None, None, None] * cg.dcup
    )
    tn = np.einsum("...ab,...b->...a", gi, m1)
    dtn = np.einsum("...gab,...b->...ga", dgi, m1) + np.einsum("...ab,...gb->...ga", gi, m2)
    return t, dt, tn, dtn


def tension_divergence(cg: ChartGeometry, vt, vn, moment, zeta, eta_s: float, eta_b: float) -> np.ndarray:
    """Cartesian force density div_s T at every node, (N, P, 3) (without pressure and friction)."""
    t, dt, tn, dtn = tensions(cg, vt, vn, moment, zeta, eta_s, eta_b)
    div_tn = np.einsum("...aa->...", dtn) + np.einsum("...a,...a->...", cg.log_area_gradient, tn)
    t_flux = np.einsum("...aab->...b", dt) + np.einsum("...a,...ab->...b", cg.log_area_gradient, t)
    return (
        np.einsum("...b,...bi->...i", t_flux, cg.e)
        + np.einsum("...ab,...bai->...i", t, cg.x2)
        + div_tn[..., None] * cg.n
        + np.einsum("...a,...ai->...i", tn, cg.dn)
    )


def mean_curvature_rate(cg: ChartGeometry, vt, vn) -> np.ndarray:
    """DH/Dt = −Δ_s v^n − C_αβC^αβ v^n + v_t·∇_s H at every node, (N, P) (1/t_a for R = 1)."""
    vt0 = vt[:, :, 0]
    vn0, vn1, vn2 = split_derivatives(vn)
    laplace = np.einsum("...ab,...ab->...", cg.gi, vn2) - np.einsum(
        "...ab,...gab,...g->...", cg.gi, cg.christoffel, vn1
    )
    cc = np.einsum("...ab,...ab->...", cg.cup, cg.c)
    return -laplace - cc * vn0 + np.einsum("...i,...i->...", vt0, cg.grad_h)
