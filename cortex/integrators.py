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
