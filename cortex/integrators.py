"""Time integrators, registered by name (``time.integrator``), as in dedalus' timesteppers.

An integrator advances a model's state by one step of size Δt using only the model's pieces
(see :class:`cortex.simulation.Model`):

* ``model.build(state)`` — the geometry and the linear system of the instantaneous flow
  (3D: a :class:`cortex.assembly.LinearSystem`, to which an integrator may add terms);
* ``model.solve(state, built, previous)`` — the flow on that state;
* ``model.advance(state, solution, dt)`` — the explicit move of the surface.

Each integrator is a class with ``solve(model, state, dt, history)`` (the flow recorded at the
step's time) and ``advance(model, state, solution, dt, history)`` (the next state), split so
that the last step of a run is not advanced for nothing.  ``history`` is a dict the integrator
may keep between steps (previous solutions, stage values).

Register a new one with ``@register("name")``; its docstring states its equations.  The
config schema's ``time.integrator`` enum must list the registered names (a test checks it).
"""

from __future__ import annotations

INTEGRATORS: dict[str, type] = {}


def register(name: str):
    """Class decorator: make an integrator available as ``time.integrator: name``."""

    def deco(cls):
        cls.name = name
        INTEGRATORS[name] = cls
        return cls

    return deco


def get(name: str, models=None):
    """The integrator class registered as ``name`` (ValueError naming the choices otherwise)."""
    if name not in INTEGRATORS:
        raise ValueError(f"time.integrator: unknown integrator {name!r} (choose from {', '.join(INTEGRATORS)})")
    return INTEGRATORS[name]


class Integrator:
    """Base class: ``order`` (in Δt), ``models`` (names of the models it supports)."""

    name = "?"
    order = 1
    models: tuple[str, ...] = ("3d", "axisymmetric")

    def __init__(self, config: dict):
        self.config = config

    def solve(self, model, state, dt, history):
        raise NotImplementedError

    def advance(self, model, state, solution, dt, history):
        raise NotImplementedError

    def checkpoint(self, history: dict) -> dict:
        """What of ``history`` a resumed run needs (name -> (dims, array)); none by default."""
        return {}

    def restore(self, variables: dict, history: dict) -> None:
        """Refill ``history`` from :meth:`checkpoint`'s variables."""


@register("explicit-euler")
class ExplicitEuler(Integrator):
    """The paper's rule (MODEL.md §4; S4.9–S4.10), first order, stable only for Δt ∝ h².

    v(t_k) = flow on X(t_k);   X(t_{k+1}) = X(t_k) + Δt v^n(t_k) n(t_k)   (3D, ζ attached to
    the nodes);  in 1D the Lagrangian move with re-parametrisation and the Euler remap of ζ.
    """

    order = 1

    def solve(self, model, state, dt, history):
        solution = model.solve(state, model.build(state), history.get("previous"))
        history["previous"] = solution
        return solution

    def advance(self, model, state, solution, dt, history):
        return model.advance(state, solution, dt)


# ---------------------------------------------------------------------------- linearly implicit (3D)
def _move_to(model, state, points, dt):
    """The model's state at t + dt with the nodes at ``points`` (``model.moved`` at unit speed)."""
    import numpy as np

    x = state.mesh.points
    return model.moved(state, np.ones(len(x)), (points - x) / dt, dt)


class _LinearlyImplicit(Integrator):
    """One-leg linearly implicit step of the 3D model (the operator: :mod:`cortex.implicit`).

    Every scheme below is   X^{k+1} = Y + β Δt v^n n_P,   with v the flow whose normal force is
    taken at the shape Z = Y_Z + γ Δt v^n n_P, linearised about a predicted shape P (built and
    fitted: n_P its normals) with the tension t^ab of the previous step's flow held:

        K(P) v + G p + γΔt N_P[n_P·v] = b(P) − N_P[n_P·(Y_Z − P)],   B(P) v = 0

    (K, G, B, b: the assembled force balance on P; N_P the normal-force linearisation
    n_ν t^ab ∂_a∂_b w + … of :func:`cortex.implicit.normal_force_coefficients`).  The
    linearisation error is (J − N)·(Z − P): first order when P = X^k, second order when P is a
    second-order predictor of Z, whatever N leaves out (its tangential part).  The first step
    of a run (no previous position) and a step after a change of Δt use the scheme's start
    plan.  ``time.volume_correction: true`` (default False) adds the conservative correction of
    :func:`cortex.implicit.restore_volume` after every step: a uniform normal shift back to the
    initial volume.  On the first step the lagged tension comes from one extra explicit solve.
    """

    order = 1
    models = ("3d",)
    volume_correction = False

    def __init__(self, config: dict):
        super().__init__(config)
        value = ((config or {}).get("time") or {}).get("volume_correction")
        if value is not None:
            if not isinstance(value, bool):
                raise ValueError(f"time.volume_correction must be true or false, got {value!r}")
            self.volume_correction = value

    def plan(self, x, x_old):
        """(P, Y_Z, γ, Y, β, tilt) from the positions of this step and the last (x_old None: start).

        P None: the state itself; Y_Z, Y None: x.  ``tilt``: move along n − ½Δt ∇_s v^n (the
        normal at mid-step) instead of n_P."""
        raise NotImplementedError

    def solve(self, model, state, dt, history):
        import time

        import numpy as np

        from cortex import implicit

        if getattr(model, "fixed_shape", False):
            raise ValueError(f"time.integrator: {self.name} moves the surface; physics.fixed_shape must be false")
        history.setdefault("volume0", float(state.mesh.volume))
        last = history.get("last")
        fresh = last is None or last["step"] != state.step - 1 or not np.isclose(last["dt"], dt, rtol=1e-12, atol=0)
        plan = self.plan(state.mesh.points, None if fresh else last["points"])
        history["plan"] = plan
        predictor, y_z, gamma = plan[:3]
        at = state if predictor is None else _move_to(model, state, predictor, dt)
        built = model.build(at)
        geo = built.geometry
        previous = history.get("previous")
        if previous is None:
            previous = model.solve(at, built)
        t0 = time.perf_counter()
        coefficients = implicit.lagged_coefficients(model, geo, state.zeta, previous)
        shift = None if y_z is None else np.einsum("ni,ni->n", y_z - at.mesh.points, geo.normal)
        implicit.add_shape_term(built.system, geo, coefficients, gamma * dt, shift)
        built.timings["assembly"] = built.timings.get("assembly", 0.0) + time.perf_counter() - t0
        solution = model.solve(at, built, previous)
        history["previous"] = solution
        return solution

    def advance(self, model, state, solution, dt, history):
        import numpy as np

        from cortex import implicit

        _, _, _, y, beta, tilt = history["plan"]
        geo, vn = solution.geometry, solution.normal_velocity
        direction = geo.normal
        if tilt:
            direction = direction - 0.5 * dt * implicit.surface_gradient(geo, vn)
        points = (state.mesh.points if y is None else y) + beta * dt * vn[:, None] * direction
        history["last"] = {"points": np.array(state.mesh.points), "step": state.step, "dt": dt}
        if self.volume_correction:
            normals = state.mesh.moved(points).vertex_normals
            points, history["volume_shift"] = implicit.restore_volume(points, state.mesh.faces, normals,
                                                                      history["volume0"])
        return _move_to(model, state, points, dt)


@register("linearly-implicit")
class LinearlyImplicitEuler(_LinearlyImplicit):
    """Linearly implicit Euler (θ = 1), first order, L-stable for the shape modes (3D).

    v^k: flow with the normal force at X^k + Δt v^n n (linearised, tension of step k−1);
    X^{k+1} = X^k + Δt v^n(k) n(X^k).   (P = Y_Z = Y = X^k, γ = β = 1.)
    """

    order = 1

    def plan(self, x, x_old):
        return (None, None, 1.0, None, 1.0, False)


@register("implicit-midpoint")
class LinearlyImplicitMidpoint(_LinearlyImplicit):
    """Linearly implicit midpoint rule, second order, A-stable but not L-stable (3D).

    P = X^k + ½(X^k − X^{k−1}) (extrapolated midpoint);  v: flow with the normal force at
    ½(X^k + X^{k+1}) = X^k + ½Δt v^n n_P, linearised about P;  X^{k+1} = X^k + Δt v^n n_P.
    Start: P = X^k (force at X^k + ½Δt v^n n), X^{k+1} = X^k + Δt v^n (n − ½Δt ∇_s v^n).
    Its stiffest modes are reflected (R(∞) = −1), not damped: on fine meshes prefer bdf2.
    """

    order = 2

    def plan(self, x, x_old):
        if x_old is None:
            return (None, None, 0.5, None, 1.0, True)
        return (1.5 * x - 0.5 * x_old, x, 0.5, x, 1.0, False)


@register("bdf2")
class LinearlyImplicitBDF2(_LinearlyImplicit):
    """Linearly implicit BDF2, second order, L-stable (3D).

    (3X^{k+1} − 4X^k + X^{k−1}) / (2Δt) = v^n n:   Y = (4X^k − X^{k−1})/3,
    P = 2X^k − X^{k−1} (extrapolated X^{k+1});  v: flow with the normal force at
    X^{k+1} = Y + ⅔Δt v^n n_P, linearised about P;  X^{k+1} = Y + ⅔Δt v^n n_P.
    Start: one linearly implicit Euler step.  The flow recorded at t_k is the one of the
    predicted end shape P (≈ t_{k+1}).
    """

    order = 2

    def plan(self, x, x_old):
        if x_old is None:
            return (None, None, 1.0, None, 1.0, False)
        y = (4.0 * x - x_old) / 3.0
        return (2.0 * x - x_old, y, 2.0 / 3.0, y, 2.0 / 3.0, False)
