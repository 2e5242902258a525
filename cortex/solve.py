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

import functools
import importlib
import os
import time
import weakref

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

METHODS = ("collocation", "least-squares")


def nested_dissection(points: np.ndarray, edges: np.ndarray, leaf: int = 16) -> np.ndarray:
    """Geometric nested-dissection ordering of mesh nodes, (N,) permutation.

    ``points`` (N, 3) node positions, ``edges`` (E, 2) the node graph.  Recursively splits the
    nodes at the median of their principal axis; the endpoints on one side of the cut edges
    (the side with fewer of them) form the separator, numbered after both halves; parts of at
    most ``leaf`` nodes are numbered as they are.  For a surface mesh this keeps the LU fill
    near O(N log N) (SuperLU's own column orderings do not see the node-block structure and
    fill 1.5–3× more).  Measured on the furrow matrix (4 unknowns per node): leaves of 16
    nodes and the smaller separator fill 18 % less than leaves of 64 and the left-side
    separator (2562 nodes: 2.60M against 3.18M non-zeros of L+U; 10242: 13.2M against 15.3M),
    and each triangular solve is as much faster; leaves of 8 fill 2 % less again but double
    the (Python) recursion, 40 ms of a cold solve at 2562 nodes.

    >>> from cortex.mesh import icosphere
    >>> m = icosphere(162)
    >>> order = nested_dissection(m.points, m.edges)
    >>> sorted(order.tolist()) == list(range(162))
    True
    """
    side = np.zeros(len(points), dtype=bool)
    in_sep = np.zeros(len(points), dtype=bool)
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
        ends_left = np.unique(np.where(a[cross], sub_edges[cross, 0], sub_edges[cross, 1]))
        ends_right = np.unique(np.where(a[cross], sub_edges[cross, 1], sub_edges[cross, 0]))
        separator = ends_left if len(ends_left) <= len(ends_right) else ends_right
        in_sep[separator] = True
        keep = ~(in_sep[sub_edges[:, 0]] | in_sep[sub_edges[:, 1]])
        e = sub_edges[keep]
        lft = side[e[:, 0]] & side[e[:, 1]]
        rgt = ~side[e[:, 0]] & ~side[e[:, 1]]
        left_nodes = idx[left & ~in_sep[idx]]
        right_nodes = idx[~left & ~in_sep[idx]]
        in_sep[separator] = False
        split(left_nodes, e[lft])
        split(right_nodes, e[rgt])
        blocks.append(separator)

    split(np.arange(len(points)), np.asarray(edges))
    return np.concatenate(blocks)


def matrix_reach(method: str, rings: int = 1) -> int:
    """How many mesh edges apart two coupled nodes of the solved matrix can be: the fit
    stencil's ``rings`` for the collocation matrix, twice that for its normal equations.

    >>> matrix_reach("collocation", 2), matrix_reach("least-squares", 1)
    (2, 2)
    """
    return int(rings) * (1 if method == "collocation" else 2)


#: Fill-reducing orderings of the mesh nodes (:func:`node_order`): "metis" (METIS's multilevel
#: nested dissection through the ``pymetis`` package, the default where it is installed) and
#: "geometric" (:func:`nested_dissection`, pure numpy, the fallback).  Measured on the furrow's
#: collocation matrix (4 unknowns per node, SuperLU, one thread): 2562 nodes, L+U 2.32M against
#: 2.60M non-zeros, a triangular solve 1.64 against 1.82 ms, the factorisation 80 against 93 ms;
#: 10242 nodes 11.8M against 13.2M, 15.0 against 16.5 ms, 541 against 641 ms; the quartic 2-ring
#: matrix at 642 nodes 1.15M against 1.25M.  METIS's ordering is deterministic (its fixed default
#: seed: the same permutation in every process), so reruns and resumed runs stay identical.
ORDERINGS = ("metis", "geometric")


@functools.lru_cache(maxsize=None)
def _loadable(module: str) -> bool:
    """True when the (optional) package ``module`` imports (its shared library loads)."""
    try:
        importlib.import_module(module)
    except (ImportError, OSError):
        return False
    return True


def metis_available() -> bool:
    """True when the ``pymetis`` package (METIS) can be loaded."""
    return _loadable("pymetis")


def default_ordering() -> str:
    """The node ordering used when none is asked for: the environment variable ``CORTEX_ORDERING``
    (one of :data:`ORDERINGS`) if set, else "metis" where ``pymetis`` is installed, else
    "geometric"."""
    forced = os.environ.get("CORTEX_ORDERING", "").strip().lower()
    if forced:
        if forced not in ORDERINGS:
            raise ValueError(f"CORTEX_ORDERING must be one of {ORDERINGS}, got {forced!r}")
        if forced == "metis" and not metis_available():
            raise ValueError("CORTEX_ORDERING=metis needs the package pymetis (pip install pymetis)")
        return forced
    return "metis" if metis_available() else "geometric"


def node_order(mesh, reach: int = 1, ordering: str | None = None) -> np.ndarray:
    """Fill-reducing ordering of the mesh nodes: nested dissection of the graph that couples
    nodes up to ``reach`` edges apart (:func:`matrix_reach`: 1 for the collocation matrix of a
    1-ring fit; 2 for its normal equations KᵀWK or for a 2-ring fit, whose 2-ring coupling
    1-ring separators would not separate — a 1-ring ordering filled the quartic 2-ring matrix
    2× more at 2562 nodes; 4 for the normal equations of a 2-ring fit).  ``ordering``: one of
    :data:`ORDERINGS` (default :func:`default_ordering`).

    Computed once per connectivity: a mesh made by ``Mesh.moved`` (a time step) reuses the
    ordering of the first mesh (a slightly moved surface is dissected just as well).

    >>> from cortex.mesh import icosphere
    >>> m = icosphere(162)
    >>> all(sorted(node_order(m, 1, o).tolist()) == list(range(162)) for o in ORDERINGS)
    True
    """
    ordering = default_ordering() if ordering is None else ordering
    if ordering not in ORDERINGS:
        raise ValueError(f"ordering must be one of {ORDERINGS}, got {ordering!r}")
    cache = mesh.topology_cache
    key = ("node_order", int(reach), ordering)
    if key not in cache:
        cache[key] = _node_order(mesh, int(reach), ordering)
    return cache[key]


def _reach_graph(mesh, reach: int) -> sp.csr_matrix:
    """The graph of nodes at most ``reach`` edges apart (the ``reach``-th power of the edge
    graph), symmetric CSR without the diagonal, sorted indices."""
    n = mesh.n_nodes
    e = np.asarray(mesh.edges)
    adj = sp.csr_matrix((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])), shape=(n, n))
    graph = adj
    if reach > 1:
        adj = adj + sp.identity(n, format="csr")
        graph = adj
        for _ in range(reach - 1):
            graph = graph @ adj
        graph = sp.csr_matrix(graph - sp.diags(graph.diagonal()))
    graph.eliminate_zeros()
    graph.sort_indices()
    return graph


def _node_order(mesh, reach: int, ordering: str) -> np.ndarray:
    """Nested dissection of the graph of nodes at most ``reach`` edges apart (for the geometric
    ordering and reach 1 and 2 the same ordering as the edges themselves and the 2-ring
    neighbourhoods give)."""
    if ordering == "metis":
        import pymetis

        graph = _reach_graph(mesh, reach)
        perm, _ = pymetis.nested_dissection(adjacency=pymetis.CSRAdjacency(graph.indptr, graph.indices))
        return np.asarray(perm, dtype=np.int64)
    if reach == 1:
        return nested_dissection(mesh.points, mesh.edges)
    coo = sp.triu(_reach_graph(mesh, reach), k=1).tocoo()
    return nested_dissection(mesh.points, np.stack([coo.row, coo.col], axis=1))


def dof_permutation(node_order: np.ndarray, dofs_per_node: int, has_moment: bool,
                    has_bulk_tension: bool = False) -> np.ndarray:
    """Expand a node ordering to the unknowns: each node's velocity (moment, bulk tension)
    unknowns together."""
    n = len(node_order)
    parts = [node_order[:, None] * dofs_per_node + np.arange(dofs_per_node)]
    offset = n * dofs_per_node
    for present in (has_moment, has_bulk_tension):
        if present:
            parts.append(offset + node_order[:, None])
            offset += n
    return np.concatenate(parts, axis=1).ravel()


class Factorisation:
    """Sparse LU of a square matrix in a given symmetric permutation.

    Diagonal pivots in the nested-dissection order are tried first (fast, little fill); if that
    fails the matrix is refactorised with SuperLU's COLAMD and partial pivoting.

    ``dtype``: the precision of the factors, float64 or float32 (SuperLU's single-precision
    routines: half the memory traffic of a triangular solve; only for preconditioning, see
    :data:`SINGLE_PRECISION`).  Right-hand sides and solutions are float64 either way.
    """

    def __init__(self, matrix: sp.spmatrix, perm: np.ndarray | None = None, dtype=np.float64):
        self.matrix = sp.csc_matrix(matrix)
        self.perm = perm
        self.pivoting = perm is None
        self.dtype = np.dtype(dtype)
        if self.dtype not in (np.dtype(np.float64), np.dtype(np.float32)):
            raise ValueError(f"dtype must be float64 or float32, got {self.dtype}")
        self._lu = self._factor()

    def _factor(self):
        try:
            if self.pivoting:
                return spla.splu(self.matrix.astype(self.dtype, copy=False), permc_spec="COLAMD")
            permuted = self.matrix[self.perm][:, self.perm].tocsc().astype(self.dtype, copy=False)
            return spla.splu(
                permuted, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True}
            )
        except RuntimeError as exc:  # "Factor is exactly singular"
            if not self.pivoting:
                self.pivoting = True
                return self._factor()
            raise SingularSystem(f"the matrix is singular ({exc})") from exc

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        single = self.dtype != np.float64
        if self.pivoting:
            out = self._lu.solve(rhs.astype(self.dtype) if single else rhs)
            return out.astype(np.float64) if single else out
        out = np.empty(rhs.shape)
        permuted = rhs[self.perm]
        out[self.perm] = self._lu.solve(permuted.astype(self.dtype) if single else permuted)
        return out

    @property
    def fill(self) -> int:
        """Non-zeros of L + U."""
        return int(self._lu.nnz)


class SingularSystem(np.linalg.LinAlgError):
    """A factorisation or Schur complement is (numerically) singular."""


#: Sparse LU backends: "superlu" (scipy, always there) and "pardiso" (Intel MKL PARDISO through
#: the optional ``pypardiso`` package: ``pip install cortex[pardiso]``).
BACKENDS = ("superlu", "pardiso")


def pardiso_available() -> bool:
    """True when the optional ``pypardiso`` package (MKL PARDISO) can be loaded."""
    return _loadable("pypardiso")


class PardisoFactorisation:
    """LU of a square sparse matrix by MKL PARDISO (real non-symmetric, METIS ordering, pivot
    perturbation 1e-13).

    The symbolic analysis (ordering, fill pattern) depends only on the sparsity pattern: with a
    ``cache`` dict (a mesh's ``topology_cache``, shared along a trajectory) it is done once per
    ``key`` and every later matrix of that pattern pays only the numerical factorisation.
    Perturbed pivots make a single solve approximate (~1e-7 relative); the caller's iterative
    refinement on the full system repairs it and judges the result, as for SuperLU.
    """

    pivoting = False

    def __init__(self, matrix: sp.spmatrix, cache: dict | None = None, key=None):
        import pypardiso

        csr = sp.csr_matrix(matrix)
        csr.sort_indices()
        self.matrix = csr
        entry = cache.get(key) if cache is not None else None
        if entry is None or not (np.array_equal(entry[1], csr.indptr) and np.array_equal(entry[2], csr.indices)):
            solver = _new_pardiso_solver(pypardiso)
            solver.set_iparm(1, 1)  # our own settings, not the defaults
            solver.set_iparm(18, -1)  # report the non-zeros of the factors
            solver.set_iparm(2, 2)  # METIS nested dissection
            solver.set_iparm(10, 13)  # pivot perturbation 1e-13
            # no scaling / weighted matching: they are computed from the values at the analysis,
            # and the factors would depend on which matrix of the trajectory was analysed (K has a
            # non-zero diagonal; the saddle-point border is eliminated through the Schur complement)
            solver.set_iparm(11, 0)
            solver.set_iparm(13, 0)
            solver.set_iparm(8, 0)  # no internal refinement (the caller refines on the full system)
            solver.set_phase(11)
            solver._call_pardiso(csr, np.zeros((csr.shape[0], 1)))
            # PARDISO's memory lives outside Python: released when the last user of the handle goes
            weakref.finalize(solver, _free_pardiso, solver.free_memory)
            entry = (solver, csr.indptr.copy(), csr.indices.copy())
            if cache is not None:
                cache[key] = entry
        self._solver = entry[0]
        self._solver.set_phase(22)
        try:
            self._solver._call_pardiso(csr, np.zeros((csr.shape[0], 1)))
        except Exception as exc:  # pypardiso.PyPardisoError
            raise SingularSystem(f"PARDISO factorisation failed ({exc})") from exc
        self._fill = int(self._solver.get_iparm(18))
        self._token = object()
        self._solver._cortex_factor = self._token  # which matrix the handle holds now

    @property
    def valid(self) -> bool:
        """False once a later factorisation of the same pattern took over the shared handle."""
        return getattr(self._solver, "_cortex_factor", None) is self._token

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        if not self.valid:
            raise RuntimeError("this PARDISO factorisation was replaced by a later one of the same pattern")
        self._solver.set_phase(33)
        b = np.asfortranarray(rhs, dtype=float)
        return self._solver._call_pardiso(self.matrix, b.reshape(len(b), -1)).reshape(rhs.shape)

    @property
    def fill(self) -> int:
        """Non-zeros of L + U (PARDISO's count; -1 when not reported)."""
        return int(self._fill) if self._fill > 0 else -1


def _free_pardiso(free_memory) -> None:
    try:
        free_memory(everything=True)
    except Exception:  # noqa: BLE001 - at interpreter exit the library may be gone already
        pass


def _new_pardiso_solver(pypardiso):
    """A fresh PARDISO handle.  ``PyPardisoSolver()`` looks the MKL library up again every time
    (``ctypes.util.find_library`` runs ldconfig, ~0.1–3 s); the module's own solver ``ps`` has it
    loaded, so its library binding is shared and only the per-handle state is new."""
    base = getattr(pypardiso, "ps", None)
    if base is None or not hasattr(base, "_mkl_pardiso"):
        return pypardiso.PyPardisoSolver(mtype=11)
    import copy

    solver = copy.copy(base)
    solver.pt = np.zeros(64, dtype=base._pt_type[1])
    solver.iparm = np.zeros(64, dtype=np.int32)
    solver.perm = np.zeros(0, dtype=np.int32)
    solver.mtype, solver.phase, solver.msglvl = 11, 13, False
    solver.factorized_A = sp.csr_matrix((0, 0))
    return solver


class BorderedSolver:
    """Solver of [[N, C], [R, D]] [x; q] = [a; b]: N (n×n) sparse, C (n×m), R (m×n), D (m×m) dense, m small.

    ``whole=False``: block elimination with an LU of N (in the permutation ``perm``) and the
    Schur complement S = R N⁻¹ C − D.  N may be nearly (or, on very symmetric coarse meshes,
    exactly) singular along the rigid modes; the iterative refinement of the caller repairs
    the resulting loss of accuracy, and judges it.  ``whole=True``: one LU with partial
    pivoting of the whole bordered matrix (the dense border costs fill; the fallback).
    """

    def __init__(self, n_mat, c, r, d, perm=None, whole=False, backend="superlu", cache=None, key=None,
                 dtype=np.float64):
        self.n, self.m = n_mat.shape[0], c.shape[1]
        self.whole = whole
        if whole:
            full = sp.bmat([[n_mat, sp.csc_matrix(c)], [sp.csc_matrix(r), sp.csc_matrix(d)]], format="csc")
            self.lu = Factorisation(full, None)
            return
        if backend == "pardiso":
            self.lu = PardisoFactorisation(n_mat, cache, ("pardiso", key))
        else:
            self.lu = Factorisation(n_mat, perm, dtype)
        self.n_inv_c = self.lu.solve(c) if self.m else c
        self.schur = r @ self.n_inv_c - d
        self.r = r
        if not np.all(np.isfinite(self.schur)):
            raise SingularSystem("non-finite Schur complement")
        # the minimum-norm least-squares solve of S q = … (lstsq's, rcond = machine ε·m) as one
        # product: the same q to round-off, without a LAPACK call per solve (GMRES makes ~10 a step)
        self.schur_pinv = np.linalg.pinv(self.schur, rcond=np.finfo(float).eps * max(self.schur.shape))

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
        q = self.schur_pinv @ (self.r @ y - b)
        return y - self.n_inv_c @ q, q


def _pattern_cache(system):
    return getattr(system.mesh, "topology_cache", None)


def _collocation_solver(system, perm, whole=False, backend="superlu", dtype=np.float64):
    """K x + G p = f, B x = c."""
    g, b = system.multipliers, system.constraints
    solver = BorderedSolver(system.matrix, g, b, np.zeros((g.shape[1],) * 2), perm, whole, backend,
                            _pattern_cache(system), ("collocation", system.matrix.shape[0]), dtype)
    return solver, solver.solve


def _least_squares_solver(system, perm, whole=False, backend="superlu"):
    """Constrained least squares of the force residual, through its normal equations:

    KᵀWK x + KᵀWG p + Bᵀμ = KᵀW f,   GᵀWK x + GᵀWG p = GᵀW f,   B x = c.
    """
    k, g, b, w = system.matrix, system.multipliers, system.constraints, system.row_weights
    m = g.shape[1]
    kt_w = sp.csr_matrix(k.T.multiply(w))
    border = np.hstack([kt_w @ g, b.T])  # (n, 2m): columns of (p, μ); KᵀWK is symmetric
    corner = np.zeros((2 * m, 2 * m))
    corner[:m, :m] = (g.T * w) @ g
    solver = BorderedSolver(kt_w @ k, border, border.T, corner, perm, whole, backend,
                            _pattern_cache(system), ("least-squares", k.shape[0]))

    def solve(rf, rc):
        x, q = solver.solve(kt_w @ rf, np.concatenate([(g.T * w) @ rf, rc]))
        return x, q[:m]

    return solver, solve


def _relative_residuals(system, x, p):
    """Force-balance and constraint residuals, each relative to the size of its terms."""
    return _residuals_and_scales(system, x, p)[:4]


def _residuals_and_scales(system, x, p):
    """:func:`_relative_residuals` and the two scales they are relative to (scale_f, scale_c),
    which the GMRES cycle's constraint weight needs (one product K x for both)."""
    k, g, b, rhs = system.matrix, system.multipliers, system.constraints, system.rhs
    kx = k @ x
    res_force = rhs - kx - g @ p
    res_constraint = system.constraint_values - b @ x
    scale_f = max(np.linalg.norm(rhs), np.linalg.norm(kx), np.finfo(float).tiny)
    scale_c = max(float(np.max(np.abs(b) @ np.abs(x), initial=0.0)), np.finfo(float).tiny)
    rel = max(np.linalg.norm(res_force) / scale_f, float(np.max(np.abs(res_constraint), initial=0.0)) / scale_c)
    return res_force, res_constraint, float(np.linalg.norm(res_force) / scale_f), float(rel), scale_f, scale_c


def _refined_solution(system, solve, refinements: int, converged: float = 1e-13):
    """Solve, then refine on the full bordered system until the relative residuals are below
    ``converged`` or ``refinements`` steps are spent.

    Returns (x, p, force residual, worst of the force and constraint residuals), all relative.
    """
    x, p = solve(system.rhs, system.constraint_values)
    for step in range(refinements + 1):
        res_force, res_constraint, force_rel, worst = _relative_residuals(system, x, p)
        if step == refinements or worst <= converged:
            return x, p, force_rel, worst
        dx, dp = solve(res_force, res_constraint)
        x, p = x + dx, p + dp


#: Reuse across the steps of a trajectory (``reuse`` dict of :func:`solve_system`): the
#: previous factorisation preconditions GMRES on the new bordered system.  A solve that needs
#: more than REUSE_MAX_ITERATIONS iterations, or does not reach KRYLOV_CONVERGED, is discarded
#: and the system factorised afresh; a converged solve that needed more than
#: REUSE_REFRESH_ITERATIONS makes the next solve refactorise (the preconditioner has aged).
REUSE_MAX_ITERATIONS = 30
#: Per sparse LU backend, the number of unknowns from which the Krylov reuse is on by default:
#: below it a fresh factorisation costs no more than the GMRES iterations (measured with
#: ``cortex bench scaling --solvers``: SuperLU 0.5× the fresh cost from 642 nodes, 0.23× at
#: 10242; PARDISO's numerical factorisation is 3× cheaper, reuse pays only above 2562 nodes)
REUSE_MIN_UNKNOWNS = {"superlu": 2000, "pardiso": 20000}
#: measured (furrow, 2562 nodes, 40 steps, CPU mean per solve in one run): refresh above 8
#: iterations 66 ms, above 10 64 ms, above 14 77 ms (the iterations grow by ~0.5 per step after a
#: factorisation; at 10242 nodes, Δt = 8e-5, they stay below 9 for 30 steps).  Again with the
#: own GMRES cycle (:func:`_gmres_cycle`, 42 steps, one run, load 1.3): above 10, 11, 12, 13
#: iterations 32.7, 32.2, 32.2, 31.8 ms — flat; 10 kept.
REUSE_REFRESH_ITERATIONS = 10
#: relative residual (force and constraint, as in :func:`_relative_residuals`) a Krylov solve
#: must reach: the default ``tolerance`` a fresh solve is accepted at.  Measured (2562-node
#: furrow): its velocities match a fresh factorisation's to 2.9e-10 relative (1.6e-11 at 1e-10),
#: the positions after 30 explicit steps differ by 1.0e-12 R from a 1e-10 run, and it saves 1.1
#: of 7.6 GMRES iterations a solve (15 % of the triangular solves)
KRYLOV_CONVERGED = 1e-9
#: Trajectories factorise in single precision (``reuse["single"]``, default): where the Krylov
#: reuse is on, a (re)factorisation of the collocation system with SuperLU makes float32 factors
#: of K and solves the float64 system by GMRES preconditioned with them
#: (:func:`_single_precision_solution`); the later steps are
#: preconditioned by the same float32 factors.  The answer is the float64 system's at the Krylov
#: solves' criterion (:data:`SINGLE_CONVERGED` at the factorisation step); only the
#: preconditioner is rounded.  Where the float32 factors need more
#: GMRES iterations than :data:`REUSE_REFRESH_ITERATIONS` (or fail), the trajectory goes back to
#: float64 factorisations.  The least-squares method keeps float64: its normal equations KᵀWK
#: square K's condition (K alone: ~1e10 with its near-null rigid modes, ~5e4 without them).
#: Measured, 642-node furrow (Δt = 1e-3, 30 explicit steps, one process, refresh above 10
#: iterations): the Krylov steps need the same GMRES iterations as with float64 factors (the
#: change of the matrix since the factorisation dominates the preconditioner's error, not the
#: rounding); a refactorisation step 2–4 GMRES iterations; the quartic 2-ring factorisation
#: 38–40 ms against ~60 ms with its float64 refinement, a triangular solve 0.53 against 0.71 ms
#: (L+U 1.15M non-zeros); solve median 9.8–10.1 against 12.5–12.9 ms, mean 11.6–12.7 against
#: 15.6–17.4 ms; quadratic (0.42M) median 5.0 against 5.6–5.8, mean 5.8–6.1 against 6.4–6.6 ms.
#: Velocities within 1.1e-9 (quartic) and 1.9e-9 (quadratic) of a fresh float64 solve, relative
#: to the largest — the float64 factors' own differences (with SINGLE_CONVERGED).
SINGLE_PRECISION = True
#: The residual the float32 factorisation step's GMRES reaches (a tenth of KRYLOV_CONVERGED: the
#: float64 factorisation step it replaces is refined to ~1e-13).  Measured, 642-node furrow, 30
#: explicit steps: at KRYLOV_CONVERGED the factorisation steps' velocities were up to 2.8e-9
#: (quartic) and 1.6e-9 (quadratic) from a fresh float64 solve, more than the Krylov steps'
#: 1.1e-9 and 1.9e-9; at a tenth below 5e-12 (the trajectory's largest difference then the
#: float64 path's, 1.13e-9 and 1.86e-9), for one GMRES iteration more at those steps (quartic
#: 4, 2, 2 instead of 3, 1, 1; quadratic 2, 2, 2 instead of 2, 1, 1; 10242 nodes, no guess: 8).
SINGLE_CONVERGED = 0.1 * KRYLOV_CONVERGED


class _Counters(dict):
    """Counters kept in a ``reuse`` dict (``reuse["stats"]``)."""

    def __init__(self):
        super().__init__(factorisations=0, krylov_solves=0, krylov_fallbacks=0, refreshes=0,
                         iterations=[], single_fallbacks=0, single_iterations=[])


def _reuse_key(system, method):
    """What must match for an old factorisation to precondition this system."""
    return (method, system.matrix.shape[0], system.multipliers.shape[1], system.dofs_per_node,
            system.has_moment, getattr(system, "has_bulk_tension", False),
            id(getattr(system.mesh, "topology_cache", system.mesh)))


def _krylov_solution(system, precondition, max_iterations: int, converged: float, guess=None):
    """Solve the bordered system [[K, G], [B, 0]] [x; p] = [rhs; 0] by right-preconditioned
    GMRES, the preconditioner ``precondition(rf, rc) -> (dx, dp)`` an approximate inverse (the
    bordered solve of an earlier, slightly different matrix).

    Constraint rows are weighted so that GMRES's 2-norm bounds both relative residuals of
    :func:`_relative_residuals`.  Returns (x, p, force residual, worst residual, iterations).
    """
    # many small vector operations: threaded BLAS only adds wake-up latency (and spins on a busy machine)
    with _thread_controller().limit(limits=1, user_api="blas"):
        return _gmres_solution(system, precondition, max_iterations, converged, guess)


def single_threaded():
    """A context in which numpy's and scipy's BLAS (and any OpenMP runtime) run on one thread, as
    runs and benchmarks do: reproducible sums, no oversubscription when jobs run in parallel.

    ``threadpoolctl.threadpool_limits`` limits only the libraries already loaded when it is
    entered; importing this module has loaded both BLAS libraries (numpy's and scipy's OpenBLAS),
    so none escapes (a benchmark that imported scipy inside the limits ran scipy's on two threads).

    >>> from threadpoolctl import threadpool_info
    >>> with single_threaded():
    ...     sorted({lib["num_threads"] for lib in threadpool_info()})
    [1]
    """
    return _thread_controller().limit(limits=1)


def _thread_controller():
    """A threadpoolctl controller of the libraries loaded now (0.1 ms; one per run or benchmark).
    Not cached: a controller made once per process missed a library loaded after it (MKL's OpenMP
    runtime of the optional PARDISO stayed on two threads once pypardiso was imported)."""
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def _gmres_solution(system, precondition, max_iterations, converged, guess):
    """Right-preconditioned GMRES (restarted, at most ``max_iterations`` in all) on the bordered
    system, keeping the preconditioned directions z_j = M⁻¹v_j (as flexible GMRES does) so that
    the update x = x₀ + Z y costs no further preconditioner solve; Arnoldi by classical
    Gram–Schmidt applied twice (two BLAS products a step, orthogonal to round-off).  An iteration
    is one preconditioner solve.

    Against scipy's ``gmres`` (a Richardson step from the guess before it and one more
    preconditioner solve for the update after it), measured on the 2562-node furrow (42 explicit
    steps, one run): 6.6 instead of 9.4 preconditioner solves a step, solve median 27.0 against
    36.5 ms, mean 32.7 against 39.2 ms (factorisations included), the same positions to 2e-13."""
    k, g, b, rhs = system.matrix, system.multipliers, system.constraints, system.rhs
    n, m = k.shape[0], g.shape[1]
    # the start: a guess extrapolated from earlier steps, or the preconditioner's answer (the
    # constraint-row weight below needs a non-zero x)
    x, p = precondition(rhs, np.zeros(m)) if guess is None else guess
    res_f, res_c, force_rel, worst, scale_f, scale_c = _residuals_and_scales(system, x, p)
    iterations = 0
    while worst > converged and iterations < max_iterations:
        weight = scale_f / scale_c  # constraint-row weight: the 2-norm bounds both relative residuals
        # a little below the target: the final check recomputes the residual from scratch
        target = 0.3 * converged * scale_f
        dx, dp, steps = _gmres_cycle(k, g, b, weight, precondition, np.concatenate([res_f, weight * res_c]), n,
                                     max_iterations - iterations, target)
        iterations += max(steps, 1)
        x, p = x + dx, p + dp
        res_f, res_c, force_rel, worst, scale_f, scale_c = _residuals_and_scales(system, x, p)
    return x, p, force_rel, worst, iterations


def _gmres_cycle(k, g, b, weight, precondition, r0, n, max_steps, target):
    """One GMRES cycle from the residual ``r0`` of the weighted bordered system: returns
    (dx, dp, steps) with (dx, dp) = Z y minimising ‖r0 − A Z y‖ over the Krylov space."""
    beta = float(np.linalg.norm(r0))
    size = len(r0)
    basis = np.empty((max_steps + 1, size))
    zx = np.empty((max_steps, n))
    zp = np.empty((max_steps, size - n))
    hess = np.zeros((max_steps + 1, max_steps))
    cs, sn = np.zeros(max_steps), np.zeros(max_steps)
    e = np.zeros(max_steps + 1)
    e[0] = beta
    basis[0] = r0 / beta if beta > 0 else r0
    steps = 0
    for j in range(max_steps):
        if abs(e[j]) <= target:
            break
        zx[j], dpj = precondition(basis[j, :n], basis[j, n:] / weight)
        zp[j] = dpj
        w = np.concatenate([k @ zx[j] + g @ dpj, weight * (b @ zx[j])])
        h = basis[: j + 1] @ w
        w -= h @ basis[: j + 1]
        h2 = basis[: j + 1] @ w
        w -= h2 @ basis[: j + 1]
        h += h2
        norm = float(np.linalg.norm(w))
        col = np.concatenate([h, [norm]])
        for i in range(j):  # the earlier Givens rotations
            col[i], col[i + 1] = cs[i] * col[i] + sn[i] * col[i + 1], -sn[i] * col[i] + cs[i] * col[i + 1]
        rho = float(np.hypot(col[j], col[j + 1]))
        cs[j], sn[j] = (col[j] / rho, col[j + 1] / rho) if rho > 0 else (1.0, 0.0)
        col[j], col[j + 1] = rho, 0.0
        hess[: j + 2, j] = col
        e[j], e[j + 1] = cs[j] * e[j], -sn[j] * e[j]
        steps = j + 1
        if norm == 0.0:  # the Krylov space is invariant: the solution is in it
            break
        basis[j + 1] = w / norm
    if steps == 0:
        return np.zeros(n), np.zeros(size - n), 0
    try:
        y = np.linalg.solve(np.triu(hess[:steps, :steps]), e[:steps])
    except np.linalg.LinAlgError:  # an exactly singular reduced system (a breakdown): its least-squares answer
        y = np.linalg.lstsq(np.triu(hess[:steps, :steps]), e[:steps], rcond=None)[0]
    return y @ zx[:steps], y @ zp[:steps], steps


def _extrapolated_guess(reuse, key):
    """Polynomial extrapolation of the last solutions of systems like this one (the solution of a
    slowly changing system changes smoothly): cubic 4z₃ − 6z₂ + 4z₁ − z₀ from four, quadratic
    3z₂ − 3z₁ + z₀ from three, linear 2z₁ − z₀ from two (measured at 2562 nodes: the quadratic 2–5
    fewer GMRES iterations than none; the cubic one about one fewer again after a refresh — 186
    against 190 iterations and 2 against 3 factorisations over 28 explicit furrow steps; bdf2 at
    642 nodes: 103 against 101, the same); or None."""
    sols = [s[1:] for s in reuse.get("solutions", []) if s[0] == key]
    if len(sols) >= 4:
        (x0, p0), (x1, p1), (x2, p2), (x3, p3) = sols[-4:]
        return 4.0 * x3 - 6.0 * x2 + 4.0 * x1 - x0, 4.0 * p3 - 6.0 * p2 + 4.0 * p1 - p0
    if len(sols) >= 3:
        (x0, p0), (x1, p1), (x2, p2) = sols[-3:]
        return 3.0 * (x2 - x1) + x0, 3.0 * (p2 - p1) + p0
    if len(sols) == 2:
        (x0, p0), (x1, p1) = sols
        return 2.0 * x1 - x0, 2.0 * p1 - p0
    return None


def _fresh_solution(builders, method, system, perm, refinements, tolerance, backend="superlu"):
    """Factorise (Schur-complement block elimination; bordered LU as the fallback) and refine."""
    try:
        lu, solve = builders[method](system, perm, backend=backend)
        x, p, residual, worst = _refined_solution(system, solve, refinements)
    except SingularSystem:
        worst = np.inf
    if not np.isfinite(worst) or worst > tolerance:
        lu, solve = builders[method](system, None, whole=True)
        x, p, residual, worst = _refined_solution(system, solve, refinements)
    return lu, solve, x, p, residual, worst


def default_backend(n_unknowns: int, trajectory: bool = True) -> str:
    """The sparse LU used when none is asked for (see :data:`BACKENDS`): SuperLU.

    PARDISO (optional ``pypardiso``) is opt-in, ``backend="pardiso"`` or the environment variable
    ``CORTEX_LU=pardiso``: measured 0.35–0.6× SuperLU's fresh factorisation from 642 nodes, but
    a whole furrow step with SuperLU + Krylov reuse costs the same within the noise at 2562
    nodes (0.14–0.16 s CPU both), and PARDISO crashed (segfault inside MKL) when one analysed
    handle served a cold solve and a trajectory in turn; so it is not the default.  Measured
    again after the nested-dissection and refresh tuning (``cortex bench scaling --solvers``,
    CPU mean per furrow step, load 7–9): PARDISO (fresh to 20000 unknowns, Krylov above) 0.8× of
    SuperLU + Krylov at 2562 nodes (59 against 73 ms) and 0.87× at 10242 (160 against 183 ms) —
    a real but modest gain, left opt-in for CI parity and the crash history."""
    forced = os.environ.get("CORTEX_LU", "").strip().lower()
    if forced:
        if forced not in BACKENDS:
            raise ValueError(f"CORTEX_LU must be one of {BACKENDS}, got {forced!r}")
        return forced
    return "superlu"


def solve_system(system, method: str = "collocation", refinements: int = 2, tolerance: float = 1e-9,
                 reuse: dict | None = None, backend: str | None = None):
    """Solve a :class:`cortex.assembly.LinearSystem`.

    Returns ``(x, p, info)``: unknowns (n,), multipliers (m,), and a dict with the relative
    residual of the force balance, the constraint residual, the LU fill and how the system was
    eliminated.  A solve that stays inaccurate after refinement (residual > ``tolerance``) is
    repeated with one pivoting LU of the whole bordered matrix; if that fails too,
    :class:`SingularSystem` (a ValueError) is raised.

    ``reuse``: a dict kept by the caller across the solves of one trajectory (same connectivity,
    slowly changing matrix).  The solver keeps the last factorisation in it and solves the next
    system by GMRES preconditioned with it (:func:`_krylov_solution`); a Krylov solve that does
    not reach :data:`KRYLOV_CONVERGED` within ``reuse.get("max_iterations",
    REUSE_MAX_ITERATIONS)`` iterations is discarded and the system factorised afresh — never a
    less accurate answer.  ``reuse["stats"]`` counts factorisations, Krylov solves, fallbacks,
    refreshes and the iterations of every Krylov solve.  ``reuse["krylov"]``: True/False forces
    the Krylov reuse on or off (default: on from :data:`REUSE_MIN_UNKNOWNS` unknowns).  Where it
    is on, the collocation system's factorisations are float32 SuperLU factors preconditioning
    GMRES to the same criterion (:data:`SINGLE_PRECISION`; ``reuse["single"]`` False keeps
    float64; ``info["precision"]`` says which; ``stats["single_iterations"]`` the GMRES iterations
    of those factorisation steps, ``stats["single_fallbacks"]`` how often float32 was given up).

    ``backend``: the sparse LU, one of :data:`BACKENDS` (default :func:`default_backend`);
    "pardiso" needs the optional ``pypardiso`` package and keeps its symbolic analysis on the
    mesh's ``topology_cache`` (once per trajectory).  The bordered fallback is always SuperLU.

    >>> from cortex import exact, icosphere
    >>> from cortex.assembly import assemble
    >>> from cortex.fit import Geometry
    >>> mesh = icosphere(162)
    >>> zeta, _, _ = exact.sphere_test_case(mesh.points, False, 1.0, 1.0, 0.0, 1, 1.0)
    >>> system = assemble(Geometry(mesh), zeta, 1.0, 1.0, 0.0, False)
    >>> reuse = {"krylov": True}
    >>> x0, _, _ = solve_system(system, reuse=reuse)  # float32 factors precondition GMRES
    >>> x1, _, info = solve_system(system, reuse=reuse)  # same matrix: a few iterations
    >>> reuse["stats"]["factorisations"], reuse["stats"]["krylov_solves"], info["precision"]
    (1, 1, 'single')
    >>> info["krylov_iterations"] <= 3 and bool(np.allclose(x0, x1, rtol=0, atol=1e-12 * np.abs(x0).max()))
    True
    >>> reuse = {"krylov": True, "single": False}  # float64 factors: the same matrix at once
    >>> _ = solve_system(system, reuse=reuse)
    >>> solve_system(system, reuse=reuse)[2]["krylov_iterations"] <= 1
    True
    """
    builders = {"collocation": _collocation_solver, "least-squares": _least_squares_solver}
    if method not in builders:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if backend is None:
        backend = (reuse or {}).get("backend") or default_backend(system.matrix.shape[0], reuse is not None)
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "pardiso" and not pardiso_available():
        raise ValueError("backend 'pardiso' needs the optional package pypardiso (pip install 'cortex[pardiso]')")
    reach = matrix_reach(method, getattr(system, "stencil_rings", 1))
    perm = dof_permutation(node_order(system.mesh, reach), system.dofs_per_node, system.has_moment,
                           getattr(system, "has_bulk_tension", False))
    t0 = time.perf_counter()
    stats = None
    mode, iterations, precision = "factorised", 0, "double"
    if reuse is not None:
        stats = reuse.setdefault("stats", _Counters())
        key = _reuse_key(system, method)
        previous = reuse.get("preconditioner")
        krylov = reuse.get("krylov", system.matrix.shape[0] >= REUSE_MIN_UNKNOWNS[backend])
        max_it = int(reuse.get("max_iterations", REUSE_MAX_ITERATIONS))
        refresh = int(reuse.get("refresh_iterations", REUSE_REFRESH_ITERATIONS))
        if (krylov and previous is not None and previous[0] == key and getattr(previous[1].lu, "valid", True)
                and not reuse.get("stale", False)):
            _, lu, precondition = previous
            x, p, residual, worst, iterations = _krylov_solution(system, precondition, max_it, KRYLOV_CONVERGED,
                                                                 _extrapolated_guess(reuse, key))
            if np.isfinite(worst) and worst <= KRYLOV_CONVERGED:
                mode = "krylov"
                stats["krylov_solves"] += 1
                stats["iterations"].append(iterations)
                if iterations > refresh:
                    reuse["stale"] = True  # the next solve refactorises
            else:
                stats["krylov_fallbacks"] += 1
        if (mode == "factorised" and krylov and method == "collocation" and backend == "superlu"
                and reuse.get("single", SINGLE_PRECISION)):
            single = _single_precision_solution(system, perm, max_it, refresh, _extrapolated_guess(reuse, key))
            if single is None:  # the float32 factors do not precondition these systems well: float64 from now on
                reuse["single"] = False
                stats["single_fallbacks"] += 1
            else:
                lu, solve, x, p, residual, worst, iterations = single
                precision = "single"
                stats["single_iterations"].append(iterations)
    if precision == "single":
        stats["factorisations"] += 1
        if reuse.pop("stale", False):
            stats["refreshes"] += 1
        reuse["preconditioner"] = (_reuse_key(system, method), lu, solve)
    elif mode == "factorised":
        lu, solve, x, p, residual, worst = _fresh_solution(builders, method, system, perm, refinements, tolerance,
                                                           backend)
        if stats is not None:
            stats["factorisations"] += 1
            if reuse.pop("stale", False):
                stats["refreshes"] += 1
            if np.isfinite(worst) and worst <= tolerance:
                reuse["preconditioner"] = (_reuse_key(system, method), lu, solve)
    t_solve = time.perf_counter() - t0
    if not np.isfinite(worst) or worst > tolerance:
        if reuse is not None:
            reuse.pop("preconditioner", None)
        raise SingularSystem(f"the linear solve did not converge (relative residual {worst:.2e})")
    if reuse is not None:  # the last four solutions, for the next initial guess
        reuse["solutions"] = [s for s in reuse.get("solutions", []) if s[0] == _reuse_key(system, method)][-3:]
        reuse["solutions"].append((_reuse_key(system, method), x, p))
    info = {
        "residual": residual,
        "constraint_residual": float(np.max(np.abs(system.constraints @ x - system.constraint_values), initial=0.0)),
        "linear_solve": t_solve,
        "lu_fill": lu.fill,
        "pivoting": lu.pivoting,
        "elimination": "bordered" if lu.whole else "schur",
        "reuse": mode,
        "backend": "superlu" if lu.whole else backend,
        "krylov_iterations": int(iterations),
        "precision": "single" if getattr(lu.lu, "dtype", None) == np.float32 else "double",  # of the factors used
    }
    return x, p, info


def _single_precision_solution(system, perm, max_iterations: int, refresh: int, guess=None):
    """The fresh solve of a trajectory's (re)factorisation step in single precision: the bordered
    solver of the collocation system with float32 SuperLU factors of K, used as the preconditioner
    of GMRES on the float64 system (:func:`_krylov_solution`) to :data:`SINGLE_CONVERGED` (a tenth
    of the Krylov solves' criterion).  Returns (solver, solve, x, p, force residual, worst residual,
    iterations), or None where the float32 factors fail or precondition worse than an aged
    factorisation (not converged within ``max_iterations``, or more than ``refresh`` iterations:
    the next step would refactorise anyway)."""
    with np.errstate(over="ignore", invalid="ignore"):  # a float32 overflow shows as a non-finite residual
        try:
            lu, solve = _collocation_solver(system, perm, dtype=np.float32)
        except SingularSystem:
            return None
        x, p, residual, worst, iterations = _krylov_solution(system, solve, max_iterations, SINGLE_CONVERGED, guess)
    if not (np.isfinite(worst) and worst <= SINGLE_CONVERGED) or iterations > refresh:
        return None
    return lu, solve, x, p, residual, worst, iterations
