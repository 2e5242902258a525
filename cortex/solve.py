"""Constrained sparse solve of the discrete force balance (MODEL.md §4, "Solve").

The system is K x + G p = b, B x = 0, with K sparse (1-ring stencil) and a handful of dense
multiplier columns G and constraint rows B.  Factorising the bordered matrix in one sparse LU
would ruin the fill-in, so K alone is factorised and the multipliers come from the small
Schur complement S = B K⁻¹ G.  K is normally non-singular but has near-null rigid modes (the
multipliers pin them), so each solve is followed by iterative refinement on the full bordered
system.  Where K is exactly singular (rigid modes that are exact discrete null modes, as on
the very symmetric 42-node icosphere) the bordered matrix is factorised as a whole instead.

Two methods:

* ``"collocation"``: the square system above.
* ``"least-squares"``: the paper's minimisation ansatz — minimise Σ w_i r_i² of the force
  residual r = K x + G p − b subject to B x = 0 (w: node areas).  Its normal equations
  KᵀWK are factorised instead, again with the dense parts in a Schur complement.  The square
  system is consistent, so both give the same solution to round-off; least squares costs more.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

METHODS = ("collocation", "least-squares")


def nested_dissection(points: np.ndarray, edges: np.ndarray, leaf: int = 64) -> np.ndarray:
    """Geometric nested-dissection ordering of mesh nodes, (N,) permutation.

    ``points`` (N, 3) node positions, ``edges`` (E, 2) the node graph.  Recursively splits the
    nodes at the median of their principal axis; the nodes of one half that touch the other
    form the separator, numbered after both halves.  For a surface mesh this keeps the LU fill
    near O(N log N) (SuperLU's own column orderings do not see the node-block structure and
    fill 1.5–3× more).
    """
    side = np.zeros(len(points), dtype=bool)
    blocks = []

    def split(idx, sub_edges):
        if len(idx) <= leaf:
            blocks.append(idx)
            return
        centred = points[idx] - points[idx].mean(axis=0)
        proj = centred @ np.linalg.svd(centred, full_matrices=False)[2][0]
        left = proj <= np.median(proj)
        side[idx] = left
        a, b = side[sub_edges[:, 0]], side[sub_edges[:, 1]]
        cross = a != b
        separator = np.unique(np.where(a[cross], sub_edges[cross, 0], sub_edges[cross, 1]))
        side[separator] = False  # separator nodes leave the left half
        in_sep = np.zeros(len(points), dtype=bool)
        in_sep[separator] = True
        keep = ~(in_sep[sub_edges[:, 0]] | in_sep[sub_edges[:, 1]])
        e = sub_edges[keep]
        lft = side[e[:, 0]] & side[e[:, 1]]
        left_nodes = idx[left & ~in_sep[idx]]
        right_nodes = idx[~left]
        split(left_nodes, e[lft])
        split(right_nodes, e[~lft & ~side[e[:, 0]] & ~side[e[:, 1]]])
        blocks.append(separator)

    split(np.arange(len(points)), np.asarray(edges))
    return np.concatenate(blocks)


def node_order(mesh, reach: int = 1) -> np.ndarray:
    """Fill-reducing ordering of the mesh nodes: nested dissection of the graph that couples
    nodes up to ``reach`` edges apart (1: the collocation matrix; 2: its normal equations KᵀWK,
    whose 2-ring coupling 1-ring separators would not separate).

    Computed once per connectivity: a mesh made by ``Mesh.moved`` (a time step) reuses the
    ordering of the first mesh (a slightly moved surface is dissected just as well)."""
    cache = mesh.topology_cache
    if ("node_order", reach) not in cache:
        cache[("node_order", reach)] = _node_order(mesh, reach)
    return cache[("node_order", reach)]


def _node_order(mesh, reach: int) -> np.ndarray:
    if reach == 1:
        return nested_dissection(mesh.points, mesh.edges)
    ring, mask = mesh.padded_rings(order=2)
    rows = np.broadcast_to(np.arange(mesh.n_nodes)[:, None], ring.shape)
    return nested_dissection(mesh.points, np.stack([rows[mask], ring[mask]], axis=1))


def dof_permutation(node_order: np.ndarray, dofs_per_node: int, has_moment: bool) -> np.ndarray:
    """Expand a node ordering to the unknowns: each node's velocity (and moment) unknowns together."""
    n = len(node_order)
    parts = [node_order[:, None] * dofs_per_node + np.arange(dofs_per_node)]
    if has_moment:
        parts.append(n * dofs_per_node + node_order[:, None])
    return np.concatenate(parts, axis=1).ravel()


class Factorisation:
    """Sparse LU of a square matrix in a given symmetric permutation.

    Diagonal pivots in the nested-dissection order are tried first (fast, little fill); if that
    fails the matrix is refactorised with SuperLU's COLAMD and partial pivoting.
    """

    def __init__(self, matrix: sp.spmatrix, perm: np.ndarray | None = None):
        self.matrix = sp.csc_matrix(matrix)
        self.perm = perm
        self.pivoting = perm is None
        self._lu = self._factor()

    def _factor(self):
        try:
            if self.pivoting:
                return spla.splu(self.matrix, permc_spec="COLAMD")
            permuted = self.matrix[self.perm][:, self.perm].tocsc()
            return spla.splu(
                permuted, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True}
            )
        except RuntimeError as exc:  # "Factor is exactly singular"
            if not self.pivoting:
                self.pivoting = True
                return self._factor()
            raise SingularSystem(f"the matrix is singular ({exc})") from exc

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        if self.pivoting:
            return self._lu.solve(rhs)
        out = np.empty_like(rhs)
        out[self.perm] = self._lu.solve(rhs[self.perm])
        return out

    @property
    def fill(self) -> int:
        """Non-zeros of L + U."""
        return int(self._lu.nnz)


class SingularSystem(np.linalg.LinAlgError):
    """A factorisation or Schur complement is (numerically) singular."""


class BorderedSolver:
    """Solver of [[N, C], [R, D]] [x; q] = [a; b]: N (n×n) sparse, C (n×m), R (m×n), D (m×m) dense, m small.

    ``whole=False``: block elimination with an LU of N (in the permutation ``perm``) and the
    Schur complement S = R N⁻¹ C − D.  N may be nearly (or, on very symmetric coarse meshes,
    exactly) singular along the rigid modes; the iterative refinement of the caller repairs
    the resulting loss of accuracy, and judges it.  ``whole=True``: one LU with partial
    pivoting of the whole bordered matrix (the dense border costs fill; the fallback).
    """

    def __init__(self, n_mat, c, r, d, perm=None, whole=False):
        self.n, self.m = n_mat.shape[0], c.shape[1]
        self.whole = whole
        if whole:
            full = sp.bmat([[n_mat, sp.csc_matrix(c)], [sp.csc_matrix(r), sp.csc_matrix(d)]], format="csc")
            self.lu = Factorisation(full, None)
            return
        self.lu = Factorisation(n_mat, perm)
        self.n_inv_c = self.lu.solve(c) if self.m else c
        self.schur = r @ self.n_inv_c - d
        self.r = r
        if not np.all(np.isfinite(self.schur)):
            raise SingularSystem("non-finite Schur complement")

    @property
    def fill(self) -> int:
        return self.lu.fill

    @property
    def pivoting(self) -> bool:
        return self.lu.pivoting

    def solve(self, a: np.ndarray, b: np.ndarray):
        if self.whole:
            z = self.lu.solve(np.concatenate([a, b]))
            return z[: self.n], z[self.n :]
        y = self.lu.solve(a)
        if not self.m:
            return y, np.zeros(0)
        q = np.linalg.lstsq(self.schur, self.r @ y - b, rcond=None)[0]
        return y - self.n_inv_c @ q, q


def _collocation_solver(system, perm, whole=False):
    """K x + G p = f, B x = c."""
    g, b = system.multipliers, system.constraints
    solver = BorderedSolver(system.matrix, g, b, np.zeros((g.shape[1],) * 2), perm, whole)
    return solver, solver.solve


def _least_squares_solver(system, perm, whole=False):
    """Constrained least squares of the force residual, through its normal equations:

    KᵀWK x + KᵀWG p + Bᵀμ = KᵀW f,   GᵀWK x + GᵀWG p = GᵀW f,   B x = c.
    """
    k, g, b, w = system.matrix, system.multipliers, system.constraints, system.row_weights
    m = g.shape[1]
    kt_w = sp.csr_matrix(k.T.multiply(w))
    border = np.hstack([kt_w @ g, b.T])  # (n, 2m): columns of (p, μ); KᵀWK is symmetric
    corner = np.zeros((2 * m, 2 * m))
    corner[:m, :m] = (g.T * w) @ g
    solver = BorderedSolver(kt_w @ k, border, border.T, corner, perm, whole)

    def solve(rf, rc):
        x, q = solver.solve(kt_w @ rf, np.concatenate([(g.T * w) @ rf, rc]))
        return x, q[:m]

    return solver, solve


def _relative_residuals(system, x, p):
    """Force-balance and constraint residuals, each relative to the size of its terms."""
    k, g, b, rhs = system.matrix, system.multipliers, system.constraints, system.rhs
    kx = k @ x
    res_force = rhs - kx - g @ p
    res_constraint = -(b @ x)
    scale_f = max(np.linalg.norm(rhs), np.linalg.norm(kx), np.finfo(float).tiny)
    scale_c = max(float(np.max(np.abs(b) @ np.abs(x), initial=0.0)), np.finfo(float).tiny)
    rel = max(np.linalg.norm(res_force) / scale_f, float(np.max(np.abs(res_constraint), initial=0.0)) / scale_c)
    return res_force, res_constraint, float(np.linalg.norm(res_force) / scale_f), float(rel)


def _refined_solution(system, solve, refinements: int, converged: float = 1e-13):
    """Solve, then refine on the full bordered system until the relative residuals are below
    ``converged`` or ``refinements`` steps are spent.

    Returns (x, p, force residual, worst of the force and constraint residuals), all relative.
    """
    x, p = solve(system.rhs, np.zeros(system.constraints.shape[0]))
    for step in range(refinements + 1):
        res_force, res_constraint, force_rel, worst = _relative_residuals(system, x, p)
        if step == refinements or worst <= converged:
            return x, p, force_rel, worst
        dx, dp = solve(res_force, res_constraint)
        x, p = x + dx, p + dp


def solve_system(system, method: str = "collocation", refinements: int = 2, tolerance: float = 1e-9,
                 reuse: dict | None = None):
    """Solve a :class:`cortex.assembly.LinearSystem`.

    Returns ``(x, p, info)``: unknowns (n,), multipliers (m,), and a dict with the relative
    residual of the force balance, the constraint residual, the LU fill and how the system was
    eliminated.  A solve that stays inaccurate after refinement (residual > ``tolerance``) is
    repeated with one pivoting LU of the whole bordered matrix; if that fails too,
    :class:`SingularSystem` (a ValueError) is raised.

    ``reuse``: a dict kept by the caller across the solves of one trajectory (same connectivity,
    slowly changing matrix); the solver may keep factorisations or preconditioners in it.
    """
    builders = {"collocation": _collocation_solver, "least-squares": _least_squares_solver}
    if method not in builders:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    reach = 1 if method == "collocation" else 2
    perm = dof_permutation(node_order(system.mesh, reach), system.dofs_per_node, system.has_moment)
    t0 = time.perf_counter()
    try:
        lu, solve = builders[method](system, perm)
        x, p, residual, worst = _refined_solution(system, solve, refinements)
    except SingularSystem:
        worst = np.inf
    if not np.isfinite(worst) or worst > tolerance:
        lu, solve = builders[method](system, None, whole=True)
        x, p, residual, worst = _refined_solution(system, solve, refinements)
    t_solve = time.perf_counter() - t0
    if not np.isfinite(worst) or worst > tolerance:
        raise SingularSystem(f"the linear solve did not converge (relative residual {worst:.2e})")
    info = {
        "residual": residual,
        "constraint_residual": float(np.max(np.abs(system.constraints @ x), initial=0.0)),
        "linear_solve": t_solve,
        "lu_fill": lu.fill,
        "pivoting": lu.pivoting,
        "elimination": "bordered" if lu.whole else "schur",
    }
    return x, p, info
