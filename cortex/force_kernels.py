"""Compiled kernels of the force coefficients and the deformable velocity block (optional:
numba), with the numpy code of :func:`cortex.forces.force_coefficients` and
:func:`cortex.assembly.velocity_block` as the fallback.

The numpy code evaluates the tensor contractions of MODEL.md §2 as batched products of 2 × 2 and
2 × 3 blocks, ~40 numpy calls on (N, …) arrays whose per-call cost dominates (2562 nodes: ~8 ms
a step). The kernels are the same sums node by node (:mod:`cortex._forces_compiled`); the results
equal the numpy code's to round-off (``tests/test_force_kernels.py``). The chart calculus they
read (∂g, ∂g⁻¹, ∂C, C^αβ, ∂C^αβ: :class:`cortex.fit.Geometry`'s cached properties) is compiled
with the fits, :func:`cortex.fit_kernels.chart_derivatives`. Switched by
:mod:`cortex.compiled` (numba installed, ``CORTEX_NUMBA`` not 0), and used from :data:`MIN_NODES`
nodes.
"""

from __future__ import annotations

import numpy as np

from cortex import compiled

__all__ = ["force_coefficients", "velocity_block", "MIN_NODES"]

#: meshes below this many nodes take the numpy path (:data:`cortex.compiled.MIN_NODES`, shared with
#: the fit kernels)
MIN_NODES = compiled.MIN_NODES


def _kernel(n_nodes: int):
    return compiled.load("cortex._forces_compiled") if n_nodes >= MIN_NODES else None


def force_coefficients(geo, eta_s: float, eta_b: float):
    """(vt, vn, moment, zeta) of :class:`cortex.forces.ForceCoefficients` from the compiled kernel,
    or None when it is not available (the caller takes the numpy path)."""
    kernel = _kernel(geo.n_nodes)
    if kernel is None:
        return None
    cup, dcup = geo.raised_curvature
    f64 = np.ascontiguousarray
    return kernel.force_coefficients(
        f64(geo.tangents), f64(geo.second), f64(geo.normal), f64(geo.inv_metric), f64(geo.inv_metric_derivative),
        f64(geo.log_area_gradient), f64(geo.curvature), f64(geo.curvature_derivative), f64(cup), f64(dcup),
        f64(geo.normal_derivative), float(eta_s), float(eta_b) - float(eta_s))


def velocity_block(coeffs, weights, normal_s):
    """The deformable shell's velocity blocks (N, S, 3, 3) (:func:`cortex.assembly.velocity_block`
    with Cartesian unknowns) from the compiled kernel, or None when it is not available."""
    kernel = _kernel(weights.shape[0])
    if kernel is None:
        return None
    f64 = np.ascontiguousarray
    return kernel.velocity_block(f64(coeffs.vt), f64(coeffs.vn), f64(weights), f64(normal_s))
