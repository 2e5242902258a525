"""Sparse assembly of the discrete force balance (MODEL.md §2, §4).

Unknowns, node-major:

* deformable shell: the Cartesian velocity v_ν (3 per node), then the bending moment M_ν
  (1 per node, only when η_cb > 0), then the bulk tension σ_ν (1 per node, only with
  ``bulk="mixed"`` and η_b ≠ η_s);
* fixed shape (v^n ≡ 0): the tangential velocity in each node's orthonormal tangent basis
  (2 per node), then M_ν when η_cb > 0, then σ_ν.

Rows: the force balance at each node (3 Cartesian components, or its 2 tangential components
for a fixed shape), then the definition M_ν − η_cb DH/Dt(ν) = 0, then σ_ν − (η_b − η_s) u_γ^γ(ν) = 0.
The bending moment is an unknown field of its own so that every row has a 1-ring stencil
(substituting it would give a 2-ring stencil and a much denser factorisation).

Bulk formulations (:data:`BULK_FORMULATIONS`).  The tension splits as
t^αβ = 2η_s u^αβ + σ g^αβ with σ = (η_b − η_s) u_γ^γ.  ``"direct"`` differentiates σ through the
fitted second derivatives of v_t (one stencil for the whole viscous tension).  ``"mixed"`` makes σ
a nodal unknown whose force is that of an isotropic tension — the same discrete operator as
the active tension ζ — so that the near-cancellation σ + ζ ≈ const of a large bulk viscosity
(η_b ≫ η_s forces u_γ^γ → 0 while σ stays O(ζ)) is kept by the discretisation.  With
``"direct"`` the two operators differ by O(h²)·ζ, which drives the divergence-free
(rotational) modes that only η_s resists: a relative error ∝ (η_b/η_s) h² on the fixed
sphere (locking; E2 = 0.42 at η_b/η_s = 1e3 and 2562 nodes; see
:func:`cortex.validation.viscosity_ratio_map`).

The force at node ν is linear in the fitted derivatives of the nodal fields v_t = Pv, v^n = n·v
and M at ν, with coefficients from :mod:`cortex.forces`; those derivatives are the fit weights
applied to the stencil values, so the per-node blocks are the coefficients contracted with the
fit weights and the node projectors, assembled into one sparse matrix in a vectorised step.

Constraints (multiplier columns ``G`` and constraint rows ``B``, both dense and few):
volume ∮v^n dS = 0 with the pressure P; translation ∮v dS = 0 with a uniform force λ;
rotation ∮(X−X_c)×v dS = 0 with the force field ω×(X−X_c).  The rigid-mode constraints are
dropped when friction γ > 0.  Integrals are node-area weighted sums.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from cortex.forces import (
    ForceCoefficients,
    curvature_rate_coefficients,
    dilatation_coefficients,
    force_coefficients,
)

#: A rotation counts as a rigid (Killing) motion of a fixed shape when its relative strain
#: energy is below KILLING_FACTOR·(h̄H/2)⁴.  Measured: true rigid rotations give ~(h̄H/2)^6
#: (5e-8 on the 162-node icosphere, 1e-6 on a 100-node irregular sphere), a rotation of a
#: spheroid of aspect 1+ε gives ≈ 0.7ε² (independent of the mesh).  So near-spheres within the
#: discretisation error count as spheres (a tiny spurious force), and no rigid mode is missed.
KILLING_FACTOR = 1e-3

#: How the bulk part of the viscous tension is discretised (see the module docstring);
#: "auto" picks "mixed" when η_b/η_s > MIXED_BULK_RATIO, else "direct".
BULK_FORMULATIONS = ("auto", "direct", "mixed")

#: Above this η_b/η_s "auto" uses the mixed bulk formulation (at and below it the direct one,
#: so the validated cases η_b/η_s ≤ 2 are unchanged).  The direct formulation locks: measured E2
#: direct / mixed, fixed shape — icosphere 2562: 10: 4.1e-3 / 6.1e-3, 30: 7.3e-3 / 7.6e-3,
#: 1e3: 0.42 / 8.3e-3; irregular sphere 2500: 5: 1.1e-2 / 6.0e-3, 20: 0.71 / 9.1e-3; deformable
#: icosphere 2562 with η_cb = 0.01: 3: 1.7e-2 / 9.4e-3, 10: 4.5e-2 / 1.05e-2.
MIXED_BULK_RATIO = 2.0


def bulk_formulation(eta_s: float, eta_b: float, bulk: str = "auto") -> str:
    """The bulk formulation actually used: "direct" or "mixed" (``bulk`` from BULK_FORMULATIONS).

    >>> bulk_formulation(1.0, 1e3), bulk_formulation(1.0, 2.0), bulk_formulation(1.0, 0.5, "mixed")
    ('mixed', 'direct', 'mixed')
    """
    if bulk not in BULK_FORMULATIONS:
        raise ValueError(f"bulk must be one of {BULK_FORMULATIONS}, got {bulk!r}")
    if bulk == "auto":
        return "mixed" if eta_b > MIXED_BULK_RATIO * eta_s else "direct"
    return bulk


@dataclass
class LinearSystem:
    """K x + G p = rhs,  B x = c  (square when the multipliers p match the constraints).

    ``constraint_rhs`` c: None means 0 (the model's constraints); a time integrator may set it
    (e.g. a volume rate that restores the initial volume).
    """

    matrix: sp.csc_matrix  # K, (n, n)
    multipliers: np.ndarray  # G, (n, m)
    constraints: np.ndarray  # B, (m, n)
    rhs: np.ndarray  # (n,)
    multiplier_names: list[str]
    n_nodes: int
    dofs_per_node: int  # 3 (deformable) or 2 (fixed shape)
    has_moment: bool
    row_weights: np.ndarray  # (n,) weights of the least-squares residual
    mesh: object  # the cortex.Mesh (node positions and graph, for the fill-reducing ordering)
    coefficients: ForceCoefficients  # the local force-balance coefficients the matrix was built from
    info: dict = field(default_factory=dict)
    has_bulk_tension: bool = False  # σ_ν unknowns (mixed bulk formulation) after M_ν
    constraint_rhs: np.ndarray | None = None  # c, (m,)
    stencil_rings: int = 1  # rings of the fit stencil (1 or 2): the reach of the matrix's coupling

    @property
    def constraint_values(self) -> np.ndarray:
        """c as an array (zeros when unset)."""
        if self.constraint_rhs is None:
            return np.zeros(self.constraints.shape[0])
        return np.asarray(self.constraint_rhs, dtype=float)


def active_force(geo, coeffs: ForceCoefficients, zeta: np.ndarray) -> np.ndarray:
    """Force density (N, 3) of the active tension ζ g^αβ alone."""
    return np.matmul(coeffs.zeta, geo.derivatives(zeta)[:, :, None])[..., 0]


def velocity_bases(geo, fixed_shape: bool) -> np.ndarray:
    """Per node, the map from the node's velocity unknowns to its Cartesian velocity, (N, d, 3)."""
    if fixed_shape:
        return geo.tangent_basis
    return np.broadcast_to(np.eye(3), (geo.n_nodes, 3, 3))


def rigid_fields(geo) -> tuple[np.ndarray, np.ndarray]:
    """Cartesian fields of the rigid modes at the nodes: translations (3,N,3), rotations (3,N,3)."""
    n = geo.n_nodes
    x = geo.mesh.points - geo.mesh.centroid
    trans = np.broadcast_to(np.eye(3)[:, None, :], (3, n, 3))
    rot = np.cross(np.eye(3)[:, None, :], x[None])
    return trans, rot


def killing_rotations(geo, factor: float = KILLING_FACTOR) -> np.ndarray:
    """Rotation axes (k, 3) whose tangential projection is a rigid motion of the fixed shape.

    For a shape that cannot deform only rotations that slide the surface over itself (3 for a
    sphere, 1 for a body of revolution, 0 in general) are null modes of the tangential
    problem; constraining any other rotation would add a spurious force.  The strain energy
    of each projected rotation, relative to its kinetic norm times the mean curvature², is
    diagonalised and directions below ``factor``·(h̄H/2)⁴ are returned (see KILLING_FACTOR).
    """
    _, rot = rigid_fields(geo)
    proj = np.einsum("nij,knj->kni", geo.tangent_projectors, rot)  # (3, N, 3)
    grad = geo.derivatives(np.moveaxis(proj, 0, 1))[:, 1:3]  # (N, ν, k, 3): ∂_ν of field k
    u = np.einsum("nmi,nvki->nkmv", geo.tangents, grad)
    u = 0.5 * (u + np.swapaxes(u, 2, 3))  # strain sym(e_μ·∂_ν v) of each rotation k
    u_mixed = np.einsum("nab,nkbc->nkac", geo.inv_metric, u)
    area = geo.mesh.node_areas
    energy = np.einsum("n,nkab,nlba->kl", area, u_mixed, u_mixed)
    norm = np.einsum("n,kni,lni->kl", area, proj, proj)
    h2 = np.average(geo.mean_curvature**2, weights=area) / 4.0
    from scipy.linalg import eigh

    val, vec = eigh(energy, norm * h2)
    tol = factor * (geo.mesh.mean_edge_length**2 * h2) ** 2
    axes = vec[:, val < tol].T
    return axes / np.linalg.norm(axes, axis=1, keepdims=True)


def _stencil_maps(geo, basis):
    """v_t and v^n at every stencil node as linear maps of that node's unknowns.

    Returns ``tang`` (N,d,3) (P_ν applied to the basis at each node), ``tang_s`` (N,S,d,3) and
    ``normal_s`` (N,S,d), gathered over each node's stencil.
    """
    tang = _in_basis(basis, geo.tangent_projectors)  # P symmetric: P bᵀ per unknown
    normal = _in_basis(basis, geo.normal)
    return tang, tang[geo.fit.stencil], normal[geo.fit.stencil]


def _in_basis(basis, field):
    """Σ_i basis[n, d, i] field[n, i, …] → (N, d, …), with the Cartesian (identity) basis of the
    deformable shell returned as it is (exactly what the product gives, without computing it)."""
    if basis.shape[1] == 3 and basis.strides[0] == 0 and np.array_equal(basis[0], np.eye(3)):
        return field
    n = basis.shape[0]
    flat = np.matmul(basis, field.reshape(n, 3, -1))
    return flat.reshape((n, basis.shape[1]) + field.shape[2:])


def velocity_block(geo, coeffs, basis, maps, fixed_shape):
    """Per-node blocks (N, S, r, d) of the force rows on the velocity unknowns of the stencil;
    ``maps`` from :func:`_stencil_maps`."""
    weights = geo.fit.weights
    _, tang_s, normal_s = maps
    if not fixed_shape:  # the compiled kernel (numba) of the Cartesian case below, when there
        from cortex import force_kernels

        compiled = force_kernels.velocity_block(coeffs, weights, normal_s)
        if compiled is not None:
            return compiled
    # Two-step contractions (coefficients × fit weights, then × node maps): far cheaper than
    # one three-operand einsum.
    # batched matmuls (several times faster than einsum for these small per-node blocks):
    # (coefficients × weights)[n,i,a,l] = Σ_k vt[n,i,k,l] w[n,k,a];  block[n,a,i,d] = Σ_l (…)[n,i,a,l] tang_s[n,a,d,l]
    n, width = weights.shape[0], weights.shape[2]
    # one (9×6)(6×S) product per node: cw[n,a,i,l] = Σ_k vt[n,i,k,l] w[n,k,a]
    vt = np.swapaxes(coeffs.vt, 2, 3).reshape(n, 9, weights.shape[1])
    cw = np.matmul(vt, weights).reshape(n, 3, 3, width).transpose(0, 3, 1, 2)  # (N, S, i, l)
    if fixed_shape:
        block = np.matmul(cw, np.swapaxes(tang_s, 2, 3))  # (N, S, 3, d)
        return np.einsum("nri,naid->nard", basis, block)  # rows: tangential projections
    # Cartesian unknowns: tang_s is the projector P = I − ν⊗ν of the stencil node, so
    # Σ_l cw[…, l] P[l, d] = cw[…, d] − (cw·ν) ν_d; with the normal-velocity term (vn·w) ν_d
    vn_w = np.swapaxes(np.matmul(coeffs.vn, weights), 1, 2)  # (N, S, 3)
    along = vn_w[..., None] - np.matmul(cw, normal_s[..., None])  # (N, S, 3, 1): vn·w − cw·ν
    return cw + along * normal_s[:, :, None, :]


def moment_blocks(geo, coeffs, basis, maps, fixed_shape, eta_cb):
    """Blocks of the bending moment: force rows on M (N,S,r) and the definition rows
    M_ν − η_cb DH/Dt = 0 on the velocity unknowns (N,S,d)."""
    weights = geo.fit.weights
    force_on_m = np.swapaxes(np.matmul(coeffs.moment, weights), 1, 2)  # (N, S, 3)
    if fixed_shape:
        force_on_m = np.einsum("nri,nai->nar", basis, force_on_m)
    qt, qn = curvature_rate_coefficients(geo)
    tang, _, normal_s = maps
    rate = np.zeros(normal_s.shape)
    rate[:, 0] = np.matmul(tang, qt[:, :, None])[..., 0]
    if not fixed_shape:
        rate += np.matmul(qn[:, None], weights)[:, 0, :, None] * normal_s
    return force_on_m, -eta_cb * rate


def bulk_tension_blocks(geo, coeffs, basis, maps, fixed_shape, lam):
    """Blocks of the bulk tension σ = λ u_γ^γ (λ = η_b − η_s) as a nodal unknown: force rows on σ
    (N,S,r) — the isotropic-tension force, as for ζ — and the definition rows
    σ_ν − λ u_γ^γ(ν) = 0 on the velocity unknowns (N,S,d); ``maps`` from :func:`_stencil_maps`."""
    weights = geo.fit.weights
    force_on_s = np.einsum("nik,nka->nai", coeffs.zeta, weights)
    if fixed_shape:
        force_on_s = np.einsum("nri,nai->nar", basis, force_on_s)
    dvt, dvn = dilatation_coefficients(geo)
    _, tang_s, normal_s = maps
    rate = np.einsum("nal,nadl->nad", np.einsum("nkl,nka->nal", dvt, weights), tang_s)
    if not fixed_shape:
        rate += np.einsum("na,nad->nad", np.einsum("nk,nka->na", dvn, weights), normal_s)
    return force_on_s, -lam * rate


def _sparse(blocks, size, cache: dict | None = None, key=None) -> sp.csc_matrix:
    """CSC matrix from (rows, cols, values) triplets of broadcastable arrays (duplicates summed).

    The sparsity pattern (the map from triplets to CSC slots) depends only on the connectivity;
    with a ``cache`` (a mesh's ``topology_cache``) it is computed once per ``key`` and later
    calls only sum the values into their slots.
    """
    vals = np.empty(sum(v.size for _, _, v in blocks))
    offset = 0
    for _, _, v in blocks:  # one copy of each block (a ravel of a transposed block would be a second)
        vals[offset:offset + v.size].reshape(v.shape)[...] = v
        offset += v.size
    pattern = cache.get(key) if cache is not None else None
    if pattern is None or pattern[0] != vals.size:
        pattern = _pattern(blocks, size, vals.size)
        if cache is not None:
            cache[key] = pattern
    _, _, indices, indptr, gather, extra = pattern
    data = vals[gather]
    if extra is not None:  # the later triplets of shared slots, added in triplet order (as a bincount sums)
        np.add.at(data, extra[1], vals[extra[0]])
    return sp.csc_matrix((data, indices, indptr), shape=(size, size))


def _pattern(blocks, size, n_triplets):
    """(n_triplets, inverse, indices, indptr, gather, extra) of :func:`_sparse`: the CSC pattern of
    the triplets and the slot of each.  Without duplicate triplets (no friction on the diagonal,
    no padded stencil entries) the slots are a permutation of the triplets, found by scipy's
    linear-time COO → CSC conversion of the triplet numbers, and a gather fills them (5× cheaper
    than the summing bincount); with duplicates, the slot of each triplet is read from the CSC
    pattern numbered slot by slot (scipy's sparse indexing), the gather takes each slot's first
    triplet and ``extra`` = (triplets, slots) holds the others, added one by one — the sums of a
    bincount, in the same order (bitwise equal).  The padding entries of the fit stencils (the
    node itself repeated, zero weights) share slots: measured at 642 nodes, 1440 of the quartic
    2-ring's 184k triplets and 180 of the quadratic's 68k; filling the values 0.25 against
    0.35 ms (quartic) and 0.05 against 0.09 ms (quadratic) in a loop.  Building the pattern with
    duplicates (a cold solve): 2562 nodes, 272k triplets, 18.5 against 21.4 ms with ``np.unique``
    in a cold assembly (16 against 21.5 ms repeated)."""
    rows = np.concatenate([np.broadcast_to(r, v.shape).ravel() for r, _, v in blocks])
    cols = np.concatenate([np.broadcast_to(c, v.shape).ravel() for _, c, v in blocks])
    numbered = sp.csc_matrix((np.arange(1.0, n_triplets + 1.0), (rows, cols)), shape=(size, size))
    numbered.sort_indices()
    indices, indptr = numbered.indices.astype(np.int32), numbered.indptr.astype(np.int32)
    if numbered.nnz == n_triplets:  # no two triplets share a slot
        gather = numbered.data.astype(np.int64) - 1
        inverse = np.empty(n_triplets, dtype=np.int64)
        inverse[gather] = np.arange(n_triplets)
        return n_triplets, inverse, indices, indptr, gather, None
    slot_numbers = sp.csc_matrix((np.arange(1.0, numbered.nnz + 1.0), indices, indptr), shape=(size, size)).tocsr()
    inverse = np.asarray(slot_numbers[rows, cols]).ravel().astype(np.int64) - 1
    shared = np.bincount(inverse, minlength=numbered.nnz)[inverse] > 1
    gather = np.empty(numbered.nnz, dtype=np.int64)
    alone = np.flatnonzero(~shared)
    gather[inverse[alone]] = alone
    dup = np.flatnonzero(shared)  # the triplets of shared slots (few), slot by slot in triplet order
    dup = dup[np.argsort(inverse[dup], kind="stable")]
    slots = inverse[dup]
    first = np.ones(len(dup), dtype=bool)
    first[1:] = slots[1:] != slots[:-1]
    gather[slots[first]] = dup[first]
    return n_triplets, inverse, indices, indptr, gather, (dup[~first], slots[~first])


def assemble(geo, zeta, eta_s, eta_b, eta_cb, fixed_shape, friction=0.0, external_flow=None,
             bulk="auto") -> LinearSystem:
    """Assemble the constrained linear system of one instantaneous flow problem.

    ``zeta`` (N,) active tension; ``external_flow`` (N,3) imposed outer-fluid velocity at the
    nodes (used with ``friction`` γ: force density −γ(v − u_ext)); ``bulk`` one of
    :data:`BULK_FORMULATIONS` (see :func:`bulk_formulation`; "mixed" adds the bulk tension σ as
    N unknowns when η_b ≠ η_s, and the system's ``coefficients`` are then those of the shear
    part, i.e. of η_b = η_s, with σ acting as an isotropic tension like ζ).
    """
    n, stencil = geo.n_nodes, geo.fit.stencil
    lam = float(eta_b) - float(eta_s)
    mixed = bulk_formulation(eta_s, eta_b, bulk) == "mixed" and lam != 0.0
    coeffs = force_coefficients(geo, eta_s, eta_s if mixed else eta_b)
    basis = velocity_bases(geo, fixed_shape)  # (N,d,3): unknowns → Cartesian velocity
    d = basis.shape[1]
    r = d  # force rows per node: Cartesian (3) or tangential (2)
    size_v = n * d
    has_moment = eta_cb > 0
    size_m = size_v + (n if has_moment else 0)
    size = size_m + (n if mixed else 0)
    node_rows = np.arange(n)[:, None, None] * r + np.arange(r)  # (N,1,r)
    stencil_cols = stencil[:, :, None] * d + np.arange(d)  # (N,S,d)

    maps = _stencil_maps(geo, basis)
    blocks = [(node_rows[..., None], stencil_cols[:, :, None, :], velocity_block(geo, coeffs, basis, maps, fixed_shape))]
    if friction > 0:
        diag = np.arange(size_v)
        blocks.append((diag, diag, np.full(size_v, -float(friction))))  # drag −γv on the left
    def field_blocks(offset, force_on_field, definition):
        """Triplets of a nodal field unknown f at ``offset`` (M or σ): its force on the velocity
        rows, and its definition rows f_ν − (linear map of the stencil velocities) = 0."""
        rows = offset + np.arange(n)
        return [(node_rows, offset + stencil[:, :, None], force_on_field),
                (rows[:, None, None], stencil_cols, definition), (rows, rows, np.ones(n))]

    if has_moment:
        blocks += field_blocks(size_v, *moment_blocks(geo, coeffs, basis, maps, fixed_shape, eta_cb))
    if mixed:
        blocks += field_blocks(size_m, *bulk_tension_blocks(geo, coeffs, basis, maps, fixed_shape, lam))
    cache = getattr(geo.mesh, "topology_cache", None)
    matrix = _sparse(blocks, size, cache, ("pattern", size, fixed_shape, has_moment, friction > 0, mixed, id(stencil)))

    # Right-hand side: the active force moved to the right, and the outer-fluid drag.
    force = -active_force(geo, coeffs, zeta)
    if friction > 0 and external_flow is not None:
        force = force - friction * np.asarray(external_flow, dtype=float)  # +γu_ext moved right
    rhs = np.zeros(size)
    rhs[:size_v] = _in_basis(basis, force).ravel()

    fields, names = _multiplier_fields(geo, fixed_shape, friction)
    multipliers = np.zeros((size, len(names)))
    for j, fld in enumerate(fields):
        multipliers[:size_v, j] = _in_basis(basis, fld).ravel()
    area = geo.mesh.node_areas
    constraints = (multipliers * np.concatenate([np.repeat(area, d), np.zeros(size - size_v)])[:, None]).T
    row_weights = np.ones(size)
    row_weights[:size_v] = np.repeat(area, d)
    if has_moment or mixed:
        row_weights[size_v:] = np.tile(area, (size - size_v) // n) / geo.mesh.mean_edge_length**2
    return LinearSystem(
        matrix, multipliers, constraints, rhs, names, n, d, has_moment, row_weights, geo.mesh, coeffs,
        info={"nnz": matrix.nnz, "size": size + len(names), "bulk": "mixed" if mixed else "direct"},
        has_bulk_tension=mixed, stencil_rings=int(getattr(geo.fit, "rings", 1)),
    )


def _multiplier_fields(geo, fixed_shape: bool, friction: float):
    """Cartesian force fields (N,3) of the Lagrange multipliers and their names.

    Each field doubles as the constraint it enforces: ∮ field·v dS = 0.
    """
    fields, names = [], []
    if not fixed_shape:
        fields.append(geo.normal)
        names.append("pressure")
    if friction > 0:
        return fields, names
    trans, rot = rigid_fields(geo)
    if fixed_shape:
        axes = killing_rotations(geo)
        for k, axis in enumerate(axes):
            fields.append(np.einsum("k,kni->ni", axis, rot))
            names.append(f"rotation_{k}")
    else:
        for k, ax in enumerate("xyz"):
            fields.append(trans[k])
            names.append(f"force_{ax}")
        for k, ax in enumerate("xyz"):
            fields.append(rot[k])
            names.append(f"torque_{ax}")
    return fields, names
