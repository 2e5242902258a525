r"""Time integrators of the axisymmetric model (equations: :mod:`cortex.axisym.stepping`).

Each scheme is an ``advance(model, state, solution, dt) -> new_state`` function that takes
the flow on ``state`` itself (``model.solve``: the solution recorded at time t) and returns
the state at t + dt; :func:`step` combines the two,
``step(name, model, state, dt, previous) -> (solution_at_t, new_state)``.
They are registered for ``time.integrator`` in :mod:`cortex.integrators`.

* ``explicit-euler`` — the paper's rule (S4.9, S4.10; :func:`cortex.axisym.update.advance_shape`);
  first order, stable up to dt ~ 1.5e-3 on the zeta_hat = 9 furrow.
* ``linearly-implicit`` — linearly implicit Euler in material labels: the flow with the
  normal force at the shape moved by dt v n, linearised at the current tensions; zeta
  remapped semi-Lagrangian. First order, no grid-scale step limit. 2 banded LUs per step.
* ``rosenbrock2`` — the two-stage Rosenbrock-W scheme ROS2 (gamma = 1 - 1/sqrt 2) on the
  same operator: second order in shape, tension and volume for any W, L-stable for the
  exact Jacobian; 3 banded LUs per step; the embedded first-order error estimate
  (max |dt/2 (k1 + k2)| of the knots, R) is ``new_state.carry["error"]``.

All raise ValueError for an invalid moved shape and SolveError for a failed solve.
"""

from __future__ import annotations

import time as _time

import numpy as np

from .collocation import CollocationSystem
from .model import AxisymmetricModel, Solution, State
from .shape import Shape
from .stepping import (ROS2_GAMMA, advected, characteristic_shift, frozen_tensions, knot_rates, normal_force_rhs,
                       normal_force_shift, reparametrise)

__all__ = ["ADVANCE", "ORDERS", "step", "explicit_euler", "linearly_implicit", "rosenbrock2"]


def _need_linear(model: AxisymmetricModel, solution: Solution, name: str):
    if solution.flow.method != "linear":
        raise ValueError(f"solver.bvp_method: the {name} integrator needs the linear collocation solve, "
                         f"got {model.bvp_method!r}")
    return solution.flow.system, solution.flow.nodal


def _labelled_values(state: State) -> np.ndarray:
    """(x, z) at the knots, array (2, N + 1)."""
    return np.stack([state.shape.x, state.shape.z])


def _finish(model: AxisymmetricModel, state: State, solution: Solution, values: np.ndarray, zeta: np.ndarray,
            dt: float, start: float, **carry) -> State:
    """Re-parametrise the moved labelled shape (with the optional volume correction) into the new state."""
    shape, zeta = reparametrise(values[0], values[1], zeta, state.shape.half_length)
    if model.volume_correction:
        shape, zeta = model.corrected(shape, zeta)
    return model.next_state(state, shape, zeta, solution, dt, update_time=_time.perf_counter() - start, **carry)


def _stage_system(model: AxisymmetricModel, base: CollocationSystem, values: np.ndarray,
                  zeta: np.ndarray) -> CollocationSystem:
    """The collocation system on the stage shape (x, z) and tension given at the base labels (base mesh)."""
    shape = Shape(values[0], values[1], base.shape.half_length)
    return CollocationSystem(shape, model.zeta_spline(shape, zeta), model.visc, base.mesh, lobatto=False)


def explicit_euler(model: AxisymmetricModel, state: State, solution: Solution, dt: float) -> State:
    """The paper's explicit Euler step (S4.9, S4.10)."""
    return model.advance(state, solution, dt)


def linearly_implicit(model: AxisymmetricModel, state: State, solution: Solution, dt: float,
                      theta: float = 1.0) -> State:
    """Linearly implicit theta step: k = (I - theta dt W)^{-1} F(U^n), U^{n+1} = U^n + dt k.

    theta = 1: linearly implicit Euler (first order, damping); zeta^{n+1}(s) = zeta^n(s + dt v^s/J).
    """
    start = _time.perf_counter()
    system, (y0, f0) = _need_linear(model, solution, "linearly-implicit")
    geom = system.knot_geometry()
    tensions = frozen_tensions(system, y0, f0)
    factors = system.factor(normal_force_shift(system, tensions, theta * dt))
    y1, f1 = system.solve_factored(factors)
    k = knot_rates(system, y1, f1, geom)
    a0 = knot_rates(system, y0, f0, geom)[2]
    zeta = advected(system.zeta, dt * a0)
    return _finish(model, state, solution, _labelled_values(state) + dt * k[:2], zeta, dt, start)


def rosenbrock2(model: AxisymmetricModel, state: State, solution: Solution, dt: float) -> State:
    """One ROS2 step (Verwer et al. 1999; gamma = 1 - 1/sqrt 2), W the normal-force Jacobian.

    new_state.carry["error"]: the embedded estimate max |dt/2 (k1 + k2)| of the knots (R).
    """
    start = _time.perf_counter()
    system, (y0, f0) = _need_linear(model, solution, "rosenbrock2")
    geom = system.knot_geometry()
    gdt = ROS2_GAMMA * dt
    tensions = frozen_tensions(system, y0, f0)
    factors = system.factor(normal_force_shift(system, tensions, gdt))
    # stage 1: (I - gamma dt W) k1 = F(U^n)  <=>  the BVP with the force at X + gamma dt k1 (linearised)
    y1, f1 = system.solve_factored(factors)
    k1 = knot_rates(system, y1, f1, geom)[:2]
    a0 = knot_rates(system, y0, f0, geom)[2]
    u0 = _labelled_values(state)
    # stage 2: (I - gamma dt W) k2 = F(U^n + dt k1) - 2 k1, the stage's zeta predicted semi-Lagrangian
    stage = _stage_system(model, system, u0 + dt * k1, advected(system.zeta, dt * a0))
    ys, fs = stage.solve()
    rates = knot_rates(stage, ys, fs)
    r = rates[:2] - 2.0 * k1
    r_normal = r[0] * geom.sin_psi - r[1] * geom.cos_psi
    b_nodes, b_mid = normal_force_rhs(system, tensions, r_normal)
    yz, fz = system.solve_factored(factors, b_nodes, b_mid)
    k2 = r + gdt * knot_rates(system, yz, fz, geom)[:2]
    error = float(np.max(np.abs(0.5 * dt * (k1 + k2))))
    zeta = advected(system.zeta, characteristic_shift(a0, rates[2], system.shape.half_length, dt))
    return _finish(model, state, solution, u0 + dt * (1.5 * k1 + 0.5 * k2), zeta, dt, start, error=error)


#: name -> advance function; the order of accuracy in dt of each.
ADVANCE = {"explicit-euler": explicit_euler, "linearly-implicit": linearly_implicit, "rosenbrock2": rosenbrock2}
ORDERS = {"explicit-euler": 1, "linearly-implicit": 1, "rosenbrock2": 2}


def step(name: str, model: AxisymmetricModel, state: State, dt: float, previous: Solution | None = None):
    """One step of the named integrator: (the solution at t, the state at t + dt)."""
    if name not in ADVANCE:
        raise ValueError(f"time.integrator: unknown axisymmetric integrator {name!r} "
                         f"(choose from {', '.join(ADVANCE)})")
    solution = model.solve(state, model.build(state), previous)
    return solution, ADVANCE[name](model, state, solution, dt)
