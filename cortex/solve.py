"""Constrained sparse solve of the discrete force balance (MODEL.md §4, "Solve").

The system is K x + G p = b, B x = 0, with K sparse (1-ring stencil) and a handful of dense
multiplier columns G and constraint rows B.  Factorising the bordered matrix in one sparse LU
would ruin the fill-in, so K alone is factorised and the multipliers come from the small
Schur complement S = B K⁻¹ G.  K itself is non-singular but has near-null rigid modes (the
multipliers pin them), so each solve is followed by iterative refinement on the full bordered
system.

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


def _factorise(matrix: sp.spmatrix):
    try:
        return spla.splu(sp.csc_matrix(matrix), permc_spec="COLAMD")
    except RuntimeError as exc:  # "Factor is exactly singular"
        raise np.linalg.LinAlgError(f"the discrete force balance is singular ({exc})") from exc


def _bordered_solver(lu, g: np.ndarray, b: np.ndarray):
    """Solver of [[K, G], [B, 0]] [x; p] = [f; c] given an LU of K."""
    kg = lu.solve(g) if g.shape[1] else np.zeros_like(g)
    schur = b @ kg
    if g.shape[1]:
        cond = np.linalg.cond(schur)
        if not np.isfinite(cond) or cond > 1e14:
            raise np.linalg.LinAlgError(f"constraint Schur complement is singular (cond {cond:.2e})")

    def solve(f, c):
        y = lu.solve(f)
        if not g.shape[1]:
            return y, np.zeros(0)
        p = np.linalg.solve(schur, b @ y - c)
        return y - kg @ p, p

    return solve


def solve_system(system, method: str = "collocation", refinements: int = 2):
    """Solve a :class:`cortex.assembly.LinearSystem`.

    Returns ``(x, p, info)``: unknowns (n,), multipliers (m,), and a dict with the relative
    residual of the force balance, the constraint residual and the factorisation time.
    """
    k, g, b, rhs = system.matrix, system.multipliers, system.constraints, system.rhs
    t0 = time.perf_counter()
    if method == "collocation":
        solve = _bordered_solver(_factorise(k), g, b)

        def correction(rf, rc):
            return solve(rf, rc)

    elif method == "least-squares":
        w = system.row_weights
        kt_w = (k.T.multiply(w)).tocsc()
        normal = (kt_w @ k).tocsc()
        # Unknowns (x, p) with the multiplier columns in the residual; B x = 0 by multipliers μ.
        # Normal equations:  KᵀWK x + KᵀWG p + Bᵀμ = KᵀW f,  GᵀWK x + GᵀWG p = GᵀW f,  B x = 0.
        kt_w_g = kt_w @ g
        m = g.shape[1]
        lu = _factorise(normal)
        border_cols = np.hstack([kt_w_g, b.T])  # (n, 2m)
        border_rows = np.vstack([kt_w_g.T, b])  # (2m, n)
        corner = np.zeros((2 * m, 2 * m))
        corner[:m, :m] = -(g.T * w) @ g
        # [[N, C], [R, D]] with D ≠ 0: Schur S = R N⁻¹ C − D.
        n_inv_c = lu.solve(border_cols) if m else border_cols
        schur = border_rows @ n_inv_c + corner

        def correction(rf, rc):
            top = kt_w @ rf
            extra = np.concatenate([(g.T * w) @ rf, rc]) if m else np.zeros(0)
            y = lu.solve(top)
            if not m:
                return y, np.zeros(0)
            q = np.linalg.solve(schur, border_rows @ y - extra)
            return y - n_inv_c @ q, q[:m]

    else:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    t_factor = time.perf_counter() - t0

    x, p = correction(rhs, np.zeros(b.shape[0]))
    for _ in range(refinements):
        rf = rhs - k @ x - g @ p
        rc = -(b @ x)
        dx, dp = correction(rf, rc)
        x, p = x + dx, p + dp
    res_force = rhs - k @ x - g @ p
    scale = max(np.linalg.norm(rhs), np.linalg.norm(k @ x), np.finfo(float).tiny)
    info = {
        "residual": float(np.linalg.norm(res_force) / scale),
        "constraint_residual": float(np.max(np.abs(b @ x), initial=0.0)),
        "factorisation": t_factor,
    }
    return x, p, info
