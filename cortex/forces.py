"""Tensions and the local force balance at every node, as linear coefficients (MODEL.md §2).

At each node ν the fitted nodal fields give, in the node's chart, their value and derivatives
(six entries k: value, ∂_ξ, ∂_η, ∂_ξξ, ∂_ηη, ∂_ξη; see :mod:`cortex.fit`).  The force density
of the tensions is linear in those derivatives of

* v_t, the Cartesian *tangential* velocity (each node's own normal removed),
* v^n, the normal velocity,
* M, the isotropic bending moment (M = η_cb DH/Dt),
* ζ, the active tension,

and this module computes the coefficients of that linear map from the local geometry alone.
The equations behind them:

    u_μν  = sym(e_μ·∂_ν v_t) + C_μν v^n                         (strain rate, v_t and v^n split)
    t^αβ  = L^αβμν u_μν + ζ g^αβ + M C^αβ,  L^αβμν = η_s(g^αμg^βν + g^ανg^βμ) + (η_b−η_s) g^αβg^μν
    t_n^α = g^αβ ∂_β M
    f     = Σ_γ (∂_γ T^γ + Γ^δ_δγ T^γ),   T^γ = t^γβ e_β + t_n^γ n          (= div_s T)
          = [(∂_γL^γβμν + Γ_γ L^γβμν) e_β + L^αβμν ∂_β∂_αX] u_μν + L^γβμν e_β ∂_γ u_μν + (ζ, M terms)
    ∂_γ u_μν = sym(∂_μ∂_γX·∂_ν v_t + e_μ·∂_γ∂_ν v_t) + ∂_γC_μν v^n + C_μν ∂_γ v^n

with the chart's tangents e_α, second derivatives ∂_α∂_βX, metric and Christoffel symbols from
the fit, and ∂_γ C_μν from the stencil applied to the Cartesian curvature tensor.  The material
rate of the mean curvature is DH/Dt = −Δ_s v^n − C_αβC^αβ v^n + v_t·∇_s H.

``tests/reference_forces.py`` evaluates the same force balance as plain tensor calculus; the
tests check that both agree.  Units: velocities R/t_a, tensions η_s/t_a, forces η_s/(R t_a).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cortex.fit import N_DERIV


def _hessian_to_slots(c2: np.ndarray) -> np.ndarray:
    """Coefficients on the symmetric Hessian f_αβ (…, 2, 2, *rest) → on the slots ξξ, ηη, ξη (…, 3, *rest)."""
    return np.stack([c2[:, :, 0, 0], c2[:, :, 1, 1], c2[:, :, 0, 1] + c2[:, :, 1, 0]], axis=2)


def _slots(value=None, gradient=None, hessian=None, shape=None) -> np.ndarray:
    """Assemble (N, i, 6, …) coefficients from value (N,i,…), gradient (N,i,2,…), Hessian (N,i,2,2,…) parts."""
    out = np.zeros(shape)
    if value is not None:
        out[:, :, 0] = value
    if gradient is not None:
        out[:, :, 1:3] = gradient
    if hessian is not None:
        out[:, :, 3:6] = _hessian_to_slots(hessian)
    return out


@dataclass(frozen=True)
class ForceCoefficients:
    """f_i(ν) = Σ_kl vt[ν,i,k,l] ∂_k v_t,l + Σ_k (vn ∂_k v^n + moment ∂_k M + zeta ∂_k ζ)[ν,i,k]."""

    vt: np.ndarray  # (N, 3, 6, 3)
    vn: np.ndarray  # (N, 3, 6)
    moment: np.ndarray  # (N, 3, 6)
    zeta: np.ndarray  # (N, 3, 6)


def elasticity_tensor(gi: np.ndarray, dgi: np.ndarray, eta_s: float, eta_b: float):
    """L^αβμν (N,2,2,2,2) and its chart derivative ∂_γ L^αβμν (N,γ,2,2,2,2) from g^αβ and ∂_γ g^αβ.

    Outer products by broadcasting; the shear part's second term is the first with μ ↔ ν
    swapped, and the bulk part (λ = η_b − η_s) is skipped when λ = 0 (adding it would add zeros).
    """
    lam = eta_b - eta_s
    am_bv = gi[:, :, None, :, None] * gi[:, None, :, None, :]  # g^αμ g^βν
    lt = eta_s * (am_bv + np.swapaxes(am_bv, 3, 4))
    # ∂_γ(g^αμ g^βν) = ∂_γg^αμ g^βν + g^αμ ∂_γg^βν, then the same with μ ↔ ν
    d_am_bv = dgi[:, :, :, None, :, None] * gi[:, None, None, :, None, :] + gi[:, None, :, None, :, None] * dgi[:, :, None, :, None, :]
    dl = eta_s * (d_am_bv + np.swapaxes(d_am_bv, 4, 5))
    if lam != 0.0:
        lt += lam * (gi[:, :, :, None, None] * gi[:, None, None, :, :])
        dl += lam * (dgi[:, :, :, :, None, None] * gi[:, None, None, None, :, :]
                     + gi[:, None, :, :, None, None] * dgi[:, :, None, None, :, :])
    return lt, dl


def isotropic_tension_coefficients(geo, tensor, dtensor):
    """Force of an isotropic-like tension s·A^αβ (A = g^αβ for ζ, C^αβ for M) per value and gradient of s.

    Returns (value (N,3), gradient (N,2,3)):  f = [(∂_γA^γβ + Γ_γA^γβ) e_β + A^αβ ∂_α∂_βX] s + A^γβ e_β ∂_γ s.
    """
    # batched matmuls throughout (4-6× faster than einsum for these 2×2 and 2×3 blocks)
    e, lg = geo.tangents, geo.log_area_gradient
    n = e.shape[0]
    flux = dtensor[:, 0, 0] + dtensor[:, 1, 1] + np.matmul(lg[:, None], tensor)[:, 0]
    value = np.matmul(flux[:, None], e)[:, 0] + np.matmul(tensor.reshape(n, 1, 4), _second_transposed(geo))[:, 0]
    gradient = np.matmul(tensor, e)
    return value, gradient


def _second_transposed(geo) -> np.ndarray:
    """∂_b∂_a X as (N, (a, b), 3): x2t[n, 2a + b] = ∂_b∂_a X (a matmul operand)."""
    x2 = geo.second
    return np.ascontiguousarray(np.swapaxes(x2, 1, 2)).reshape(x2.shape[0], 4, 3)


def force_coefficients(geo, eta_s: float, eta_b: float) -> ForceCoefficients:
    """Coefficients of the tension force density at every node (see module docstring); the
    compiled kernel of :mod:`cortex.force_kernels` when numba is there, else :func:`_force_coefficients`."""
    from cortex import force_kernels

    compiled = force_kernels.force_coefficients(geo, eta_s, eta_b)
    if compiled is not None:
        return ForceCoefficients(*compiled)
    return _force_coefficients(geo, eta_s, eta_b)


def _force_coefficients(geo, eta_s: float, eta_b: float) -> ForceCoefficients:
    """The numpy evaluation of :func:`force_coefficients` (batched products of the small blocks)."""
    n = geo.n_nodes
    e, x2, n_vec = geo.tangents, geo.second, geo.normal
    gi, dgi, lg = geo.inv_metric, geo.inv_metric_derivative, geo.log_area_gradient
    c, dc = geo.curvature, geo.curvature_derivative

    # Viscous part: f = Q1^{μν} u_μν + Q2^{γμν} ∂_γ u_μν.
    lt, dl = elasticity_tensor(gi, dgi, eta_s, eta_b)
    flux = dl[:, 0, 0] + dl[:, 1, 1] + np.matmul(lg[:, None], lt.reshape(n, 2, 8)).reshape(n, 2, 2, 2)
    et = np.swapaxes(e, 1, 2)  # (N, 3, 2)
    q1 = (np.matmul(et, flux.reshape(n, 2, 4))
          + np.matmul(np.swapaxes(_second_transposed(geo), 1, 2), lt.reshape(n, 4, 4))).reshape(n, 3, 2, 2)
    q2 = np.swapaxes(np.matmul(et[:, None], lt.reshape(n, 2, 2, 4)), 1, 2).reshape(n, 3, 2, 2, 2)
    # Σ_gm q2[n,i,g,m,v] ∂_m∂_g X_l and Σ_m q2[n,i,g,m,v] e_m,l as batched matmuls (faster than einsum)
    q2_gm = np.swapaxes(q2.reshape(n, 3, 4, 2), 2, 3)  # (N, i, v, (g,m))
    x2_gm = np.swapaxes(x2, 1, 2).reshape(n, 1, 4, 3)  # (N, 1, (g,m), l)
    vt_grad = np.matmul(np.swapaxes(q1, 2, 3), e[:, None]) + np.matmul(q2_gm, x2_gm)
    vt_hess = np.matmul(np.swapaxes(q2, 3, 4), e[:, None, None])
    vt = _slots(gradient=vt_grad, hessian=vt_hess, shape=(n, 3, N_DERIV, 3))
    vn_value = (np.matmul(q1.reshape(n, 3, 4), c.reshape(n, 4, 1)) + np.matmul(q2.reshape(n, 3, 8), dc.reshape(n, 8, 1)))[..., 0]
    vn_grad = np.matmul(q2.reshape(n, 3, 2, 4), c.reshape(n, 1, 4, 1))[..., 0]
    vn = _slots(value=vn_value, gradient=vn_grad, shape=(n, 3, N_DERIV))

    # Active tension ζ g^αβ.
    z_value, z_grad = isotropic_tension_coefficients(geo, gi, dgi)
    zeta = _slots(value=z_value, gradient=np.swapaxes(z_grad, 1, 2), shape=(n, 3, N_DERIV))

    # Bending moment: tension M C^αβ plus the normal tension t_n^α = g^αβ ∂_β M.
    cup, dcup = geo.raised_curvature
    m_value, m_grad = isotropic_tension_coefficients(geo, cup, dcup)
    normal_flux = dgi[:, 0, 0] + dgi[:, 1, 1] + np.matmul(lg[:, None], gi)[:, 0]  # ∂_α g^αγ + Γ_α g^αγ
    m_grad = m_grad + normal_flux[:, :, None] * n_vec[:, None, :]
    m_grad = m_grad + np.matmul(np.swapaxes(gi, 1, 2), geo.normal_derivative)
    m_hess = gi[:, :, :, None] * n_vec[:, None, None, :]  # (N, α, β, 3)
    moment = _slots(
        value=m_value,
        gradient=np.swapaxes(m_grad, 1, 2),
        hessian=np.moveaxis(m_hess, 3, 1),
        shape=(n, 3, N_DERIV),
    )
    return ForceCoefficients(vt, vn, moment, zeta)


def curvature_rate_coefficients(geo):
    """DH/Dt = qt·v_t(ν) + Σ_k qn[k] ∂_k v^n:  qt (N,3) = ∇_s H,  qn (N,6) from −Δ_s − C:C."""
    n = geo.n_nodes
    gi, c = geo.inv_metric, geo.curvature
    cup, _ = geo.raised_curvature
    value = -np.matmul(cup.reshape(n, 1, 4), c.reshape(n, 4, 1))[:, 0, 0]
    gradient = np.matmul(geo.christoffel.reshape(n, 2, 4), gi.reshape(n, 4, 1))[..., 0]
    qn = _slots(value=value[:, None], gradient=gradient[:, None], hessian=-gi[:, None], shape=(n, 1, N_DERIV))
    return geo.mean_curvature_gradient, qn[:, 0]


def dilatation_coefficients(geo):
    """Dilatation rate u_γ^γ = g^μν u_μν = e^ν·∂_ν v_t + H v^n as linear coefficients.

    Returns ``vt`` (N, 6, 3) on the fitted derivatives of the Cartesian v_t (gradient slots: the
    dual tangents e^ν) and ``vn`` (N, 6) on those of v^n (value slot: H).  Units 1/t_a for v in R/t_a.
    Used by the mixed bulk formulation (:func:`cortex.assembly.bulk_tension_blocks`).
    """
    n = geo.n_nodes
    vt = np.zeros((n, N_DERIV, 3))
    vt[:, 1:3] = geo.dual_tangents
    vn = np.zeros((n, N_DERIV))
    vn[:, 0] = geo.mean_curvature
    return vt, vn


def force_density(coeffs: ForceCoefficients, dvt, dvn, dm, dz) -> np.ndarray:
    """Evaluate the force density (N,3) from fitted derivatives: dvt (N,6,3), dvn, dm, dz (N,6)."""
    return (
        np.einsum("nikl,nkl->ni", coeffs.vt, dvt)
        + np.einsum("nik,nk->ni", coeffs.vn, dvn)
        + np.einsum("nik,nk->ni", coeffs.moment, dm)
        + np.einsum("nik,nk->ni", coeffs.zeta, dz)
    )
