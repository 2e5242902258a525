"""Compiled kernels of the 1D step (optional: numba), with the numpy code as the fallback.

The explicit furrow step spent most of its time in numpy calls on arrays of a few hundred
points (issue 10: ~1000 calls per step). The loops that carried most of them are compiled here,
each the same formulas in the same order as the numpy code it replaces (the results equal to
round-off: spline derivatives are summed in Horner's order, products of 6 x 6 blocks and sums
over points in loop order):

* the geometry and the deformable-shell coefficients of a collocation system at its ~4n points
  (nodes, midpoints, two Lobatto points per interval): the parity-spline evaluation with the
  exact odd/even part within three knot spacings of the pole (ParitySpline.evaluate),
  Shape.geometry and ode.deformable_coefficients with the pole limits;
* the collocation matrix in LAPACK band storage and the interval sources of the back-substitution
  (CollocationSystem._factor_only / _back_substitute; the LU itself stays LAPACK's dgbtrf/dgbtrs);
* the rms residual estimate and the equation residual of a solution;
* the arc lengths of the two moved curves and Newton's arc-length inversion of advance_shape;
* the volume and area of a shape (the per-step diagnostics, the volume correction's target).

numba is used when it is installed (``pip install -e ".[fast]"``) and ``CORTEX_NUMBA`` is not
``0``; it is imported, and the kernels loaded from numba's on-disk cache (compiled on the very
first use, ~10 s once), on the first call only: about 0.3-0.5 s of start-up per process. Without
it every caller takes the numpy path, with the same results to round-off and about 1.2 ms more
per step of the dt = 1e-3 furrow run.
"""

from __future__ import annotations

import numpy as np

from cortex import compiled

__all__ = ["available", "deformable_geometry_coefficients", "band_matrix", "interval_sources", "rms_residuals",
           "equation_residual", "moved_arc_lengths", "newton_labels", "volume_and_area", "spline_values"]

_STATE = {"checked": False, "kernel": None}


def available() -> bool:
    """Whether the compiled kernels are used (numba importable and CORTEX_NUMBA != "0")."""
    return _kernel() is not None


def _kernel():
    if not _STATE["checked"]:
        _STATE["checked"] = True
        _STATE["kernel"] = _compile() if compiled.load("cortex.axisym._compiled") is not None else None
    return _STATE["kernel"]


def deformable_geometry_coefficients(s, spacing, n_intervals, xz_poly, zeta_poly, pole_zone, visc):
    """Geometry and deformable-shell coefficients (6 states, without V) at the points s, or None
    when the kernel is not available.

    Parameters: s (m,) in [0, L_h]; the knot spacing and N of the splines; xz_poly (N + 4, 6, 2)
    and zeta_poly (N + 4, 6) the interval polynomials of the shape's (x, z) spline and of the
    active tension (ParitySpline._polynomials); pole_zone = 3 spacings; visc: Viscosities.

    Returns (A (m, 6, 6), b (m, 6), d (m, 6), flux (m,), zeta (m,), geometry dict) as
    CollocationSystem._coefficients (before the Geometry is built).
    """
    kernels = _kernel()
    if kernels is None:
        return None
    m = s.size
    A = np.zeros((m, 6, 6))
    b = np.zeros((m, 6))
    d = np.zeros((m, 6))
    out = np.empty((11, m))  # flux, zeta, x, z, jac, cos, sin, c1, c2, dH, c
    kernels["coefficients"](s, float(spacing), int(n_intervals), xz_poly, zeta_poly, float(pole_zone), visc.e,
                            visc.r, visc.K, visc.eta_b, visc.eta_cb, A, b, d, out)
    flux, zeta, x, z, jac, cos_psi, sin_psi, c1, c2, dH, c = out
    geometry = dict(s=s, x=x, z=z, jac=jac, cos_psi=cos_psi, sin_psi=sin_psi, c1=c1, c2=c2, dH=dH, c=c,
                    pole=s <= 0.0)
    return A, b, d, flux, zeta, geometry


def band_matrix(a_nodes, a_mid, h, kl, ku, p, bc_rows, bc_cols):
    """The collocation matrix in LAPACK band storage (2 kl + ku + 1, k n), as
    CollocationSystem._factor_only assembles it; None without the kernels."""
    kernels = _kernel()
    if kernels is None:
        return None
    n, k = a_nodes.shape[0], a_nodes.shape[1]
    ab = np.zeros((2 * kl + ku + 1, k * n), order="F")  # LAPACK's layout: dgbtrf works in place
    kernels["band"](a_nodes, a_mid, h, kl, ku, p, bc_rows, bc_cols, ab)
    return ab


def interval_sources(a_mid, b_nodes, b_mid, h, p):
    """Right-hand sides (k n, c) of the collocation equations for sources b (n, k, c), b_mid
    (n-1, k, c), as CollocationSystem._back_substitute; None without the kernels."""
    kernels = _kernel()
    if kernels is None:
        return None
    n, k, c = b_nodes.shape
    rhs = np.zeros((k * n, c), order="F")
    kernels["sources"](a_mid, b_nodes, b_mid, h, p, rhs)
    return rhs


def rms_residuals(y, f, h, a, b, d, flux, scale, rows, weights):
    """CollocationSystem.rms_residuals (the two Lobatto blocks a, b, d, flux of 2 (n-1) points;
    d, flux None for a fixed shape); None without the kernels."""
    kernels = _kernel()
    if kernels is None:
        return None
    m = h.size
    out = np.empty(m)
    k = a.shape[1]
    deformable = d is not None
    kernels["rms"](y, f, h, a, b, d if deformable else np.zeros((1, k)), flux if deformable else np.zeros(1),
                   float(scale), int(rows), deformable, weights, out)
    return out


def equation_residual(y, f, h, a_mid, b_mid, d_mid, k):
    """CollocationSystem.equation_residual; None without the kernels."""
    kernels = _kernel()
    if kernels is None:
        return None
    deformable = d_mid is not None
    return float(kernels["equation"](y, f, h, a_mid, b_mid, d_mid if deformable else np.zeros((1, k)), int(k),
                                     deformable))


def moved_arc_lengths(curves, nodes, weights):
    """Cumulative arc lengths (N + 1, 2) at the knots of the two curves of advance_shape's spline
    (columns x_l, x_e, z_l, z_e), 6-point Gauss per interval; None without the kernels."""
    kernels = _kernel()
    if kernels is None:
        return None
    out = np.empty((curves._n + 1, 2))
    kernels["arc"](curves._polynomials, curves.spacing, curves._n, curves._pole_zone, nodes, weights, out)
    return out


def newton_labels(spline, lab, targets, ratio, tol, max_iter, lower, upper):
    """Newton's iteration of invert_arc_length in place (see _compiled.newton_labels); None without
    the kernels, else the iteration count (0: continue with numpy, -1: non-finite)."""
    kernels = _kernel()
    if kernels is None:
        return None
    return int(kernels["newton"](spline._polynomials, spline.spacing, spline._pole_zone, lab, targets,
                                 np.ascontiguousarray(ratio, dtype=float), float(tol), int(max_iter), float(lower),
                                 float(upper)))


def volume_and_area(spline, nodes, weights):
    """(volume, area) of a shape's (x, z) spline by 6-point Gauss per knot interval, as
    cortex.axisym.model.volume_and_area; None without the kernels."""
    kernels = _kernel()
    if kernels is None:
        return None
    volume, area = kernels["volume"](spline._polynomials, spline.spacing, spline._n, spline._pole_zone, nodes, weights)
    return float(volume), float(area)


def spline_values(spline, s, columns=None):
    """ParitySpline.values_at (s in [-h, L_h + h]); None without the kernels."""
    kernels = _kernel()
    if kernels is None:
        return None
    poly = spline._polynomials
    if poly.ndim == 2:
        poly = poly[:, :, None]
        columns = np.zeros(s.size, dtype=np.intp)
        pole = np.full(s.size, float(spline.pole))
    else:
        pole = np.broadcast_to(np.asarray(spline.pole, dtype=float), (poly.shape[2],))[columns]
    out = np.empty(s.size)
    kernels["values"](poly, s, columns, pole, spline.spacing, spline._pole_zone, out)
    return out


def _compile():
    from . import _compiled

    return {"coefficients": _compiled.coefficients, "band": _compiled.band, "sources": _compiled.sources,
            "rms": _compiled.rms, "equation": _compiled.equation, "arc": _compiled.arc_lengths,
            "newton": _compiled.newton_labels, "volume": _compiled.volume_area, "values": _compiled.values_at}
