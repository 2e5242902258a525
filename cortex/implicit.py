"""Linearisation of the normal force in the shape: the operator of the linearly implicit steps.

Why (MODEL.md §4, "Time stepping")
----------------------------------
The explicit rule X ← X + Δt v^n n is stable only for Δt ∝ h²: a normal displacement w of
wave number k changes the normal force by ≈ T^ab k² w (T the total tension), while the shell
resists a normal motion only weakly (η_s C², no k² — the viscous stress is in-plane), so the
grid-scale shape modes relax at a rate ∝ T k²/η.  A linearly implicit step takes the force at
the moved shape X + θΔt v^n n, linearised in the unknown v^n: the system gains the operator
derived here, with the same 1-ring sparsity as the force balance.

Derivation (continuum, then discretised with the same fits as :mod:`cortex.forces`)
-----------------------------------------------------------------------------------
Displace the surface along its normal, δX = w n, holding fixed the nodal Cartesian velocity v,
the nodal active tension ζ and the bending moment M (w = θΔt v^n in a step).  With
C_ab = e_a·∂_b n = −n·∂_a∂_b X, outward n, Γ^c_ab the Christoffel symbols:

    δe_a    = ∂_a w n + w C_a^c e_c                 δn     = −g^ab ∂_b w e_a
    δg_ab   = 2 w C_ab,   δg^ab = −2 w C^ab         δC_ab  = −∇_a∇_b w + C_ac C^c_b w
    (check: δH = δ(g^ab C_ab) = −Δ_s w − C_ab C^ab w, the DH/Dt of MODEL §2)

The strain rate of the full velocity, u_cd = sym(e_c·∂_d v) (= sym(e_c·∂_d v_t) + C_cd v^n,
which is how it is fitted), changes only through the tangents, δu_cd = sym(δe_c·∂_d v):

    δu_cd = sym( ∂_c w N_d + w C_c^e G_ed ),   G_ed = e_e·∂_d v = e_e·∂_d v_t + C_ed v^n,
                                                N_d  = n·∂_d v  = ∂_d v^n + n·∂_d v_t

(the second derivatives of w that the fitted δC_cd v^n brings cancel against the change of
the split v_t = v − (n·v) n; δu has first derivatives of w only).  The tension
t^ab = L^abcd u_cd + ζ g^ab + M C^ab, L^abcd = η_s(g^ac g^bd + g^ad g^bc) + (η_b − η_s) g^ab g^cd,
changes by

    δt^ab = δL^abcd u_cd + L^abcd δu_cd − 2 w ζ C^ab      (δL: each g^.. → −2wC^..; M C^ab: below)

The force balance is F = f + P n + G = 0 with f = div_s T the tension force, P n the pressure
and G the rigid-mode multiplier fields.  Its normal part n·F, at fixed P, G:

    n·δF = δf^n + f^b ∂_b w            (f^b e_b: the tangential tension force;  n·δn = 0)
    δf^n = −δC_ab t^ab − C_ab δt^ab    (f^n = −C_ab t^ab + ∇_a t_n^a)

so, per derivative of w (the Hessian taken covariantly, ∇_a∇_b w = ∂_a∂_b w − Γ^c_ab ∂_c w):

    n·δF =  t^ab ∂_a∂_b w
          + [ −Γ^c_ab t^ab − C_ab L^abcd N_d + f^c ] ∂_c w
          + [ −t^ab C_ac C^c_b + 2ζ C_ab C^ab − C_ab (δL^abcd/w) u_cd − C_ab L^abcd C_c^e G_ed ] w

For the active tension alone (t^ab = ζ g^ab, v = 0) this is ζ(Δ_s + C:C) w, the change of
−ζH; the issue's sketch T^ab(∇_a∇_b + C_ac C^c_b) w has the right stiff (Hessian) term
but not the O(w) terms of the viscous stress.  Only the Hessian term t^ab ∂_a∂_b w is stiff
(∝ k²); it is what stabilises, and it needs the *total* tension: on the furrow the viscous
stress is comparable to ζ, and with ζ g^ab alone the low-ζ caps, where the viscous
compression makes t^ab indefinite-ish, keep a grid-scale instability at the valence-5 nodes
(the issue's measurement (a)).  The other terms are O(1) for a smooth w; they make the
operator the exact normal Jacobian, checked against a finite difference of the assembled
force in ``tests/test_implicit.py``.

Left out, and why:

* the tangential components of δF (the tangential tension force ∇_a δt^ab ~ η k² |∇v| w, the
  rotation of the pressure force P δn, which cancels f^n δn at equilibrium).  They carry no
  stiffness: a tangential force is resisted by η k² itself.  The first-order step does not
  need them; the second-order step (``bdf2`` below) is built so that its order does not
  depend on the Jacobian being exact (it is linearised about a second-order predictor).
* the change of the bending terms (δ of ∇_a t_n^a = Δ_s M and of M C^ab, of M's definition
  η_cb DH/Dt): relative size η_cb/(η_s R²) ≈ 1e-6 by default.

The term f^c ∂_c w is the (≈ 0 at equilibrium, G ≈ 0) tangential tension force times the
tilt of the tangent plane; kept because it is free.

Grid-scale modes.  The discrete strain fits v_t and v^n split with each node's own normal;
the cancellation above (fitted δC_cd v^n against the change of the nodal split) holds for
fields the fit resolves.  For a grid-scale w the nodal normals turn by the fitted gradient of
w at each node, and fitting that again is a 2-ring composite that damps the grid modes, so the
discrete Jacobian keeps ≈ v^n C_ab L^abcd ∂_c∂_d w (measured on the 642-node furrow at t = 0,
random w: this operator differs from the finite difference by 66 % (correlation 0.75), with the
extra term by 14 %; smooth w: 6.8 % against 35 %).  Adding that term nevertheless made the
bdf2 step *less* stable (642-node furrow: blow-up at Δt = 0.1, while without it the step
stays bounded at Δt = 0.25, 90× the explicit limit), so it is left out: the operator is the
continuum linearisation, exact for resolved fields, with 1-ring sparsity (the exact discrete
Jacobian would have 2-ring stencils and a denser factorisation).

Discretisation: every chart quantity (g^ab, C_ab, Γ, L) is the fitted one of
:class:`cortex.fit.Geometry`; ∂_c w and ∂_a∂_b w are the fit weights applied to w = n·v at
the stencil nodes; the previous flow's fields (v_t, v^n) are fitted the same way.  The operator
is one (N, S, 3, 3) block per node: row n_ν, columns n_μ of the stencil nodes μ.

Units: t^ab in η_s/t_a; the operator maps a displacement [R] to a force density [η_s/(R² t_a)]
(multiplied by θΔt it maps a velocity to a force density).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from cortex.fit import D_ETA, D_XI, N_DERIV
from cortex.forces import _slots, elasticity_tensor


def _velocity_fields(geo, velocity):
    """v^n (N,), v_t (N,3) and the chart gradients G_ed = e_e·∂_d v (N,2,2), N_d = n·∂_d v (N,2)."""
    velocity = np.asarray(velocity, dtype=float)
    vn = np.einsum("ni,ni->n", velocity, geo.normal)
    vt = velocity - vn[:, None] * geo.normal
    dvt = geo.derivatives(vt)[:, D_XI : D_ETA + 1]  # (N, d, 3)
    dvn = geo.derivatives(vn)[:, D_XI : D_ETA + 1]  # (N, d)
    g = np.einsum("nei,ndi->ned", geo.tangents, dvt) + geo.curvature * vn[:, None, None]
    nd = dvn + np.einsum("ni,ndi->nd", geo.normal, dvt)
    return vn, vt, g, nd


def tension(geo, velocity, zeta, moment=None, eta_s: float = 1.0, eta_b: float = 1.0) -> np.ndarray:
    """Total tension t^ab = L^abcd u_cd + ζ g^ab + M C^ab (N, 2, 2) [η_s/t_a] in each node's chart.

    ``velocity`` (N,3) Cartesian nodal velocity, ``zeta`` (N,) active tension, ``moment`` (N,)
    bending moment (None: 0).  The strain rate is u_cd = sym(e_c·∂_d v_t) + C_cd v^n (fitted as
    in :mod:`cortex.forces`).  Cartesian tensor: ``np.einsum("nab,nai,nbj->nij", t, e, e)``.

    >>> import numpy as np, cortex
    >>> m = cortex.icosphere(162)
    >>> geo = cortex.Geometry(m)
    >>> t = tension(geo, np.zeros((162, 3)), np.full(162, 2.0))
    >>> bool(np.allclose(t, 2.0 * geo.inv_metric))
    True
    """
    t, _ = _tension_parts(geo, velocity, zeta, moment, eta_s, eta_b)
    return t


def _tension_parts(geo, velocity, zeta, moment, eta_s, eta_b):
    zeta = np.asarray(zeta, dtype=float)
    gi = geo.inv_metric
    lt, _ = elasticity_tensor(gi, geo.inv_metric_derivative, eta_s, eta_b)
    vn, vt, g, nd = _velocity_fields(geo, velocity)
    u = 0.5 * (g + np.swapaxes(g, 1, 2))
    t = np.einsum("nabcd,ncd->nab", lt, u) + zeta[:, None, None] * gi
    if moment is not None:
        cup, _ = geo.raised_curvature
        t = t + np.asarray(moment, dtype=float)[:, None, None] * cup
    return t, (lt, u, g, nd)


def normal_force_coefficients(geo, velocity, zeta, moment=None, eta_s=1.0, eta_b=1.0, tangential_force=None):
    """Coefficients c (N, 6) of the normal-force change n·δF = Σ_k c[ν,k] ∂_k w(ν) under δX = w n.

    k runs over (value, ∂_ξ, ∂_η, ∂_ξξ, ∂_ηη, ∂_ξη) of the node's chart (module docstring).
    ``velocity``, ``zeta``, ``moment``: the flow whose tension is held (the lagged tension);
    ``tangential_force`` (N,3): the tension force f of that flow (None: not included, it is
    ≈ 0 at equilibrium without rigid-mode multipliers).
    """
    zeta = np.asarray(zeta, dtype=float)
    gi, c, chris = geo.inv_metric, geo.curvature, geo.christoffel
    t, (lt, u, g, nd) = _tension_parts(geo, velocity, zeta, moment, eta_s, eta_b)
    cup, _ = geo.raised_curvature
    c_mixed = np.einsum("nac,ncb->nab", c, gi)  # C_a^b
    # δL^abcd per unit w: every g^.. in turn replaced by −2C^..
    dgi = -2.0 * cup
    lam = eta_b - eta_s
    dl = eta_s * (
        np.einsum("nac,nbd->nabcd", dgi, gi) + np.einsum("nac,nbd->nabcd", gi, dgi)
        + np.einsum("nad,nbc->nabcd", dgi, gi) + np.einsum("nad,nbc->nabcd", gi, dgi)
    ) + lam * (np.einsum("nab,ncd->nabcd", dgi, gi) + np.einsum("nab,ncd->nabcd", gi, dgi))
    c_lt = np.einsum("nab,nabcd->ncd", c, lt)  # C_ab L^abcd
    cc = np.einsum("nac,ncb->nab", c, c_mixed)  # C_ac C^c_b
    value = (
        -np.einsum("nab,nab->n", t, cc)
        + 2.0 * zeta * np.einsum("nab,nab->n", c, cup)
        - np.einsum("nab,nabcd,ncd->n", c, dl, u)
        - np.einsum("ncd,nce,ned->n", c_lt, c_mixed, g)
    )
    grad = -np.einsum("ncab,nab->nc", chris, t) - np.einsum("ncd,nd->nc", c_lt, nd)
    if tangential_force is not None:
        grad = grad + np.einsum("nci,ni->nc", geo.dual_tangents, np.asarray(tangential_force, dtype=float))
    out = _slots(value=value[:, None], gradient=grad[:, None], hessian=t[:, None], shape=(geo.n_nodes, 1, N_DERIV))
    return out[:, 0]


def normal_force_change(geo, coefficients, w) -> np.ndarray:
    """n·δF (N,) of a nodal normal displacement ``w`` (N,) from :func:`normal_force_coefficients`."""
    return np.einsum("nk,nk->n", coefficients, geo.derivatives(w))


def shape_operator(geo, coefficients, n_unknowns: int | None = None) -> sp.csc_matrix:
    """Sparse matrix of the Cartesian force change on the Cartesian velocity unknowns.

    Row 3ν+i, column 3μ+j: n_ν,i Σ_k c[ν,k] W[ν,k,a(μ)] n_μ,j (W the fit weights, μ the
    stencil nodes of ν): applied to a nodal velocity v it gives n_ν (n·δF)(ν) for w = n·v.
    ``n_unknowns``: size of the (square) system it is added to (default 3N; the bending-moment
    unknowns, numbered after the velocities, get empty rows and columns).
    """
    n = geo.n_nodes
    stencil, weights = geo.fit.stencil, geo.fit.weights
    size = 3 * n if n_unknowns is None else int(n_unknowns)
    if size < 3 * n:
        raise ValueError(f"n_unknowns must be at least 3N = {3 * n} (Cartesian velocity unknowns), got {size}")
    per_node = np.einsum("nk,nka->na", coefficients, weights)  # (N, S)
    normal_s = geo.normal[stencil]  # (N, S, 3)
    vals = geo.normal[:, None, :, None] * per_node[:, :, None, None] * normal_s[:, :, None, :]  # (N,S,3,3)
    rows = np.broadcast_to(np.arange(n)[:, None, None, None] * 3 + np.arange(3)[None, None, :, None], vals.shape)
    cols = np.broadcast_to(stencil[:, :, None, None] * 3 + np.arange(3)[None, None, None, :], vals.shape)
    return sp.csc_matrix((vals.ravel(), (rows.ravel(), cols.ravel())), shape=(size, size))


# ------------------------------------------------------------------------------ time steps
def lagged_coefficients(model, geo, zeta, previous) -> np.ndarray:
    """Normal-force coefficients with the tension of ``previous`` (a Flow: its velocity and
    bending moment, re-fitted on ``geo``; None: the active tension alone) — the lagged total
    tension of a linearly implicit step."""
    if previous is None:
        return normal_force_coefficients(geo, np.zeros((geo.n_nodes, 3)), zeta, None, model.eta_s, model.eta_b)
    moment = previous.moment if getattr(model, "eta_cb", 0.0) > 0 else None
    return normal_force_coefficients(geo, previous.velocity, zeta, moment, model.eta_s, model.eta_b)


def add_shape_term(system, geo, coefficients, factor: float, shift=None) -> None:
    """Add the force change of the displacement δX = (factor·v^n + shift) n to ``system`` in place.

    The matrix gains ``factor`` × :func:`shape_operator`; a known normal displacement ``shift``
    (N,) moves its force change n_ν (n·δF)(ν) to the right-hand side.  Velocity unknowns must be
    Cartesian (a deformable shell).
    """
    if system.dofs_per_node != 3:
        raise ValueError("a linearly implicit step needs a deformable shell (3 velocity unknowns per node), "
                         f"got dofs_per_node={system.dofs_per_node}")
    op = shape_operator(geo, coefficients, system.matrix.shape[0])
    system.matrix = (system.matrix + float(factor) * op).tocsc()
    if shift is not None:
        df = normal_force_change(geo, coefficients, shift)[:, None] * geo.normal
        system.rhs[: 3 * geo.n_nodes] -= df.ravel()


def polyhedron_volume(points, faces) -> float:
    """Enclosed volume Σ_f x_0·(x_1 × x_2)/6 of a closed outward-oriented triangle mesh [R³]."""
    p = np.asarray(points, dtype=float)[faces]
    return float(np.einsum("fi,fi->f", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


def volume_gradient(points, faces) -> np.ndarray:
    """∂V/∂X_ν (N, 3) of the polyhedral volume: Σ over the faces (ν, j, k) of ν of (x_j × x_k)/6.

    >>> from cortex.mesh import icosphere
    >>> m = icosphere(642)
    >>> g = volume_gradient(m.points, m.faces)
    >>> bool(np.allclose(np.einsum("ni,ni->n", g, m.vertex_normals), m.node_areas, rtol=5e-3))
    True
    """
    faces = np.asarray(faces)
    p = np.asarray(points, dtype=float)[faces]
    grad = np.zeros((len(points), 3))
    for k in range(3):
        np.add.at(grad, faces[:, k], np.cross(p[:, (k + 1) % 3], p[:, (k + 2) % 3]) / 6.0)
    return grad


def set_volume_constraint(system, normals, midpoint, faces, start_volume: float, target_volume: float,
                          step: float) -> None:
    """Make the volume row of ``system`` (multiplier ``pressure``) conserve the polyhedral volume
    of a normal move X ← X_s + step·v^n n (``normals`` n, (N,3)):

        Σ_ν (∂V/∂X_ν(M)·n_ν) v^n_ν = (V_target − V(X_s)) / step,

    with ∂V/∂X at the move's ``midpoint`` M (midpoint quadrature of the swept volume, exact to
    O(step³)).  Replaces ∮ v^n dS = 0, whose node-area weights differ from ∂V/∂X by O(h²)
    and ignore the area change along the move (the source of the O(Δt) volume drift).
    """
    if "pressure" not in system.multiplier_names:
        raise ValueError("the system has no volume constraint (multiplier 'pressure')")
    j = system.multiplier_names.index("pressure")
    n = np.asarray(normals, dtype=float)
    q = np.einsum("ni,ni->n", volume_gradient(midpoint, faces), n)
    row = np.zeros(system.constraints.shape[1])
    row[: 3 * len(n)] = (q[:, None] * n).ravel()
    system.constraints = np.array(system.constraints)
    system.constraints[j] = row
    rhs = np.array(system.constraint_values)
    rhs[j] = (float(target_volume) - float(start_volume)) / float(step)
    system.constraint_rhs = rhs
