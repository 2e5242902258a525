"""Time integrators of the axisymmetric model: ``step(model, state, dt, previous) -> (solution_at_t, new_state)``.

* ``explicit-euler`` — the paper's rule (S4.9, S4.10; :func:`cortex.axisym.update.advance_shape`);
  first order, stable up to dt ~ 1.5e-3 on the zeta_hat = 9 furrow.
* ``linearly-implicit`` — one linearly implicit Euler step in normal-motion labels: the
  normal balance at the shape moved by dt v n, linearised at the current tensions
  (:mod:`cortex.axisym.stepping`); first order, no grid-scale step limit.
* ``rosenbrock2`` — the two-stage Rosenbrock-W scheme ROS2 on the same operator;
  second order in shape and volume, L-stable for the exact Jacobian; with an
  embedded first-order error estimate (``new_state.carry["error"]``, in R).

``solution_at_t`` is always the flow on ``state`` itself (the diagnostics of time t);
``previous`` is the previous step's solution (a warm start for solve_bvp).
All raise ValueError for an invalid moved shape and SolveError for a failed solve.
"""

from __future__ import annotations

import numpy as np

from .collocation import CollocationSystem
from .model import AxisymmetricModel, Solution, State
from .stepping import (ROS2_GAMMA, advected, characteristic_shift, frozen_tensions, knot_rates, normal_force_rhs,
                       normal_force_shift, reparametrise)
from .shape import Shape

__all__ = ["INTEGRATORS", "explicit_euler", "linearly_implicit", "rosenbrock2", "ORDERS"]


def explicit_euler(model: AxisymmetricModel, state: State, dt: float, previous: Solution | None = None):
    """The paper's explicit Euler step (S4.9, S4.10)."""
    solution = model.solve(state, model.build(state), previous)
    return solution, model.advance(state, solution, dt)


def _linear_solution(model: AxisymmetricModel, state: State, previous: Solution | None) -> Solution:
    if model.bvp_method != "linear":
        raise ValueError(f"solver.bvp_method: the implicit integrators need the linear collocation solve, "
                         f"got {model.bvp_method!r}")
    return model.solve(state, model.build(state), previous)


def _labelled_values(state: State) -> np.ndarray:
    """(x, z) at the knots, array (2, N + 1)."""
    return np.stack([state.shape.x, state.shape.z])


def _finish(model: AxisymmetricModel, state: State, solution: Solution, values: np.ndarray, zeta: np.ndarray,
            dt: float, **carry) -> State:
    """Re-parametrise the moved labelled shape (with the optional volume correction) into the new state."""
    shape, zeta = reparametrise(values[0], values[1], zeta, state.shape.half_length)
    if model.volume_correction:
        shape, zeta = model.corrected(shape, zeta)
    return model.next_state(state, shape, zeta, solution, dt, **carry)


def _stage_system(model: AxisymmetricModel, base: CollocationSystem, values: np.ndarray,
                  zeta: np.ndarray) -> CollocationSystem:
    """The collocation system on the stage shape (x, z) and tension given at the base labels (base mesh)."""
    shape = Shape(values[0], values[1], base.shape.half_length)
    return CollocationSystem(shape, model.zeta_spline(shape, zeta), model.visc, base.mesh, lobatto=False)


def linearly_implicit(model: AxisymmetricModel, state: State, dt: float, previous: Solution | None = None,
                      theta: float = 1.0):
    """Linearly implicit theta step: k = (I - theta dt W)^{-1} F(U^n), U^{n+1} = U^n + dt k.

    theta = 1: linearly implicit Euler (first order, damping); theta = 1/2 is the
    linearised midpoint rule (second order only where W is the whole Jacobian).
    """
    solution = _linear_solution(model, state, previous)
    system = solution.flow.system
    y0, f0 = solution.flow.nodal
    tensions = frozen_tensions(system, y0, f0)
    factors = system.factor(normal_force_shift(system, tensions, theta * dt))
    y1, f1 = system.solve_factored(factors)
    k = knot_rates(system, y1, f1)
    a0 = knot_rates(system, y0, f0)[2]
    zeta = advected(state.zeta, state.shape.half_length, dt * a0)
    return solution, _finish(model, state, solution, _labelled_values(state) + dt * k[:2], zeta, dt)


def rosenbrock2(model: AxisymmetricModel, state: State, dt: float, previous: Solution | None = None):
    """One ROS2 step (Verwer et al. 1999), gamma = 1 + 1/sqrt(2), W the normal-force Jacobian.

    new_state.carry["error"]: the embedded estimate max |dt/2 (k1 + k2)| of the shape (R).
    """
    solution = _linear_solution(model, state, previous)
    system = solution.flow.system
    y0, f0 = solution.flow.nodal
    geom = system.shape.geometry(system.shape.s)
    gdt = ROS2_GAMMA * dt
    half_length = state.shape.half_length
    tensions = frozen_tensions(system, y0, f0)
    factors = system.factor(normal_force_shift(system, tensions, gdt))
    # stage 1: (I - gamma dt W) k1 = F(U^n)  <=>  the BVP with the force at X + gamma dt k1 (linearised)
    y1, f1 = system.solve_factored(factors)
    k1 = knot_rates(system, y1, f1, geom)[:2]
    a0 = knot_rates(system, y0, f0, geom)[2]
    u0 = _labelled_values(state)
    # stage 2: (I - gamma dt W) k2 = F(U^n + dt k1) - 2 k1, zeta at the stage predicted semi-Lagrangian
    stage = _stage_system(model, system, u0 + dt * k1, advected(state.zeta, half_length, dt * a0))
    ys, fs = stage.solve()
    rates = knot_rates(stage, ys, fs)
    r = rates[:2] - 2.0 * k1
    r_normal = r[0] * geom.sin_psi - r[1] * geom.cos_psi
    b_nodes, b_mid = normal_force_rhs(system, tensions, r_normal)
    yz, fz = system.solve_factored(factors, b_nodes, b_mid)
    k2 = r + gdt * knot_rates(system, yz, fz, geom)[:2]
    error = 0.5 * dt * (k1 + k2)
    err = float(np.max(np.abs(error)))
    zeta = advected(state.zeta, half_length, characteristic_shift(a0, rates[2], half_length, dt))
    return solution, _finish(model, state, solution, u0 + dt * (1.5 * k1 + 0.5 * k2), zeta, dt, error=err)


INTEGRATORS = {
    "explicit-euler": explicit_euler,
    "linearly-implicit": linearly_implicit,
    "rosenbrock2": rosenbrock2,
}

#: Order of accuracy in dt of each integrator (for the embedded error control and the tests).
ORDERS = {"explicit-euler": 1, "linearly-implicit": 1, "rosenbrock2": 2}
