"""Compiled kernels of the 3D local surface fits (optional: numba), with the numpy code of
:mod:`cortex.fit` as the fallback.

The fits are numpy calls on (N, K+1, …) stacks of tiny matrices (5 × 5 normal matrices of the
quadratic 1-ring fit, 14 × 14 of the quartic 2-ring fit), where the cost of each call, not the
arithmetic, dominated (issue 10: the geometry was ~14 ms of the ~65 ms warm 2562-node furrow
step).  The kernels here loop over nodes, each node the formulas of the numpy code it replaces:

* :func:`fit_surface` — :func:`cortex.fit.fit_surface` after the stencils (the stencil scale,
  the frames, the first pass's slope, the chart normal, the checked second fit and its shape);
* :func:`fit_weights` — :func:`cortex.fit.fit_weights` (normal matrices, equilibrated condition
  numbers, the fallback of degrees 3 and 4, the singular check, the inverse rows, the weights);
* :func:`slopes` — the first pass's fitted slope (:func:`cortex.fit._slope_from_local`);
* :func:`chart_geometry` — :class:`cortex.fit.Geometry`'s chart quantities after the fit
  (tangents, metric, curvature, H, the Cartesian curvature tensor …), :func:`folded_faces` —
  :func:`cortex.fit.check_not_folded`'s test;
* :func:`chart_derivatives` (∂g, ∂g⁻¹, ∂C, C^αβ, ∂C^αβ), :func:`christoffel`,
  :func:`mean_curvature_gradient`, :func:`tangent_frames` — Geometry's cached properties of the
  force balance.

The results equal the numpy path's to round-off (the sums in another order, the normal matrices
factored by Cholesky instead of LU; the equilibrated condition numbers from the Householder
tridiagonal form and Laguerre's iteration for its extreme eigenvalues, as backward stable as
LAPACK's eigvalsh: to ~eps × condition, 3e-15 on the icospheres' quadratic fits, 5e-11 at the
quartic furrow's 5e5).  Measured on the warm 2562-node furrow step (CPU, load ~2.5): the
geometry 14.5 → 4.4 ms.  Wherever a node
needs the numpy path's decision — a singular stencil, a zero pivot, a non-finite result — the
kernel reports it and its caller takes the numpy path for the whole call, so errors and their
messages are the numpy path's own (:func:`fit_weights` raises the singular-fit error itself,
with the same nodes and message).

numba is used when it is installed (``pip install -e ".[fast]"``) and ``CORTEX_NUMBA`` is not
``0`` (:mod:`cortex.compiled`), from :data:`MIN_NODES` nodes; the kernels are loaded from numba's
on-disk cache on the first call.  Otherwise every function here returns None and the caller
takes its numpy path.
"""

from __future__ import annotations

from math import factorial

import numpy as np

from cortex import compiled

__all__ = ["available", "chart_derivatives", "chart_geometry", "christoffel", "fit_surface", "fit_weights",
           "folded_faces", "mean_curvature_gradient", "slopes", "tangent_frames", "used"]

_STATE = {"checked": False, "kernel": None}
MAX_DEGREE = 4


def available() -> bool:
    """Whether the compiled kernels are used (numba importable and CORTEX_NUMBA not off; from
    :data:`MIN_NODES` nodes)."""
    return _module() is not None


#: calls on fewer nodes (rows) take the numpy path (:data:`cortex.compiled.MIN_NODES`)
MIN_NODES = compiled.MIN_NODES


def _module():
    if not _STATE["checked"]:
        _STATE["checked"] = True
        _STATE["kernel"] = compiled.load("cortex._fit_compiled")
    return _STATE["kernel"]


def _kernel(n_nodes: int):
    """The compiled module for a call on ``n_nodes`` nodes, or None (numpy path)."""
    return _module() if n_nodes >= MIN_NODES else None


def used(n_nodes: int) -> bool:
    """Whether a call on ``n_nodes`` nodes takes the compiled kernels."""
    return _kernel(n_nodes) is not None


def _tables():
    """The exponents (i, j) of fit.monomial_exponents(4) and their factors 1 / (i! j!) (every
    lower degree's basis is a prefix)."""
    from cortex.fit import monomial_exponents

    exps = monomial_exponents(MAX_DEGREE)
    exp_i = np.array([i for i, _ in exps], dtype=np.int64)
    exp_j = np.array([j for _, j in exps], dtype=np.int64)
    coef = np.array([1.0 / (factorial(i) * factorial(j)) for i, j in exps])
    return exp_i, exp_j, coef


_TABLES: list = []


def _exponents():
    if not _TABLES:
        _TABLES.append(_tables())
    return _TABLES[0]


def _constants():
    from cortex import fit

    return int(fit.FALLBACK_DEGREE), float(fit.FALLBACK_CONDITION), float(fit.SINGULAR)


def fit_weights(local, mask, scale, degree, check, nodes):
    """(weights, condition, degrees) of :func:`cortex.fit.fit_weights`, or None without the
    kernels or where a node needs the numpy path (then the caller recomputes the call)."""
    kernel = _kernel(local.shape[0])
    if kernel is None:
        return None
    from cortex.fit import N_DERIV, _raise_singular

    n, width = local.shape[0], local.shape[1]
    weights = np.empty((n, N_DERIV, width))  # every entry written
    condition = np.empty(n)
    degrees = np.full(n, degree, dtype=np.int64)
    status = np.empty(n, dtype=np.int8)
    fallback, threshold, singular = _constants()
    kernel.fit_weights(local, np.ascontiguousarray(mask, dtype=bool), np.ascontiguousarray(scale, dtype=float),
                       int(degree), fallback, threshold, singular, bool(check), *_exponents(), weights, condition,
                       degrees, status)
    if np.any(status == kernel.FAILED):
        return None
    if np.any(status == kernel.SINGULAR):
        _raise_singular(2, nodes[status == kernel.SINGULAR], 5)
    if not check and degree == 2:
        condition = None
    return weights, condition, degrees


def slopes(local, mask, scale, degree):
    """The first pass's (N, 6) slope array of :func:`cortex.fit._slope_from_local`, or None
    without the kernels or where a node fails (the caller takes the numpy path)."""
    kernel = _kernel(local.shape[0])
    if kernel is None:
        return None
    fallback, threshold, _ = _constants()
    shape = np.empty((local.shape[0], 6))
    ok = kernel.slopes(local, np.ascontiguousarray(mask, dtype=bool), np.ascontiguousarray(scale, dtype=float),
                       int(degree), fallback, threshold, *_exponents(), shape)
    return shape if ok else None


def fit_surface(points, stencil, mask, normals, reference, degree, realign):
    """(frame, weights, condition, degrees, shape) of :func:`cortex.fit.fit_surface` from the
    stencils and reference directions, or None without the kernels or where a node needs the
    numpy path (a singular or failed fit: the caller recomputes it, and raises its errors)."""
    kernel = _kernel(stencil.shape[0])
    if kernel is None:
        return None
    n, width = stencil.shape
    frame = np.empty((n, 3, 3))
    weights = np.empty((n, 6, width))  # every entry written
    condition = np.empty(n)
    degrees = np.full(n, degree, dtype=np.int64)
    shape = np.empty((n, 6))
    status = np.empty(n, dtype=np.int8)
    fallback, threshold, singular = _constants()
    kernel.fit_surface(np.ascontiguousarray(points, dtype=float), np.ascontiguousarray(stencil, dtype=np.int64),
                       np.ascontiguousarray(mask, dtype=bool), np.ascontiguousarray(normals, dtype=float),
                       np.ascontiguousarray(reference, dtype=float), int(degree), bool(realign), fallback, threshold,
                       singular, *_exponents(), frame, weights, condition, degrees, shape, status)
    if np.any(status != kernel.OK):
        return None
    return frame, weights, condition, degrees, shape


def chart_geometry(frame, shape):
    """(tangents, second, normal, metric, inv_metric, curvature, mean_curvature, dual_tangents,
    curvature_tensor) of :class:`cortex.fit.Geometry` from a fit's frames and shapes, or None
    without the kernels."""
    kernel = _kernel(frame.shape[0])
    if kernel is None:
        return None
    n = frame.shape[0]
    out = (np.empty((n, 2, 3)), np.empty((n, 2, 2, 3)), np.empty((n, 3)), np.empty((n, 2, 2)), np.empty((n, 2, 2)),
           np.empty((n, 2, 2)), np.empty(n), np.empty((n, 2, 3)), np.empty((n, 3, 3)))
    kernel.chart_geometry(np.ascontiguousarray(frame, dtype=float), np.ascontiguousarray(shape, dtype=float), *out)
    return out


def folded_faces(mesh):
    """The faces :func:`cortex.fit.check_not_folded` refuses (ascending), or None without the
    kernels."""
    kernel = _kernel(mesh.n_nodes)
    if kernel is None:
        return None
    faces = mesh.faces
    out = np.empty(faces.shape[0], dtype=np.int64)
    count = kernel.folded_faces(np.ascontiguousarray(mesh.vertex_normals, dtype=float),
                                np.ascontiguousarray(faces, dtype=np.int64),
                                np.ascontiguousarray(mesh.face_normals, dtype=float), out)
    return out[:count]


def christoffel(dual_tangents, second):
    """:attr:`cortex.fit.Geometry.christoffel` (N, γ, α, β), or None without the kernels."""
    kernel = _kernel(dual_tangents.shape[0])
    if kernel is None:
        return None
    out = np.empty((dual_tangents.shape[0], 2, 2, 2))
    kernel.christoffel(dual_tangents, second, out)
    return out


def mean_curvature_gradient(weights, stencil, mean_curvature, inv_metric, tangents):
    """:attr:`cortex.fit.Geometry.mean_curvature_gradient` (N, 3), or None without the kernels."""
    kernel = _kernel(stencil.shape[0])
    if kernel is None:
        return None
    out = np.empty((stencil.shape[0], 3))
    kernel.mean_curvature_gradient(weights, np.ascontiguousarray(stencil, dtype=np.int64), mean_curvature,
                                   inv_metric, tangents, out)
    return out


def tangent_frames(normal, tangents):
    """(:attr:`~cortex.fit.Geometry.tangent_projectors` (N, 3, 3),
    :attr:`~cortex.fit.Geometry.tangent_basis` (N, 2, 3)), or None without the kernels."""
    kernel = _kernel(normal.shape[0])
    if kernel is None:
        return None
    n = normal.shape[0]
    projectors, basis = np.empty((n, 3, 3)), np.empty((n, 2, 3))
    kernel.tangent_frames(normal, tangents, projectors, basis)
    return projectors, basis


def chart_derivatives(tangents, second, inv_metric, curvature, curvature_tensor, dcart):
    """(∂_γ g_ab, ∂_γ g^ab, ∂_γ C_ab, C^ab, ∂_γ C^ab) of :class:`cortex.fit.Geometry` from its chart
    quantities and the stencil's chart gradient ``dcart`` (N, 2, 3, 3) of the Cartesian curvature
    tensor, or None without the kernels."""
    kernel = _kernel(tangents.shape[0])
    if kernel is None:
        return None
    f64 = np.ascontiguousarray
    return kernel.chart_derivatives(f64(tangents), f64(second), f64(inv_metric), f64(curvature),
                                    f64(curvature_tensor), f64(dcart))
