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

Mesh regularisation (``mesh.regularisation``, 3D): every 3D ``advance`` ends with
:func:`regularised` — the model's tangential sweep of the new state — and the history an
integrator keeps (the last positions of bdf2/implicit-midpoint, the lagged flow) is carried to
the moved nodes by the same remap (:func:`remap_history`), so the multistep formulas see the same
material points; checkpoints store the remapped history, a resumed run repeats the uninterrupted one.

Register a new one with ``@register("name")``; its docstring states its equations.  The
config schema's ``time.integrator`` enum must list the registered names (a test checks it).
"""

from __future__ import annotations

INTEGRATORS: dict[str, type] = {}

#: ``time.integrator: auto`` -> the integrator of each model that reaches the accuracy targets
#: at the least cost (issue 7's measurements): bdf2 (3D: stable at 25x the explicit limit, the
#: furrow radius within 0.04 % of the explicit small-dt run), rosenbrock2 (1D).  A fixed shape
#: does not move: explicit-euler (one instantaneous solve per step).
DEFAULT_INTEGRATOR = {"3d": "bdf2", "axisymmetric": "rosenbrock2"}


def default_for(model: str, fixed_shape: bool = False) -> str:
    """The integrator ``auto`` stands for.

    >>> default_for("3d"), default_for("axisymmetric"), default_for("3d", fixed_shape=True)
    ('bdf2', 'rosenbrock2', 'explicit-euler')
    """
    return "explicit-euler" if fixed_shape else DEFAULT_INTEGRATOR[model]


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
    """Base class: ``order`` (in Δt), ``models`` (names of the models it supports),
    ``adaptive_models`` (the models on which it has a local error estimate, so that
    ``time.adaptive`` can control its step; :meth:`error_estimate`)."""

    name = "?"
    order = 1
    models: tuple[str, ...] = ("3d", "axisymmetric")
    adaptive_models: tuple[str, ...] = ()

    def __init__(self, config: dict):
        self.config = config

    def error_estimate(self, model, state, solution, new_state, dt, history):
        """The local error of the step state -> new_state [R] (max over nodes of a position
        difference), of order Δt² (a first-order companion of the step), or None when the step
        has no estimate (a start step); the controller of ``time.adaptive`` compares it with
        ``time.tolerance``.  Only for the models in ``adaptive_models``."""
        raise NotImplementedError(f"{self.name} has no error estimate")

    def solve(self, model, state, dt, history):
        raise NotImplementedError

    def advance(self, model, state, solution, dt, history):
        raise NotImplementedError

    def checkpoint(self, history: dict) -> dict:
        """What of ``history`` a resumed run needs (name -> (dims, array)); none by default."""
        return {}

    def restore(self, variables: dict, history: dict) -> None:
        """Refill ``history`` from :meth:`checkpoint`'s variables."""


def remap_history(history: dict, remap) -> None:
    """Carry the nodal fields an integrator keeps (``last`` positions, the ``previous`` flow's
    velocity, bending moment and normals) to the regularised nodes: ``remap @ f`` is the field at
    each node's new point (:meth:`cortex.dynamics.SurfaceModel.regularise`), so that the history
    follows the same material points as the state.  The previous flow becomes the same light
    record a resumed run restores (velocity, moment, geometry.normal, normal_velocity)."""
    from types import SimpleNamespace

    import numpy as np

    last = history.get("last")
    if last is not None:
        history["last"] = {**last, "points": remap @ last["points"]}
    prev = history.get("previous")
    if prev is not None and getattr(prev, "velocity", None) is not None and getattr(prev, "geometry", None) is not None:
        velocity = remap @ np.asarray(prev.velocity)
        normal = remap @ np.asarray(prev.geometry.normal)
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        moment = getattr(prev, "moment", None)
        history["previous"] = SimpleNamespace(
            velocity=velocity, moment=None if moment is None else remap @ np.asarray(moment),
            geometry=SimpleNamespace(normal=normal), normal_velocity=np.einsum("ni,ni->n", velocity, normal))


def regularised(model, state, history: dict, solution=None, dt: float = 0.0):
    """The state after the model's tangential mesh regularisation (``mesh.regularisation``, 3D;
    a model without ``regularise`` is returned unchanged), with ``history`` remapped;
    ``solution``, ``dt``: the step's flow and time step (``mesh.regularisation.tangential_flow``)."""
    regularise = getattr(model, "regularise", None)
    if regularise is None:
        return state
    state, remap = regularise(state, solution, dt)
    if remap is not None:
        remap_history(history, remap)
    return state


@register("explicit-euler")
class ExplicitEuler(Integrator):
    """The paper's rule (MODEL.md §4; S4.9–S4.10), first order, stable only for Δt ∝ h².

    v(t_k) = flow on X(t_k);   X(t_{k+1}) = X(t_k) + Δt v^n(t_k) n(t_k)   (3D, ζ attached to
    the nodes);  in 1D the Lagrangian move with re-parametrisation and the Euler remap of ζ.
    """

    order = 1
    adaptive_models = ("3d",)

    def solve(self, model, state, dt, history):
        pending = history.pop("pending", None)
        if pending is not None and pending[0] is state:  # solved by the error estimate of the last step
            solution = pending[1]
        else:
            solution = model.solve(state, model.build(state), history.get("previous"))
        history["previous"] = solution
        return solution

    def advance(self, model, state, solution, dt, history):
        return regularised(model, model.advance(state, solution, dt), history, solution, dt)

    def error_estimate(self, model, state, solution, new_state, dt, history):
        """Heun against Euler: ½Δt max_ν |u_ν(t + Δt) − u_ν(t)|, u = v^n n (3D).  The flow on the
        new state is the next step's own solve, kept for it."""
        import numpy as np

        after = model.solve(new_state, model.build(new_state), solution)
        history["pending"] = (new_state, after)
        before = history.get("previous", solution)  # remapped to the new nodes by a regularisation sweep
        u0 = before.normal_velocity[:, None] * before.geometry.normal
        u1 = after.normal_velocity[:, None] * after.geometry.normal
        return float(0.5 * dt * np.max(np.linalg.norm(u1 - u0, axis=1)))


# ---------------------------------------------------------------------------- linearly implicit (3D)
def _move_to(model, state, points, dt):
    """The model's state at t + dt with the nodes at ``points``."""
    return model.moved_to(state, points, dt)


#: A step of the linearly implicit integrators is repeated (at most START_PASSES solves) while its
#: move misses the initial volume by more than START_VOLUME (relative): with the midpoint of the
#: last solve as the new midpoint of the volume row (and, at the start, its tension).  Only the
#: start and the steps of the initial transient need it.  Measured on the 642-node furrow at
#: Δt = 1/36, start step: 1.4e-3, 1.1e-3, 4.2e-5, 1.7e-5 after 1–4 solves.
START_PASSES = 5
START_VOLUME = 2e-5


class _LinearlyImplicit(Integrator):
    """One-leg linearly implicit step of the 3D model (the operator: :mod:`cortex.implicit`).

    Every scheme below is   X^{k+1} = Y + β Δt v^n n_P,   with v the flow whose normal force is
    taken at the shape Z = Y_Z + γ Δt v^n n_P, linearised about a predicted shape P (built and
    fitted: n_P its normals) with the tension t^ab of the previous step's flow held:

        K(P) v + G p + γΔt N_P[n_P·v] = b(P) − N_P[n_P·(Y_Z − P)],   B(P) v = c

    (K, G, B, b: the assembled force balance on P; N_P the normal-force linearisation
    n_ν t^ab ∂_a∂_b w + … of :func:`cortex.implicit.normal_force_coefficients`).  The
    linearisation error is (J − N)·(Z − P): first order when P = X^k, second order when P is a
    second-order predictor of Z, whatever N leaves out (its tangential part).

    Volume (``time.volume_correction``, default true): the volume row of B becomes the
    polyhedral volume of the move itself, Σ_ν ∂V/∂X_ν(M)·n_P,ν v^n_ν = (V_0 − V(Y))/(βΔt)
    with M the predicted midpoint of the move (:func:`cortex.implicit.set_volume_constraint`):
    the pressure keeps the mesh volume at its initial value to O(Δt³) per step, without
    accumulation.  False: the model's ∮ v^n dS = 0 on P (O(Δt) drift for every scheme here,
    see the measurements in the report of issue 7).

    Variable steps: the coefficients of each scheme follow the ratio ω = Δt_k / Δt_{k−1}
    (``plan``), so a changed Δt (the last step landing on ``t_end``, ``time.adaptive``) keeps
    the order.

    Start (first step): a linearly implicit Euler step (L-stable: the
    initial transient of the stiff modes is damped, not reflected), solved first with the
    tension of the last flow (at t = 0 the active tension alone), then repeated with the
    tension and the predicted midpoint of the previous solve (START_PASSES, START_VOLUME; later
    steps repeat with a corrected midpoint only when their move misses the volume).
    """

    order = 1
    models = ("3d",)
    volume_correction = True

    def __init__(self, config: dict):
        super().__init__(config)
        value = ((config or {}).get("time") or {}).get("volume_correction")
        if value is not None:
            if not isinstance(value, bool):
                raise ValueError(f"time.volume_correction must be true or false, got {value!r}")
            self.volume_correction = value

    def plan(self, x, x_old, u, dt, ratio=1.0):
        """(P, Y_Z, γ, Y, β, M) from the positions x of this step and x_old of the last,
        u = v^n n of the last flow and ratio = Δt_k / Δt_{k−1}.  P None: the state itself;
        Y_Z, Y None: x; M the predicted midpoint of the move from Y to X^{k+1}."""
        raise NotImplementedError

    def error_estimate(self, model, state, solution, new_state, dt, history):
        """The step against an Euler step with its own flow: max_ν |X^{k+1} − X^k − Δt v^n n_P|
        (½Δt² |Ẍ| + O(Δt³)); None for the start step (an Euler step itself)."""
        import numpy as np

        if history.get("plan_start"):
            return None
        euler = state.mesh.points + dt * solution.normal_velocity[:, None] * solution.geometry.normal
        moved = new_state.extra.get("unregularised_points", new_state.mesh.points)  # the step's own move
        return float(np.max(np.linalg.norm(moved - euler, axis=1)))

    def _solve_plan(self, model, state, dt, history, plan, previous, volume=True):
        import time

        import numpy as np

        from cortex import implicit

        predictor, y_z, gamma, y, beta, midpoint = plan
        at = state if predictor is None else _move_to(model, state, predictor, dt)
        built = model.build(at)
        geo = built.geometry
        t0 = time.perf_counter()
        coefficients = implicit.lagged_coefficients(model, geo, state.zeta, previous)
        shift = None if y_z is None else np.einsum("ni,ni->n", y_z - at.mesh.points, geo.normal)
        implicit.add_shape_term(built.system, geo, coefficients, gamma * dt, shift)
        if self.volume_correction and volume:
            start = state.mesh.points if y is None else y
            implicit.set_volume_constraint(built.system, geo.normal, midpoint, state.mesh.faces,
                                           implicit.polyhedron_volume(start, state.mesh.faces),
                                           history["volume0"], beta * dt)
        built.timings["assembly"] = built.timings.get("assembly", 0.0) + time.perf_counter() - t0
        return model.solve(at, built, previous)

    def solve(self, model, state, dt, history):
        if getattr(model, "fixed_shape", False):
            raise ValueError(f"time.integrator: {self.name} moves the surface; physics.fixed_shape must be false")
        history.setdefault("volume0", float(state.mesh.volume))
        last = history.get("last")
        fresh = last is None or last["step"] != state.step - 1
        history["plan_start"] = fresh
        previous = history.get("previous")
        x = state.mesh.points
        if fresh:
            solution = self._start(model, state, dt, history, previous)
            history["previous"] = solution
            return solution
        u = previous.normal_velocity[:, None] * previous.geometry.normal
        plan = self.plan(x, last["points"], u, dt, dt / last["dt"])
        for _ in range(START_PASSES):  # repeated only while the predicted midpoint is poor
            solution = self._solve_plan(model, state, dt, history, plan, previous)
            moved = self._moved_points(state, plan, solution, dt)
            if not self.volume_correction or abs(self._drift(moved, state, history)) <= START_VOLUME:
                break
            plan = plan[:5] + (0.5 * (moved + (x if plan[3] is None else plan[3])),)
        history["plan"] = plan
        history["previous"] = solution
        return solution

    def checkpoint(self, history: dict) -> dict:
        """The last step's positions, the lagged flow (tension) and the initial volume."""
        import numpy as np

        out = {}
        if "volume0" in history:
            out["li_volume0"] = np.float64(history["volume0"])
        last, prev = history.get("last"), history.get("previous")
        if last is not None and prev is not None:
            out.update(li_last_points=(("node", "xyz"), np.array(last["points"])), li_last_step=np.int64(last["step"]),
                       li_last_dt=np.float64(last["dt"]), li_velocity=(("node", "xyz"), np.array(prev.velocity)),
                       li_moment=(("node",), np.array(prev.moment)),
                       li_normal=(("node", "xyz"), np.array(prev.geometry.normal)))
        return out

    def restore(self, variables: dict, history: dict) -> None:
        from types import SimpleNamespace

        import numpy as np

        if "li_volume0" in variables:
            history["volume0"] = float(variables["li_volume0"])
        if "li_last_points" in variables:
            history["last"] = {"points": np.array(variables["li_last_points"]), "step": int(variables["li_last_step"]),
                               "dt": float(variables["li_last_dt"])}
            velocity, normal = np.array(variables["li_velocity"]), np.array(variables["li_normal"])
            history["previous"] = SimpleNamespace(
                velocity=velocity, moment=np.array(variables["li_moment"]), geometry=SimpleNamespace(normal=normal),
                normal_velocity=np.einsum("ni,ni->n", velocity, normal))

    @staticmethod
    def _moved_points(state, plan, solution, dt):
        y, beta = plan[3], plan[4]
        return (state.mesh.points if y is None else y) + beta * dt * solution.normal_velocity[:, None] * \
            solution.geometry.normal

    @staticmethod
    def _drift(points, state, history):
        from cortex import implicit

        return implicit.polyhedron_volume(points, state.mesh.faces) / history["volume0"] - 1.0

    def _start(self, model, state, dt, history, flow):
        """The start step: linearly implicit Euler, iterated on the lagged tension and the
        predicted midpoint until the volume of the move is within START_VOLUME of V_0."""
        x = state.mesh.points
        for _ in range(START_PASSES):
            u = 0.0 if flow is None else flow.normal_velocity[:, None] * flow.geometry.normal
            plan = (None, None, 1.0, None, 1.0, x + 0.5 * dt * u)
            solution = self._solve_plan(model, state, dt, history, plan, flow, volume=flow is not None)
            drift = self._drift(self._moved_points(state, plan, solution, dt), state, history)
            done = flow is not None and (not self.volume_correction or abs(drift) <= START_VOLUME)
            flow = solution
            if done:
                break
        history["plan"] = plan
        return solution

    def advance(self, model, state, solution, dt, history):
        import numpy as np

        points = self._moved_points(state, history["plan"], solution, dt)
        history["last"] = {"points": np.array(state.mesh.points), "step": state.step, "dt": dt}
        return regularised(model, _move_to(model, state, points, dt), history, solution, dt)


def _check_linear_bvp(integrator, config: dict) -> None:
    """The 1D implicit schemes factor the collocation matrix themselves: solver.bvp_method linear."""
    method = ((config or {}).get("solver") or {}).get("bvp_method", "linear")
    if (config or {}).get("model", "axisymmetric") == "axisymmetric" and method != "linear":
        raise ValueError(f"solver.bvp_method: the {integrator.name} integrator of the axisymmetric model needs "
                         f"the linear collocation solve, got {method!r}")


class _Axisymmetric(Integrator):
    """A scheme of :mod:`cortex.axisym.integrators` on the 1D model: ``solve`` is the model's flow on
    the state (the solution recorded at t), ``advance`` the scheme's step from it."""

    models = ("axisymmetric",)
    scheme = "?"

    def __init__(self, config: dict):
        super().__init__(config)
        _check_linear_bvp(self, config)

    def solve(self, model, state, dt, history):
        solution = model.solve(state, model.build(state), history.get("previous"))
        history["previous"] = solution
        return solution

    def advance(self, model, state, solution, dt, history):
        from cortex.axisym.integrators import ADVANCE

        return ADVANCE[self.scheme](model, state, solution, dt)


@register("linearly-implicit")
class LinearlyImplicitEuler(_LinearlyImplicit):
    """Linearly implicit Euler (θ = 1), first order, L-stable for the shape modes.

    3D: v^k: flow with the normal force at X^k + Δt v^n n (linearised, tension of step k−1);
    X^{k+1} = X^k + Δt v^n(k) n(X^k).   (P = Y_Z = Y = X^k, γ = β = 1.)
    1D (cortex.axisym.integrators.linearly_implicit): k = flow with the normal force at
    X^k + Δt k (linearised, tensions of the flow at t_k), X^{k+1} = X^k + Δt k in material
    labels, ζ remapped semi-Lagrangian; re-parametrised to arc length.
    """

    order = 1
    models = ("3d", "axisymmetric")

    def __init__(self, config: dict):
        super().__init__(config)
        if (config or {}).get("model") == "axisymmetric":
            _check_linear_bvp(self, config)

    def plan(self, x, x_old, u, dt, ratio=1.0):
        return (None, None, 1.0, None, 1.0, x + 0.5 * dt * u)

    def solve(self, model, state, dt, history):
        if model.name == "axisymmetric":
            return _Axisymmetric.solve(self, model, state, dt, history)
        return super().solve(model, state, dt, history)

    def advance(self, model, state, solution, dt, history):
        if model.name == "axisymmetric":
            from cortex.axisym.integrators import linearly_implicit

            return linearly_implicit(model, state, solution, dt)
        return super().advance(model, state, solution, dt, history)


@register("implicit-midpoint")
class LinearlyImplicitMidpoint(_LinearlyImplicit):
    """Linearly implicit midpoint rule, second order, A-stable but not L-stable (3D).

    P = X^k + ½ω(X^k − X^{k−1}) (extrapolated midpoint, ω = Δt_k/Δt_{k−1});  v: flow with the
    normal force at ½(X^k + X^{k+1}) = X^k + ½Δt v^n n_P, linearised about P;
    X^{k+1} = X^k + Δt v^n n_P.  Start: one linearly implicit Euler step.
    Its stiffest modes are reflected (R(∞) = −1), not damped: on fine meshes prefer bdf2.
    Measured (stability map, furrow to t = 0.3, ``config/paper.yaml``; bdf2 and the linearly
    implicit Euler step are stable to the map's cap Δt = 0.0375 in every cell): with η_cb = 0 it
    is stable to Δt = 3.9e-3 at 2562 nodes and only to 4.8e-4 at 10242 (a grid mode from 5.3e-4, 3×
    the explicit limit); with η_cb = 1e-6 to 5.0e-3 at 10242; at 642 nodes, and from η_cb = 1e-4,
    it reaches the cap.
    """

    order = 2
    adaptive_models = ()  # its step is X^k + Δt v^n n_P itself: the Euler comparison says nothing

    def plan(self, x, x_old, u, dt, ratio=1.0):
        p = x + 0.5 * ratio * (x - x_old)
        return (p, x, 0.5, x, 1.0, p)


@register("bdf2")
class LinearlyImplicitBDF2(_LinearlyImplicit):
    """Linearly implicit BDF2, second order, L-stable (3D).

    (3X^{k+1} − 4X^k + X^{k−1}) / (2Δt) = v^n n:   Y = (4X^k − X^{k−1})/3,
    P = 2X^k − X^{k−1} (extrapolated X^{k+1});  v: flow with the normal force at
    X^{k+1} = Y + ⅔Δt v^n n_P, linearised about P;  X^{k+1} = Y + ⅔Δt v^n n_P.
    Variable step (ω = Δt_k/Δt_{k−1}; zero-stable for ω < 1 + √2):
    Y = ((1 + ω)² X^k − ω² X^{k−1}) / (1 + 2ω), β = (1 + ω)/(1 + 2ω), P = X^k + ω(X^k − X^{k−1}).
    Start: one linearly implicit Euler step.  The flow recorded at t_k is the one of the
    predicted end shape P (≈ t_{k+1}).
    """

    order = 2
    adaptive_models = ("3d",)

    def plan(self, x, x_old, u, dt, ratio=1.0):
        w = float(ratio)
        y = ((1.0 + w) ** 2 * x - w * w * x_old) / (1.0 + 2.0 * w)
        p = x + w * (x - x_old)
        beta = (1.0 + w) / (1.0 + 2.0 * w)
        return (p, y, beta, y, beta, 0.5 * (y + p))


@register("rosenbrock2")
class Rosenbrock2(_Axisymmetric):
    """Two-stage Rosenbrock-W scheme ROS2 (γ = 1 − 1/√2), second order for any W, L-stable (1D).

    (I − γΔt W) k1 = F(U^k);  (I − γΔt W) k2 = F(U^k + Δt k1) − 2 k1;  U^{k+1} = U^k + Δt (3/2 k1 + 1/2 k2),
    U the meridian knots in material labels, F their velocity v^s e_s + v^n n, W the response of the
    flow to the normal force at the moved shape (linearised at the tensions of step k); ζ remapped
    semi-Lagrangian along the characteristics (trapezoidal); re-parametrised to arc length
    (cortex.axisym.stepping).  Embedded error estimate Δt/2 |k1 + k2|.
    """

    order = 2
    scheme = "rosenbrock2"
    adaptive_models = ("axisymmetric",)

    def error_estimate(self, model, state, solution, new_state, dt, history):
        """The embedded estimate Δt/2 max |k1 + k2| of the knots [R]."""
        return float(new_state.carry["error"])
