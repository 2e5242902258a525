"""Axisymmetric (1D) reference solver of the active viscous cortex (seed S4).

The shape is a meridian (x(s), z(s)) of an up-down symmetric axisymmetric
surface, solved on the half 0 <= s <= L/2 from the pole to the equator.

* :func:`solve_flow` — one instantaneous flow (deformable or fixed shape): the linear
  banded Lobatto IIIA collocation (:mod:`cortex.axisym.collocation`, default) or
  scipy's solve_bvp on the same discretisation (``method="solve_bvp"``),
* :func:`simulate` — the furrow time evolution on the generic simulation layer, returning
  an xarray Dataset; integrators ``explicit-euler`` (the paper's rule),
  ``linearly-implicit`` and ``rosenbrock2`` (:mod:`cortex.axisym.integrators`,
  :mod:`cortex.axisym.stepping`),
* :class:`~cortex.axisym.model.AxisymmetricModel` — the model as ``cortex.simulate`` runs it
  (``model: axisymmetric``),
* :func:`sphere`, :func:`shape_from_samples`, :class:`Shape` — the meridian.

Derivation: :mod:`cortex.axisym.ode` and ``shared/design/AXISYM.md``.
"""

from .shape import Shape, shape_from_samples, sphere
from .solve import FlowSolution, SolveError, solve_flow

__all__ = ["Shape", "sphere", "shape_from_samples", "FlowSolution", "SolveError", "solve_flow", "simulate"]


def __getattr__(name):
    if name == "simulate":
        from .evolve import simulate

        return simulate
    raise AttributeError(f"module 'cortex.axisym' has no attribute {name!r}")
