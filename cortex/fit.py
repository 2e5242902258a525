"""Local parabolic fits: geometry and derivative operators at every node (seed S1).

At each node ν a local frame (ξ̂, η̂, n̂₀) is built: n̂₀ an approximate outward normal, ξ̂ the
direction to a *reference neighbour* projected onto the tangent plane, η̂ = n̂₀ × ξ̂.  A nodal
field f is fitted over the node's stencil (its 1-ring, or its 2-ring where the 1-ring has
fewer than 5 nodes) by the quadratic

    f(ξ, η) − f_ν = A ξ + B η + ½ C ξ² + ½ D η² + E ξ η          (S1.3, S1.4)

in the least-squares sense (S1.5–S1.8).  The coefficients are fixed linear combinations of the
nodal values (S1.9–S1.14); we store them as *derivative weights*

    ∂_k f (ν) = Σ_a w[ν, k, a] f_{stencil[ν, a]},      k = value, ξ, η, ξξ, ηη, ξη

where a = 0 is the node itself.  Applied to the height of the neighbours above the tangent
plane they give the local shape; applied to any other nodal field (velocity components,
curvature tensor, bending moment…) they give its derivatives in the same chart.

The quadratic basis is invariant under rotations of (ξ, η), so every geometric result and
every Cartesian quantity built from it is independent of the reference neighbour (seed S3).
After a first fit the frame is re-aligned with the fitted normal and the fit repeated, which
makes the chart nearly orthonormal at the node (A, B ≈ 0).

Fits of degree 3 and 4 (2-ring stencils, ``solver.fit_degree``) fall back node by node to the
quadratic (:data:`FALLBACK_DEGREE`) where the stencil does not determine the
higher-degree coefficients well (:data:`FALLBACK_CONDITION`; a stretched 2-ring stencil of a
deep furrow lying on too few rows of nodes); :attr:`LocalFit.degrees` says which degree each
node uses, :attr:`LocalFit.fallbacks` how many fell back.

All arrays are vectorised over nodes: shapes are (N, …).  Lengths in the mesh's units.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from math import factorial

import numpy as np
import scipy.sparse as sp

from cortex import fit_kernels

#: Index of each derivative in the last axes of the weight arrays.
VALUE, D_XI, D_ETA, D_XIXI, D_ETAETA, D_XIETA = range(6)
N_DERIV = 6
MIN_STENCIL = 5  # the quadratic has 5 coefficients


def n_coefficients(degree: int) -> int:
    """Number of fitted coefficients of a bivariate polynomial of ``degree`` without constant."""
    return (degree + 1) * (degree + 2) // 2 - 1


def monomial_exponents(degree: int) -> list[tuple[int, int]]:
    """Exponents (i, j) of ξ^i η^j / (i! j!), 1 ≤ i+j ≤ degree; the first five are ξ, η, ξ², η², ξη."""
    first = [(1, 0), (0, 1), (2, 0), (0, 2), (1, 1)]
    rest = [(t - j, j) for t in range(3, degree + 1) for j in range(t + 1)]
    return first + rest


def select_stencils(mesh, rings: int = 1, min_size: int = MIN_STENCIL) -> tuple[np.ndarray, np.ndarray]:
    """Fit stencil of every node: its ``rings``-ring (1 or 2), widened to the 2-ring where the
    1-ring has fewer than ``min_size`` nodes.

    Returns ``(stencil, mask)`` with ``stencil`` (N, K+1) int: column 0 the node itself, then
    its neighbours (padding entries repeat the node itself and have ``mask`` False).
    """
    ring1, mask1 = mesh.padded_rings(order=1)
    small = mesh.valence < min_size if rings == 1 else np.ones(mesh.n_nodes, dtype=bool)
    if np.any(small):
        ring2, mask2 = mesh.padded_rings(order=2)
        width = max(ring1.shape[1], ring2.shape[1])
        ring = np.full((mesh.n_nodes, width), -1, dtype=np.int64)
        mask = np.zeros((mesh.n_nodes, width), dtype=bool)
        ring[:, : ring1.shape[1]] = ring1
        mask[:, : ring1.shape[1]] = mask1
        ring[small, :] = -1
        mask[small, :] = False
        ring[small, : ring2.shape[1]] = ring2[small]
        mask[small, : ring2.shape[1]] = mask2[small]
    else:
        ring, mask = ring1, mask1
    nodes = np.arange(mesh.n_nodes)
    ring = np.where(mask, ring, nodes[:, None])
    stencil = np.concatenate([nodes[:, None], ring], axis=1)
    mask = np.concatenate([np.ones((mesh.n_nodes, 1), dtype=bool), mask], axis=1)
    return stencil, mask


def reference_directions(mesh, reference_neighbour: int) -> np.ndarray:
    """Vector from each node to its reference neighbour, (N, 3).

    The reference neighbour is entry ``reference_neighbour % valence`` of the node's ordered
    1-ring, so every integer is a valid choice at every node.
    """
    pick = mesh.ring_ptr[:-1] + np.mod(reference_neighbour, mesh.valence)
    return mesh.points[mesh.ring_idx[pick]] - mesh.points


def local_frames(normals: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Orthonormal frames (N, 3, 3): rows ξ̂ (reference direction in the tangent plane), η̂, n̂."""
    n = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    xi = reference - np.einsum("ni,ni->n", reference, n)[:, None] * n
    xi /= np.linalg.norm(xi, axis=1, keepdims=True)
    eta = np.cross(n, xi)
    return np.stack([xi, eta, n], axis=1)


#: Fits of degree > 2 fall back to a lower degree (:data:`FALLBACK_DEGREE`) at the nodes where
#: the equilibrated condition number of the normal matrix (the ``condition`` of :func:`fit_weights`)
#: exceeds this (or the matrix is singular).  Measured, quartic 2-ring: healthy meshes 5.8e2 (2562
#: icosphere), 5.4e2 (642), 1.7e3 (300-node irregular sphere); the stretched furrow stencils of the
#: 2562-node furrow (ζ̂ = 9, bdf2, Δt = 1/66, isotropic regularisation) grow smoothly to 1.0e5 by
#: t = 2.2, while the stencils that fail are singular, ≥ 1e16 (the valence-4 nodes that edge flips
#: make on the equator, 13–15 nodes for 14 coefficients; cubic there ≤ 6e2).  The threshold sits
#: in that gap.  Later in the flipped run (t = 2.6–3.1) the gap narrows: a few stencils lie at
#: 1e5–1e6 and the flagged ones at 2e6–3e9.  Lower thresholds measured worse: 3e4 (falling back to
#: the cubic) made 16–120 stretched furrow nodes cubic and ended the isotropic run at t = 1.61
#: instead of 2.24 (invalid shape); 1e5 ended the flipped run at t = 3.02, R_f = 0.314 instead of
#: t = 3.20, R_f = 0.291 (grid mode; single runs).
FALLBACK_CONDITION = 1.0e6
#: The degree a flagged node falls back to (with 3, a quartic falls back to the cubic and, where
#: that is flagged too, to the quadratic).  Measured on the same furrow with edge flips
#: (``mesh.regularisation.flips``): falling back to the cubic at the flipped valence-4 nodes, the
#: run went unstable (grid mode) at t = 2.11, R_f = 0.411; straight to the quadratic at t = 3.20,
#: R_f = 0.291.
FALLBACK_DEGREE = 2
#: A normal matrix whose smallest equilibrated eigenvalue is below this fraction of its largest is
#: singular: the stencil does not determine the coefficients (an error at degree 2).
SINGULAR = 1e-12


def fit_weights(local: np.ndarray, mask: np.ndarray, scale: np.ndarray, degree: int = 2, check: bool = True,
                nodes: np.ndarray | None = None):
    """Least-squares polynomial-fit weights from local in-plane coordinates.

    Parameters
    ----------
    local : (N, K+1, 2) in-plane coordinates (ξ, η) of the stencil nodes (column 0: the node, 0).
    mask : (N, K+1) bool, valid stencil entries (column 0 is excluded from the fit itself).
    scale : (N,) a length of the stencil size, used to keep the normal matrix well scaled.
    degree : polynomial degree (2: the seed's quadratic; 3, 4 need 2-ring stencils).  Where a
        degree-3 or 4 normal matrix is singular or its condition exceeds
        :data:`FALLBACK_CONDITION` (a stretched stencil on too few rows of nodes), the node's
        weights are those of the fit of degree :data:`FALLBACK_DEGREE` on the same stencil.
    nodes : (N,) the node numbers of the rows, for the error message (default 0..N−1).

    Returns
    -------
    weights : (N, 6, K+1) derivative weights (see module docstring).
    condition : (N,) condition number of the normal matrix α of S1.7 with unit diagonal, of the fit
        each node uses (None with ``check=False`` at degree 2: the eigenvalues are then skipped
        unless the solve fails, a fit whose weights are only an intermediate).
    degrees : (N,) int, the degree of each node's fit (below ``degree`` where it fell back).
    """
    n = local.shape[0]
    nodes = np.arange(n) if nodes is None else nodes
    fast = fit_kernels.fit_weights(local, mask, scale, degree, check, nodes)
    if fast is not None:  # the compiled loop over nodes (numba), the same formulas
        return fast
    degrees = np.full(n, degree, dtype=np.int64)
    basis, basis_t, alpha = _normal_matrices(local, mask, scale, degree)
    condition = None
    if check or degree > 2:  # the condition numbers: the fallback, a clear error for a singular fit
        condition, singular = _equilibrated_condition(alpha)
        if degree > 2:
            split = _fallback_rows(condition)
            if split is not None:
                high, low = split
                weights = np.empty((n, N_DERIV, local.shape[1]))
                weights[high] = _solve_weights(basis[high], basis_t[high], alpha[high], scale[high], check, nodes[high])
                weights[low], condition[low], degrees[low] = fit_weights(local[low], mask[low], scale[low],
                                                                         _lower(degree), True, nodes[low])
                return weights, condition, degrees
        elif np.any(singular):
            _raise_singular(degree, nodes[singular], basis.shape[-1])
    return _solve_weights(basis, basis_t, alpha, scale, check, nodes), condition, degrees


def _fallback_rows(condition):
    """(rows kept, rows that fall back) of a fit of degree > 2 from its condition numbers
    (:data:`FALLBACK_CONDITION`; NaN falls back too), or None when no row falls back."""
    low = ~(condition <= FALLBACK_CONDITION)
    return (np.flatnonzero(~low), np.flatnonzero(low)) if np.any(low) else None


def _lower(degree: int) -> int:
    """The degree a flagged fit of ``degree`` (> 2) falls back to."""
    return min(FALLBACK_DEGREE, degree - 1)


def _normal_matrices(local, mask, scale, degree):
    """Basis Φ (N, K+1, n_coeff) of the scaled monomials at the stencil nodes (rows of the node
    itself and of padding entries zeroed), Φᵀ and α = ΦᵀΦ (S1.4, S1.7)."""
    basis = _monomials(local[..., 0] / scale[:, None], local[..., 1] / scale[:, None], degree)
    fit_mask = mask.copy()
    fit_mask[:, 0] = False
    basis = basis * fit_mask[..., None]
    basis_t = np.swapaxes(basis, 1, 2)
    return basis, basis_t, np.matmul(basis_t, basis)


def _equilibrated_condition(alpha):
    """Condition number (N,) of each α scaled to unit diagonal, and the singular ones (N,) bool.

    Equilibrated: the monomials' own scales (u⁴/24 against 1) are no part of how well the stencil
    determines the fit, and the number is the same for every degree's basis scaling (quartic
    2-ring on the 2562 icosphere: 3.5e5 raw, 5.8e2 equilibrated)."""
    d = np.sqrt(np.maximum(np.einsum("nii->ni", alpha), np.finfo(float).tiny))
    eig = np.linalg.eigvalsh(alpha / (d[:, :, None] * d[:, None, :]))
    with np.errstate(over="ignore"):  # a singular α: inf
        condition = eig[:, -1] / np.maximum(eig[:, 0], np.finfo(float).tiny)
    return condition, eig[:, 0] <= SINGULAR * eig[:, -1]


def _raise_singular(degree, bad, n_coeff):
    raise ValueError(
        f"degree-{degree} fit is singular at nodes {bad[:10].tolist()}: their stencils do not "
        f"determine the {n_coeff} coefficients (degenerate or too small neighbourhood)"
    )


def _solve_weights(basis, basis_t, alpha, scale, check, nodes):
    """The derivative weights (N, 6, K+1) of the fits with normal matrices α (S1.8, S1.14)."""
    inv5 = _inverse_rows(alpha, 5)  # (N, 5, n_coeff): the first five rows of α⁻¹
    coeff = None
    if inv5 is not None:
        coeff = np.matmul(inv5, basis_t)  # (N, 5, K+1): β·Φᵀ, S1.8
    if coeff is None or not np.all(np.isfinite(coeff)):  # (nearly) singular: LAPACK decides
        if not check:
            _, singular = _equilibrated_condition(alpha)
            if np.any(singular):  # check=False is a degree-2 fit (higher degrees have checked already)
                _raise_singular(2, nodes[singular], basis.shape[-1])
        coeff = np.linalg.solve(alpha, basis_t)[:, :5]
    # f_ν enters through (f_a − f_ν): its weight is minus the sum of the others (S1.14).
    coeff[:, :, 0] = -coeff[:, :, 1:].sum(axis=2)
    inv = 1.0 / scale[:, None]
    coeff[:, 0:2] *= inv[..., None]
    coeff[:, 2:5] *= (inv * inv)[..., None]
    value = np.zeros_like(coeff[:, :1])
    value[:, 0, 0] = 1.0
    return np.concatenate([value, coeff], axis=1)


def _monomials(u: np.ndarray, w: np.ndarray, degree: int) -> np.ndarray:
    """ξ^i η^j / (i! j!) for the exponents of :func:`monomial_exponents`, stacked on a new last
    axis (powers by repeated products: several times cheaper than ``u**i``)."""
    up, wp = [np.ones_like(u), u], [np.ones_like(w), w]
    for _ in range(2, degree + 1):
        up.append(up[-1] * u)
        wp.append(wp[-1] * w)
    return np.stack([up[i] * wp[j] * (1.0 / (factorial(i) * factorial(j))) for i, j in monomial_exponents(degree)],
                    axis=-1)


def _inverse_rows(a: np.ndarray, rows: int) -> np.ndarray | None:
    """The first ``rows`` rows of the inverses of a stack of symmetric matrices a (N, m, m),
    (N, rows, m) — α⁻¹ solved against ``rows`` unit vectors instead of against all K+1 stencil
    columns of Φᵀ (the quartic 2-ring fit: 5 right-hand sides instead of ~37, 3.5× cheaper).
    None where LAPACK finds a singular matrix (the caller then checks the fits).

    >>> rng = np.random.default_rng(0)
    >>> b = rng.normal(size=(4, 9, 5)); a = np.swapaxes(b, 1, 2) @ b
    >>> bool(np.allclose(_inverse_rows(a, 2), np.linalg.inv(a)[:, :2], rtol=1e-12, atol=1e-12))
    True
    """
    m = a.shape[1]
    unit = np.broadcast_to(np.eye(m)[:, :rows], (a.shape[0], m, rows))
    try:
        return np.swapaxes(np.linalg.solve(a, unit), 1, 2)  # (α⁻¹)ᵀ = α⁻¹: its columns are its rows
    except np.linalg.LinAlgError:
        return None


@dataclass(frozen=True)
class LocalFit:
    """One parabolic fit per node in a given frame (see :func:`fit_surface`)."""

    stencil: np.ndarray  # (N, K+1) node indices, column 0 = the node
    mask: np.ndarray  # (N, K+1) valid entries
    frame: np.ndarray  # (N, 3, 3) rows ξ̂, η̂, n̂₀
    weights: np.ndarray  # (N, 6, K+1) derivative weights
    condition: np.ndarray  # (N,) condition number of α of the fit each node uses
    shape: np.ndarray  # (N, 6) height h and its fitted derivatives (h, A, B, C, D, E)
    rings: int = 1  # the stencil's rings (1: 1-ring, widened where the valence is small; 2: 2-ring)
    degree: int = 2  # the requested degree
    degrees: np.ndarray | None = None  # (N,) the degree of each node's fit (lower where it fell back)

    @property
    def fallbacks(self) -> int:
        """Number of nodes whose fit fell back to a lower degree (:data:`FALLBACK_CONDITION`)."""
        return 0 if self.degrees is None else int(np.count_nonzero(self.degrees < self.degree))


def _fit_in_frame(points, stencil, mask, frame, scale, degree, check=True, rings=1) -> LocalFit:
    offsets = points[stencil] - points[:, None, :]  # (N, K+1, 3)
    local = np.matmul(offsets, np.swapaxes(frame, 1, 2))  # (N, K+1, 3): ξ, η, h
    weights, condition, degrees = fit_weights(local[..., :2], mask, scale, degree, check)
    shape = np.einsum("nka,na->nk", weights, local[..., 2] * mask)
    return LocalFit(stencil, mask, frame, weights, condition, shape, rings, degree, degrees)


def fit_surface(mesh, reference_neighbour: int = 0, realign: bool = True, degree: int = 2, rings: int = 1) -> LocalFit:
    """Fit the surface at every node; optionally re-align the frame with the fitted normal and refit.

    ``degree`` 2 with ``rings`` 1 is the seed's method (1-ring quadratic, 2-ring where the
    valence is below 5); higher degrees need ``rings=2``.
    """
    if isinstance(reference_neighbour, bool) or not isinstance(reference_neighbour, (int, np.integer)):
        raise ValueError(f"reference_neighbour must be an integer, got {reference_neighbour!r}")
    if degree not in (2, 3, 4):
        raise ValueError(f"degree must be 2, 3 or 4, got {degree!r}")
    if rings not in (1, 2):
        raise ValueError(f"rings must be 1 or 2, got {rings!r}")
    if degree > 2 and rings == 1:
        raise ValueError(f"a degree-{degree} fit needs rings=2 ({n_coefficients(degree)} coefficients), got rings=1")
    cache = getattr(mesh, "topology_cache", None)
    key = ("fit_stencil", rings)
    if cache is not None and key in cache:
        stencil, mask = cache[key]
    else:
        stencil, mask = select_stencils(mesh, rings)
        if cache is not None:
            cache[key] = (stencil, mask)
    reference = reference_directions(mesh, int(reference_neighbour))
    fast = fit_kernels.fit_surface(mesh.points, stencil, mask, mesh.vertex_normals, reference, degree, realign)
    if fast is not None:  # the compiled loop over nodes (numba): the same two passes node by node
        frame, weights, condition, degrees, shape = fast
        return LocalFit(stencil, mask, frame, weights, condition, shape, rings, degree, degrees)
    dist = np.linalg.norm(mesh.points[stencil] - mesh.points[:, None, :], axis=2)
    scale = np.where(mask, dist, 0.0).max(axis=1)
    first_frame = local_frames(mesh.vertex_normals, reference)
    if not realign:
        return _fit_in_frame(mesh.points, stencil, mask, first_frame, scale, degree, check=True, rings=rings)
    # the first pass only orients the frame of the second (its conditioning is checked there), and
    # only its fitted slope (A, B) is used: one solve of α against Φᵀh per node instead of the weights
    slope = _fitted_slope(mesh.points, stencil, mask, first_frame, scale, degree)
    if slope is None:  # singular or non-finite: the full, checked fit names the nodes
        slope = _fit_in_frame(mesh.points, stencil, mask, first_frame, scale, degree, check=True).shape
    normal = chart_normals(first_frame, slope)
    return _fit_in_frame(mesh.points, stencil, mask, local_frames(normal, reference), scale, degree, rings=rings)


def _fitted_slope(points, stencil, mask, frame, scale, degree) -> np.ndarray | None:
    """The fitted first derivatives (A, B) of the height over the frame's tangent plane, in the
    slots D_XI, D_ETA of an (N, 6) shape array (the others 0) — what :func:`chart_normals` needs
    of a first pass; the same least-squares fit as :func:`fit_weights` (with its fallback to a
    lower degree), solved for the one right-hand side Φᵀh.  None where LAPACK finds α singular
    or the result is not finite."""
    offsets = points[stencil] - points[:, None, :]
    local = np.matmul(offsets, np.swapaxes(frame, 1, 2))  # (N, K+1, 3): ξ, η, h
    return _slope_from_local(local, mask, scale, degree)


def _slope_from_local(local, mask, scale, degree) -> np.ndarray | None:
    """The first pass's slope with the fallback of :func:`fit_weights` decided in the first pass's
    own frame.  (Its eigenvalues cost 20 ms of the quartic 2562-node geometry, 63 → 83 ms median.
    Measured without them — the fallback decided in the second pass only, both passes repeated at
    the lower degree for the flagged nodes — the 2562-node flipped furrow ended at t = 2.27,
    R_f = 0.393 instead of t = 3.20, R_f = 0.291: nodes whose frame an ill-determined quartic
    first pass had oriented kept their quartic fit just below the threshold, condition 9.4e5.)"""
    fast = fit_kernels.slopes(local, mask, scale, degree)
    if fast is not None:  # the compiled loop over nodes (numba), the same formulas
        return fast
    basis, basis_t, alpha = _normal_matrices(local, mask, scale, degree)
    split = _fallback_rows(_equilibrated_condition(alpha)[0]) if degree > 2 else None
    if split is not None:
        high, low = split
        shape = np.zeros((local.shape[0], N_DERIV))
        for rows, part in ((high, _slope_solve(basis[high], basis_t[high], alpha[high], local[high], mask[high],
                                               scale[high])),
                           (low, _slope_from_local(local[low], mask[low], scale[low], _lower(degree)))):
            if part is None:
                return None
            shape[rows] = part
        return shape
    return _slope_solve(basis, basis_t, alpha, local, mask, scale)


def _slope_solve(basis, basis_t, alpha, local, mask, scale) -> np.ndarray | None:
    try:
        coeff = np.linalg.solve(alpha, np.matmul(basis_t, (local[..., 2] * mask)[..., None]))
    except np.linalg.LinAlgError:
        return None
    shape = np.zeros((local.shape[0], N_DERIV))
    shape[:, D_XI : D_ETA + 1] = coeff[:, 0:2, 0] / scale[:, None]
    return shape if np.all(np.isfinite(shape)) else None


def chart_normals(frame: np.ndarray, shape: np.ndarray) -> np.ndarray:
    """Unit normal (N, 3) of the fitted graph h(ξ, η) at the node: (e₁ × e₂)/|e₁ × e₂|."""
    e1 = frame[:, 0] + shape[:, D_XI, None] * frame[:, 2]
    e2 = frame[:, 1] + shape[:, D_ETA, None] * frame[:, 2]
    n = np.cross(e1, e2)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def _inverse_2x2(a: np.ndarray) -> np.ndarray:
    """Inverses of a stack of 2×2 matrices (N, 2, 2) in closed form (LAPACK's per-matrix call
    costs more than the arithmetic).

    >>> a = np.array([[[2.0, 1.0], [1.0, 3.0]]])
    >>> bool(np.allclose(_inverse_2x2(a), np.linalg.inv(a)))
    True
    """
    det = a[:, 0, 0] * a[:, 1, 1] - a[:, 0, 1] * a[:, 1, 0]
    out = np.empty_like(a)
    out[:, 0, 0] = a[:, 1, 1]
    out[:, 1, 1] = a[:, 0, 0]
    out[:, 0, 1] = -a[:, 0, 1]
    out[:, 1, 0] = -a[:, 1, 0]
    return out / det[:, None, None]


def check_not_folded(mesh) -> None:
    """Refuse a mesh with folded faces: a face whose normal points against the normals of its
    nodes (a local fold or self-overlap, which no local fit can represent)."""
    folded = fit_kernels.folded_faces(mesh)  # the compiled loop over faces (numba), the same test
    if folded is None:
        node_normals = mesh.vertex_normals[mesh.faces].sum(axis=1)  # (F, 3)
        folded = np.flatnonzero(np.einsum("fi,fi->f", node_normals, mesh.face_normals) <= 0)
    if folded.size:
        raise ValueError(
            f"mesh is folded at faces {folded[:10].tolist()} ({folded.size} in all): their normals "
            "point against the normals of their nodes"
        )


def _chart_geometry(frame, shape):
    """Geometry's chart quantities from a fit's frames (N, 3, 3) and shapes (N, 6): tangents,
    second, normal, metric, inv_metric, curvature, mean_curvature, dual_tangents,
    curvature_tensor (see :class:`Geometry`)."""
    n0 = frame[:, 2]
    tangents = frame[:, :2] + shape[:, [D_XI, D_ETA], None] * n0[:, None, :]
    h2 = np.stack(
        [
            np.stack([shape[:, D_XIXI], shape[:, D_XIETA]], axis=1),
            np.stack([shape[:, D_XIETA], shape[:, D_ETAETA]], axis=1),
        ],
        axis=1,
    )  # (N, 2, 2)
    second = h2[..., None] * n0[:, None, None, :]
    normal = chart_normals(frame, shape)
    # batched matmuls (several times faster than einsum on these 2×3 blocks)
    n = frame.shape[0]
    metric = np.matmul(tangents, np.swapaxes(tangents, 1, 2))
    inv_metric = _inverse_2x2(metric)
    curvature = -np.matmul(second.reshape(n, 4, 3), normal[:, :, None]).reshape(n, 2, 2)
    mean_curvature = np.matmul(inv_metric.reshape(n, 1, 4), curvature.reshape(n, 4, 1))[:, 0, 0]
    dual = np.matmul(inv_metric, tangents)  # e^α
    tensor = np.matmul(np.swapaxes(dual, 1, 2), np.matmul(curvature, dual))  # Σ C_ab e^a_i e^b_j
    return tangents, second, normal, metric, inv_metric, curvature, mean_curvature, dual, tensor


class Geometry:
    """Differential geometry of the surface at every node, from the local fits.

    Chart quantities refer to each node's own (ξ, η) parametrisation; Greek indices run over
    (ξ, η) and are the axes of length 2.  Cartesian vectors have a last axis of length 3.

    Attributes (all (N, …) arrays): ``tangents`` e_α (N,2,3); ``second`` ∂_α∂_β X (N,2,2,3);
    ``normal`` n (N,3, outward); ``metric`` g_αβ and ``inv_metric`` g^αβ (N,2,2);
    ``curvature`` C_αβ = −n·∂_α∂_β X (N,2,2); ``mean_curvature`` H = g^αβ C_αβ (N,)
    (2/R on a sphere); ``curvature_tensor`` the Cartesian tensor C_αβ e^α⊗e^β (N,3,3).
    """

    def __init__(self, mesh, reference_neighbour: int = 0, degree: int = 2, rings: int = 1):
        self.mesh = mesh
        check_not_folded(mesh)
        self.fit = fit_surface(mesh, reference_neighbour, degree=degree, rings=rings)
        frame, shape = self.fit.frame, self.fit.shape
        parts = fit_kernels.chart_geometry(frame, shape)  # the compiled loop over nodes (numba)
        if parts is None:
            parts = _chart_geometry(frame, shape)
        (self.tangents, self.second, self.normal, self.metric, self.inv_metric, self.curvature, self.mean_curvature,
         self.dual_tangents, self.curvature_tensor) = parts

    # ---- derivative operators -------------------------------------------------------------
    @property
    def n_nodes(self) -> int:
        return self.mesh.n_nodes

    def derivatives(self, field: np.ndarray, first: int = 0, stop: int = N_DERIV) -> np.ndarray:
        """Fitted value and derivatives of a nodal field at every node.

        ``field`` (N, …) → (N, 6, …): [value, ∂_ξ, ∂_η, ∂_ξξ, ∂_ηη, ∂_ξη] in each node's chart;
        only the entries ``first:stop`` of that axis with those arguments (e.g. ``D_XI, D_ETA + 1``
        for the gradient: a third of the work).
        """
        field = np.asarray(field, dtype=float)
        gathered = field[self.fit.stencil]  # (N, K+1, …)
        n, width = gathered.shape[:2]
        weights = self.fit.weights[:, first:stop]
        flat = np.matmul(weights, gathered.reshape(n, width, -1))  # (N, stop - first, prod(…))
        return flat.reshape((n, weights.shape[1]) + gathered.shape[2:])

    @cached_property
    def operators(self) -> list[sp.csr_matrix]:
        """The six derivative operators as sparse (N, N) matrices (value, ξ, η, ξξ, ηη, ξη)."""
        n, width = self.fit.stencil.shape
        rows = np.repeat(np.arange(n), width)
        cols = self.fit.stencil.ravel()
        return [
            sp.csr_matrix((self.fit.weights[:, k].ravel(), (rows, cols)), shape=(n, n))
            for k in range(N_DERIV)
        ]

    # ---- chart calculus used by the force balance ----------------------------------------
    @cached_property
    def _compiled_chart(self):
        """(∂g, ∂g⁻¹, ∂C, C^αβ, ∂C^αβ) from the compiled kernel (:func:`cortex.fit_kernels.chart_derivatives`),
        or None (numba not there): the properties below then compute each with numpy."""
        if not fit_kernels.used(self.n_nodes):
            return None
        dcart = self.derivatives(self.curvature_tensor, D_XI, D_ETA + 1)  # the stencil's part (N, 2, 3, 3)
        return fit_kernels.chart_derivatives(self.tangents, self.second, self.inv_metric, self.curvature,
                                             self.curvature_tensor, dcart)

    @cached_property
    def metric_derivative(self) -> np.ndarray:
        """∂_γ g_αβ, (N, γ, α, β) = ∂_αγX·e_β + e_α·∂_βγX."""
        if self._compiled_chart is not None:
            return self._compiled_chart[0]
        a = np.swapaxes(np.matmul(self.second, np.swapaxes(self.tangents, 1, 2)[:, None]), 1, 2)  # (N, γ, α, β)
        return a + np.swapaxes(a, 2, 3)

    @cached_property
    def inv_metric_derivative(self) -> np.ndarray:
        """∂_γ g^αβ, (N, γ, α, β) = −g^αμ ∂_γ g_μν g^νβ."""
        if self._compiled_chart is not None:
            return self._compiled_chart[1]
        gi = self.inv_metric
        return -np.matmul(np.matmul(gi[:, None], self.metric_derivative), gi[:, None])

    @cached_property
    def christoffel(self) -> np.ndarray:
        """Γ^γ_αβ, (N, γ, α, β) = g^γμ e_μ·∂_α∂_β X."""
        fast = fit_kernels.christoffel(self.dual_tangents, self.second)  # the compiled loop (numba)
        if fast is not None:
            return fast
        n = self.n_nodes
        return np.matmul(self.dual_tangents, self.second.reshape(n, 4, 3).transpose(0, 2, 1)).reshape(n, 2, 2, 2)

    @cached_property
    def log_area_gradient(self) -> np.ndarray:
        """Γ^β_βα = ∂_α ln √g, (N, α)."""
        return self.christoffel[:, 0, 0] + self.christoffel[:, 1, 1]

    @cached_property
    def normal_derivative(self) -> np.ndarray:
        """∂_γ n = C_γδ e^δ, (N, γ, 3) (Weingarten)."""
        return np.matmul(self.curvature, self.dual_tangents)

    @cached_property
    def curvature_derivative(self) -> np.ndarray:
        """∂_γ C_δε (N, γ, δ, ε), with the Cartesian curvature tensor's gradient from the stencil."""
        if self._compiled_chart is not None:
            return self._compiled_chart[2]
        dcart = self.derivatives(self.curvature_tensor, D_XI, D_ETA + 1)  # (N, 2, 3, 3)
        cc, e, x2 = self.curvature_tensor, self.tangents, self.second
        et = np.swapaxes(e, 1, 2)[:, None]  # (N, 1, 3, ε)
        t1 = np.swapaxes(np.matmul(np.matmul(x2, cc[:, None]), et), 1, 2)  # Σ ∂_δγX_i C_ij e_εj → (N, γ, δ, ε)
        t2 = np.matmul(np.matmul(e[:, None], dcart), et)  # Σ e_δi ∂_γC_ij e_εj
        return t1 + t2 + np.swapaxes(t1, 2, 3)

    @cached_property
    def raised_curvature(self) -> tuple[np.ndarray, np.ndarray]:
        """C^αβ (N,2,2) and its chart derivative ∂_γ C^αβ (N,γ,2,2)."""
        if self._compiled_chart is not None:
            return self._compiled_chart[3], self._compiled_chart[4]
        gi, dgi, c, dc = self.inv_metric, self.inv_metric_derivative, self.curvature, self.curvature_derivative
        c_gi = np.matmul(c, gi)
        cup = np.matmul(gi, c_gi)
        half = np.matmul(dgi, c_gi[:, None])  # ∂g^αμ C_μν g^νβ; its transpose is the third term
        dcup = half + np.swapaxes(half, 2, 3) + np.matmul(np.matmul(gi[:, None], dc), gi[:, None])
        return cup, dcup

    @cached_property
    def mean_curvature_gradient(self) -> np.ndarray:
        """Cartesian surface gradient ∇_s H = g^αβ ∂_β H e_α, (N, 3)."""
        fast = fit_kernels.mean_curvature_gradient(self.fit.weights, self.fit.stencil, self.mean_curvature,
                                                   self.inv_metric, self.tangents)
        if fast is not None:
            return fast
        dh = self.derivatives(self.mean_curvature, D_XI, D_ETA + 1)
        return np.matmul(np.matmul(dh[:, None], self.inv_metric), self.tangents)[:, 0]  # g^αβ symmetric

    @cached_property
    def tangent_projectors(self) -> np.ndarray:
        """P = I − n⊗n at every node, (N, 3, 3)."""
        return self._tangent_frames[0]

    @cached_property
    def _tangent_frames(self) -> tuple[np.ndarray, np.ndarray]:
        """(tangent_projectors, tangent_basis), computed together."""
        fast = fit_kernels.tangent_frames(self.normal, self.tangents)  # the compiled loop (numba)
        if fast is not None:
            return fast
        n = self.normal
        t1 = self.tangents[:, 0] / np.linalg.norm(self.tangents[:, 0], axis=1, keepdims=True)
        return np.eye(3)[None] - n[:, :, None] * n[:, None, :], np.stack([t1, np.cross(n, t1)], axis=1)

    @cached_property
    def tangent_basis(self) -> np.ndarray:
        """Orthonormal tangent basis (N, 2, 3): τ₁ ∥ e₁, τ₂ = n × τ₁."""
        return self._tangent_frames[1]
