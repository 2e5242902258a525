"""One simulation layer for both models: ``cortex.simulate(config) -> xarray.Dataset``.

The time loop, the recorder, the status handling and the NetCDF writer live here and serve the
3D surface model (:mod:`cortex.dynamics`) and the axisymmetric model (:mod:`cortex.axisym.model`)
alike.  A model supplies only small pieces (:class:`Model`); a registered integrator
(:mod:`cortex.integrators`) combines them into a step.

Per step k (time t_k):

1. the integrator solves the flow on the state (and may add terms to the model's system);
2. the model's diagnostics of the step are recorded on dimension ``time``, its fields every
   ``time.save_every`` steps on dimension ``frame``;
3. the limits of ``time.limits`` are checked (failure is data: the run ends with a status, the
   steps so far are kept), then the completion criteria (``time.furrow_stop``, ``time.t_end``);
4. the integrator advances the state to t_{k+1}.

With ``time.adaptive`` steps 1 and 4 are done together first: the step is repeated with a
smaller Δt until the integrator's error estimate is within ``time.tolerance`` (see
ADAPT_SAFETY); ``dt``, ``error_estimate`` and ``rejected_steps`` are recorded per step.

Status (attributes ``status``, ``status_reason``, ``status_time``, ``status_message``):

=============  =====================================================================
completed      ``t_end`` or ``furrow_stop`` reached
stopped        a quality limit ended a valid run: ``triangle_quality``, ``fit_condition``,
               ``volume_drift``
unstable       the numerics blew up: ``grid_mode`` (a growing grid-scale normal mode),
               ``non_finite``, ``residual``, ``invalid_shape`` (the step folded the surface),
               ``dt_min`` (``time.adaptive``: the step controller could not meet the tolerance)
failed         ``solver`` (the linear/BVP solve failed), ``internal`` (an unexpected error)
interrupted    Ctrl-C or SIGTERM
=============  =====================================================================
"""

from __future__ import annotations

import math
import signal
import sys
import threading
import time as _time
from pathlib import Path

import numpy as np

from cortex import integrators, trajectory

CHECKPOINT_FORMAT = 1
STATUSES = ("completed", "stopped", "unstable", "failed", "interrupted")

#: limit name -> (diagnostic, comparison, status): a step whose diagnostic crosses the limit ends the run.
LIMITS = {
    "grid_mode": ("grid_mode", "above", "unstable"),
    "residual": ("residual", "above", "unstable"),
    "fit_condition": ("fit_condition", "above", "stopped"),
    "triangle_quality": ("triangle_quality", "below", "stopped"),
    "volume_drift": ("volume_drift", "abs_above", "stopped"),
}

#: A grid-scale mode counts as an instability when, on GRID_MODE_STEPS consecutive steps, the
#: indicator is above ``time.limits.grid_mode`` and the mode's amplitude has grown
#: GRID_MODE_GROWTH-fold over its smallest value in the run.  (A steep pattern on a coarse mesh
#: starts with a large but decaying indicator: 0.5 for the furrow on 162 nodes, 0.17 on 642.)
GRID_MODE_STEPS = 2
GRID_MODE_GROWTH = 2.0

#: A remainder of the run shorter than this fraction of Δt is added to the step before it (a
#: sliver step of ~1e-9 Δt made the implicit schemes' recorded flow meaningless).
LAST_STEP_MERGE = 1e-3

#: ``time.adaptive``: the step controller.  A step whose error estimate e (the integrator's
#: :meth:`~cortex.integrators.Integrator.error_estimate`, of order Δt²) exceeds ``time.tolerance``
#: is rejected and repeated with Δt·max(ADAPT_MIN_FACTOR, ADAPT_SAFETY·√(tol/e)); an accepted
#: step proposes Δt·min(ADAPT_MAX_FACTOR, ADAPT_SAFETY·√(tol/e)) for the next (ADAPT_MAX_FACTOR
#: < 1 + √2 keeps the variable-step BDF2 zero-stable).  ``time.dt`` is the first step; a step
#: below ADAPT_DT_FLOOR·``time.dt`` ends the run ``unstable`` (reason ``dt_min``), as do
#: ADAPT_MAX_REJECTIONS rejections of one step.  A start step without an estimate keeps Δt.
ADAPT_SAFETY = 0.9
ADAPT_MIN_FACTOR = 0.2
ADAPT_MAX_FACTOR = 2.0
ADAPT_DT_FLOOR = 1e-4
ADAPT_MAX_REJECTIONS = 12


class Model:
    """What the simulation layer needs of a model.  Subclasses: :class:`cortex.dynamics.SurfaceModel`
    (``"3d"``) and :class:`cortex.axisym.model.AxisymmetricModel` (``"axisymmetric"``).

    A *state* is any object with attributes ``t`` (time) and ``step`` (index); a *solution*
    anything the model's own ``advance``/``diagnostics``/``frame`` understand.
    """

    name = "?"
    title = "cortex trajectory"

    def __init__(self, config: dict):
        self.config = config

    def initial_state(self):
        """The state at t = 0."""
        raise NotImplementedError

    def build(self, state):
        """Everything the solve of this state needs (3D: geometry and assembled linear system)."""
        raise NotImplementedError

    def solve(self, state, built, previous=None):
        """The instantaneous flow of the state; ``previous``: the last solution (warm start)."""
        raise NotImplementedError

    def advance(self, state, solution, dt):
        """The explicit move: the state at t + dt."""
        raise NotImplementedError

    def diagnostics(self, state, solution) -> dict:
        """Scalars of the step, named as in :data:`cortex.trajectory.VARIABLES`."""
        raise NotImplementedError

    def frame(self, state, solution) -> dict:
        """Fields of a saved frame: name -> (dims without ``frame``, array)."""
        raise NotImplementedError

    def static(self) -> dict:
        """Variables without time (mesh topology, sample index): name -> (dims, values, attrs)."""
        return {}

    def attributes(self) -> dict:
        """Model-specific attributes of the Dataset (e.g. the mesh statistics)."""
        return {}

    def checkpoint(self, state, history: dict) -> dict:
        """Everything needed to continue from ``state``: name -> (dims, array); scalars allowed.
        ``history``: the integrator's dict (e.g. the previous solution a warm start uses)."""
        raise NotImplementedError(f"the {self.name} model cannot write checkpoints")

    def restore(self, variables: dict, history: dict):
        """The state written by :meth:`checkpoint` (``variables``: name -> array); may fill ``history``."""
        raise NotImplementedError(f"the {self.name} model cannot resume from checkpoints")

    def reset_reuse(self) -> None:
        """Forget what the solver keeps between steps (called at every checkpoint, so that a resumed
        run repeats the uninterrupted one exactly)."""


def model_class(name: str):
    """The model registered under ``name`` (``3d`` or ``axisymmetric``)."""
    if name == "3d":
        from cortex.dynamics import SurfaceModel

        return SurfaceModel
    if name == "axisymmetric":
        from cortex.axisym.model import AxisymmetricModel

        return AxisymmetricModel
    raise ValueError(f"model: unknown model {name!r} (choose from 3d, axisymmetric)")


class _Stop(Exception):
    """Ends the loop with a status."""

    def __init__(self, status, reason, message):
        super().__init__(message)
        self.status, self.reason, self.message = status, reason, message


def _check_limits(diag: dict, limits: dict, history: dict, t: float):
    for name, (key, how, status) in LIMITS.items():
        if key not in diag or name not in limits:
            continue
        value, limit = diag[key], limits[name]
        if not np.isfinite(value):
            continue
        crossed = value > limit if how == "above" else value < limit if how == "below" else abs(value) > limit
        if name == "grid_mode":
            # a *growing* grid-scale mode: the indicator above its limit while the mode's amplitude
            # (indicator × max|v^n|) has grown GRID_MODE_GROWTH-fold over its smallest value so far
            amplitude = value * diag.get("max_normal_speed", 1.0)
            smallest = history["grid_mode_min"] = min(history.get("grid_mode_min", np.inf), amplitude)
            run = history.setdefault("grid_mode_run", 0)
            history["grid_mode_run"] = run = run + 1 if crossed and amplitude > GRID_MODE_GROWTH * smallest else 0
            crossed = run >= GRID_MODE_STEPS
        if crossed:
            word = "above" if how != "below" else "below"
            hint = (" (a growing grid-scale normal mode: a smaller time.dt, or an implicit time.integrator "
                    "such as bdf2, stays stable)" if name == "grid_mode" else "")
            raise _Stop(status, name, f"{key} = {value:.4g} is {word} the limit time.limits.{name} = {limit:g} "
                                      f"at t = {t:.6g}{hint}")


#: Step diagnostics that are NaN by design where they do not apply (the adaptive controller's
#: ``dt`` of the last state, the ``error_estimate`` of a start step).
MAY_BE_NAN = ("dt", "error_estimate")


def _non_finite(diag: dict, t: float):
    bad = [k for k, v in diag.items() if isinstance(v, float) and not math.isfinite(v) and k not in MAY_BE_NAN]
    if bad:
        raise _Stop("unstable", "non_finite", f"non-finite {', '.join(bad)} at t = {t:.6g}")


class _Interrupt:
    """Turns SIGTERM into KeyboardInterrupt while the loop runs (main thread only)."""

    def __enter__(self):
        self.old = None
        if threading.current_thread() is threading.main_thread():
            def handler(signum, frame):
                raise KeyboardInterrupt("SIGTERM")

            self.old = signal.signal(signal.SIGTERM, handler)
        return self

    def __exit__(self, *exc):
        if self.old is not None:
            signal.signal(signal.SIGTERM, self.old)
        return False


def checkpoint_path(output) -> Path:
    """The checkpoint file of an output: ``<output>.ckpt.nc`` (never a pipeline output itself)."""
    output = Path(output)
    return output.with_name(output.name + ".ckpt.nc")


def _clean_stale_temporaries(output: Path) -> None:
    """Remove temporary files a killed run left beside ``output`` (``.<name>.*.tmp``)."""
    for stem in (output.name, checkpoint_path(output).name):
        for tmp in output.parent.glob(f".{stem}.*.tmp"):
            try:
                tmp.unlink()
            except OSError:
                pass


def run(resolved: dict, *, output=None, progress=None, model=None, resume: bool = False, log=None):
    """Run a resolved config (:func:`cortex.config.resolve`) and return its trajectory Dataset.

    ``output``: a NetCDF path written atomically at the end, whatever the status (a run killed
    with SIGKILL leaves nothing under this name); ``progress``: a callable receiving after every
    step a dict with ``step``, ``time``, ``t_end``, ``dt``, ``furrow_radius`` and
    ``step_wall_time``.  With ``output.checkpoint_every`` = k > 0 the whole state is written
    to ``<output>.ckpt.nc`` every k steps (and on an interruption); ``resume=True`` continues
    from it when it belongs to the same config (same ``config_hash``), otherwise starts fresh
    and says why through ``log`` (a callable taking one line; default: stderr).  The
    checkpoint is deleted after the run ends (except when interrupted).  A failing run returns
    a Dataset too (status ``unstable``/``failed``/``interrupted``); only a bad config raises.
    """
    from cortex.solve import single_threaded

    log = log or (lambda line: print(line, file=sys.stderr, flush=True))
    tcfg = resolved["time"]
    dt, t_end = float(tcfg["dt"]), float(tcfg["t_end"])
    save_every = int(tcfg["save_every"])
    furrow_stop = float(tcfg.get("furrow_stop") or 0.0)
    limits = dict(tcfg.get("limits") or {})
    checkpoint_every = int((resolved.get("output") or {}).get("checkpoint_every") or 0)
    adaptive = bool(tcfg.get("adaptive"))
    tolerance = float(tcfg.get("tolerance") or 0.0)
    dt_floor = ADAPT_DT_FLOOR * dt
    t_done = t_end - 1e-9 * dt  # t_end reached (up to the round-off of the summed steps)
    integrator_cls = integrators.get(tcfg["integrator"])
    if model is None:
        model = model_class(resolved["model"])(resolved)
    if model.name not in integrator_cls.models:
        raise ValueError(f"time.integrator: {integrator_cls.name!r} is not available for the {model.name} model "
                         f"(it supports {', '.join(integrator_cls.models)})")
    if adaptive and model.name not in integrator_cls.adaptive_models:
        raise ValueError(adaptive_refusal(integrator_cls.name, model.name))
    integrator = integrator_cls(resolved)
    from cortex.config import config_hash

    digest = config_hash(resolved)
    ckpt = None
    if output is not None:
        output = Path(output)
        output.parent.mkdir(parents=True, exist_ok=True)
        _clean_stale_temporaries(output)
        ckpt = checkpoint_path(output)

    recorder = trajectory.Recorder()
    history: dict = {}
    status = ("failed", "internal", "the run ended before its first step")
    wall0 = _time.perf_counter()
    state = None
    resumed_from = None
    # one BLAS thread: reproducible sums, and no oversubscription when a pipeline runs jobs in parallel
    with _Interrupt(), single_threaded():
        try:
            if resume and ckpt is not None:
                state, recorder, resumed_from = _load_checkpoint(ckpt, digest, model, integrator, history, log)
            if state is None:
                state = model.initial_state()
            while True:
                t_step = _time.perf_counter()
                t = float(state.t)
                if adaptive:
                    dt = float(history.setdefault("adaptive_dt", dt))
                # the last step lands on t_end, and is never a sliver: a remainder below
                # LAST_STEP_MERGE·Δt is taken together with the step before it
                step_dt = (t_end - t if t + dt >= t_end - LAST_STEP_MERGE * dt else dt) if t < t_done else dt
                new_state = None
                try:
                    if adaptive and t < t_done:
                        solution, new_state, control = _adaptive_step(integrator, model, state, step_dt, history,
                                                                      tolerance, dt_floor)
                    else:
                        solution = integrator.solve(model, state, step_dt, history)
                except _Stop:
                    raise
                except np.linalg.LinAlgError as exc:
                    raise _Stop("failed", "solver", f"the flow solve failed at t = {t:.6g}: {exc}") from None
                except ValueError as exc:
                    raise _Stop("unstable" if state.step else "failed", "invalid_shape" if state.step else "solver",
                                f"the flow could not be solved on the shape at t = {t:.6g}: {exc}") from None
                diag = model.diagnostics(state, solution)
                if adaptive:
                    diag.update(control if new_state is not None else
                                {"dt": math.nan, "error_estimate": math.nan, "rejected_steps": 0})
                if "volume" in diag:
                    v0 = recorder.steps["volume"][0] if recorder.n_steps else diag["volume"]
                    diag["volume_drift"] = float(diag["volume"] / v0 - 1.0)
                diag["step_wall_time"] = _time.perf_counter() - t_step
                recorder.record_step({"time": t, "step": int(state.step), **diag})
                final = None
                try:
                    _non_finite(diag, t)
                    _check_limits(diag, limits, history, t)
                    if furrow_stop > 0 and diag.get("furrow_radius", np.inf) <= furrow_stop:
                        final = ("completed", "furrow_stop", f"the furrow radius {diag['furrow_radius']:.6g} reached "
                                 f"time.furrow_stop = {furrow_stop:g} at t = {t:.6g}")
                    elif t >= t_done:
                        final = ("completed", "t_end", f"time.t_end = {t_end:g} reached")
                except _Stop as stop:
                    final = (stop.status, stop.reason, stop.message)
                if state.step % save_every == 0 or final is not None:
                    recorder.record_frame(int(state.step), t, model.frame(state, solution))
                if progress is not None:
                    progress(dict(step=int(state.step), time=t, t_end=t_end,
                                  dt=diag["dt"] if new_state is not None else step_dt,
                                  furrow_radius=diag.get("furrow_radius", float("nan")),
                                  step_wall_time=diag["step_wall_time"]))
                if final is not None:
                    status = final
                    break
                try:
                    state = new_state if new_state is not None else \
                        integrator.advance(model, state, solution, step_dt, history)
                except np.linalg.LinAlgError as exc:
                    raise _Stop("failed", "solver", f"a solve of the step from t = {t:.6g} failed: {exc}") from None
                except ValueError as exc:
                    raise _Stop("unstable", "invalid_shape", f"the step from t = {t:.6g} produced an invalid "
                                f"surface: {exc}") from None
                if ckpt is not None and checkpoint_every and state.step % checkpoint_every == 0:
                    _write_checkpoint(ckpt, resolved, digest, model, integrator, state, history, recorder)
                    model.reset_reuse()
                    history.pop("pending", None)  # solved with the reuse a resumed run does not have
        except _Stop as stop:
            status = (stop.status, stop.reason, stop.message)
        except KeyboardInterrupt as exc:
            t = float(state.t) if state is not None else 0.0
            status = ("interrupted", "signal", f"interrupted ({exc or 'Ctrl-C'}) at t = {t:.6g}")
            if ckpt is not None and checkpoint_every and state is not None and recorder.n_steps:
                try:  # keep the finished part for --resume (the state after the last recorded step)
                    if int(recorder.steps["step"][-1]) == state.step - 1:
                        _write_checkpoint(ckpt, resolved, digest, model, integrator, state, history, recorder)
                except Exception as err:  # pragma: no cover - best effort on the way out
                    log(f"cortex: could not write the checkpoint {ckpt}: {err}")
        except Exception as exc:  # never lose the steps computed so far, never a bare traceback
            t = float(state.t) if state is not None else 0.0
            status = ("failed", "internal", f"{type(exc).__name__}: {exc} (at t = {t:.6g})")

    ds = _dataset(resolved, model, integrator_cls, recorder, status, _time.perf_counter() - wall0)
    if resumed_from is not None:
        ds.attrs["resumed_from_step"] = np.int64(resumed_from)
    if output is not None:
        out = resolved.get("output", {})
        trajectory.write(ds, output, compression=bool(out.get("compression")), float32=bool(out.get("float32")))
        if status[0] != "interrupted" and ckpt.exists():
            ckpt.unlink()
    return ds


def adaptive_refusal(integrator: str, model: str) -> str:
    """The one-line refusal of ``time.adaptive`` for an integrator without an error estimate."""
    able = [name for name, cls in integrators.INTEGRATORS.items() if model in cls.adaptive_models]
    return (f"time.adaptive: the {integrator} integrator has no error estimate on the {model} model "
            f"(adaptive steps with: {', '.join(able) or 'none'})")


def _adaptive_step(integrator, model, state, dt, history, tolerance, dt_floor):
    """One accepted step of the controller (see ADAPT_SAFETY): (solution, new state, control
    diagnostics ``dt``, ``error_estimate``, ``rejected_steps``); the next proposed step is left in
    ``history['adaptive_dt']``.  A trial step that fails (an invalid moved shape, a failed solve)
    counts as rejected; if the controller gives up after such a failure, that failure is raised."""
    t = float(state.t)
    error, failure = math.nan, None
    for rejected in range(ADAPT_MAX_REJECTIONS + 1):
        saved = dict(history)
        try:
            solution = integrator.solve(model, state, dt, history)
            new_state = integrator.advance(model, state, solution, dt, history)
            error = integrator.error_estimate(model, state, solution, new_state, dt, history)
            failure = None
        except (ValueError, np.linalg.LinAlgError) as exc:
            error, failure = math.inf, exc
        if error is None:  # a start step: keep Δt
            history["adaptive_dt"] = dt
            return solution, new_state, {"dt": float(dt), "error_estimate": math.nan, "rejected_steps": int(rejected)}
        error = float(error)
        if math.isfinite(error) and error <= tolerance:
            factor = ADAPT_SAFETY * math.sqrt(tolerance / error) if error > 0 else ADAPT_MAX_FACTOR
            history["adaptive_dt"] = dt * min(ADAPT_MAX_FACTOR, max(ADAPT_MIN_FACTOR, factor))
            return solution, new_state, {"dt": float(dt), "error_estimate": error, "rejected_steps": int(rejected)}
        history.clear()
        history.update(saved)
        factor = ADAPT_SAFETY * math.sqrt(tolerance / error) if math.isfinite(error) else ADAPT_MIN_FACTOR
        dt *= min(1.0, max(ADAPT_MIN_FACTOR, factor))
        if dt < dt_floor:
            if failure is not None:
                raise failure
            raise _Stop("unstable", "dt_min", f"the adaptive step fell to {dt:.3g} < {dt_floor:.3g} "
                                              f"({ADAPT_DT_FLOOR:g} time.dt) at t = {t:.6g}: the error estimate "
                                              f"{error:.3g} stays above time.tolerance")
    if failure is not None:
        raise failure
    raise _Stop("unstable", "dt_min", f"{ADAPT_MAX_REJECTIONS} rejected steps at t = {t:.6g} (error estimate "
                                      f"{error:.3g} above time.tolerance)")


def _write_checkpoint(path, resolved, digest, model, integrator, state, history, recorder):
    """The partial trajectory plus the state to continue from, written atomically."""
    import xarray as xr

    partial = recorder.dataset({}, {})
    variables = dict(model.checkpoint(state, history))
    variables.update(integrator.checkpoint(history))
    for name, value in variables.items():
        dims, arr = value if isinstance(value, tuple) else ((), value)
        partial[f"ckpt_{name}"] = xr.Variable(tuple(f"ckpt_{d}" for d in dims), np.asarray(arr))
    partial.attrs = {"cortex_checkpoint": np.int64(CHECKPOINT_FORMAT), "config_hash": digest,
                     "ckpt_step": np.int64(state.step), "ckpt_time": np.float64(state.t),
                     "ckpt_frame_steps": np.asarray(recorder.frame_steps, dtype=np.int64),
                     "grid_mode_run": np.int64(history.get("grid_mode_run", 0)),
                     "grid_mode_min": np.float64(history.get("grid_mode_min", np.inf))}
    if "adaptive_dt" in history:
        partial.attrs["adaptive_dt"] = np.float64(history["adaptive_dt"])
    trajectory.write(partial, path)


def _load_checkpoint(path, digest, model, integrator, history, log):
    """(state, recorder, step) from a checkpoint of this config, or (None, empty recorder, None)
    with one line through ``log`` saying why it is not used."""
    import xarray as xr

    empty = (None, trajectory.Recorder(), None)
    if not path.exists():
        return empty
    try:
        ds = xr.load_dataset(path, engine="netcdf4")
    except Exception as exc:
        log(f"cortex: ignoring the checkpoint {path}: unreadable ({type(exc).__name__}: {str(exc)[:80]}); starting afresh")
        return empty
    if int(ds.attrs.get("cortex_checkpoint", -1)) != CHECKPOINT_FORMAT:
        log(f"cortex: ignoring {path}: not a cortex checkpoint of this version; starting afresh")
        return empty
    if ds.attrs.get("config_hash") != digest:
        log(f"cortex: ignoring the checkpoint {path}: it belongs to another config "
            f"(hash {str(ds.attrs.get('config_hash'))[:12]}…, this run {digest[:12]}…); starting afresh")
        return empty
    try:
        variables = {name[5:]: ds[name].values for name in ds.variables if name.startswith("ckpt_")}
        state = model.restore(variables, history)
        integrator.restore(variables, history)
        recorder = trajectory.Recorder.from_dataset(ds, [int(s) for s in np.atleast_1d(ds.attrs["ckpt_frame_steps"])])
    except Exception as exc:
        log(f"cortex: ignoring the checkpoint {path}: incomplete ({type(exc).__name__}: {str(exc)[:80]}); starting afresh")
        return empty
    history["grid_mode_run"] = int(ds.attrs.get("grid_mode_run", 0))
    history["grid_mode_min"] = float(ds.attrs.get("grid_mode_min", np.inf))
    if "adaptive_dt" in ds.attrs:
        history["adaptive_dt"] = float(ds.attrs["adaptive_dt"])
    log(f"cortex: resuming from {path} at step {state.step} (t = {float(state.t):.6g})")
    return state, recorder, int(state.step)


def _dataset(resolved, model, integrator_cls, recorder, status, wall_time):
    from cortex import config as config_mod

    attrs = trajectory.provenance(model.title, model.name)
    attrs.update(trajectory.flatten({k: v for k, v in resolved.items() if k != "base_dir"}))
    attrs.update(model.attributes())
    attrs.update(config=config_mod.to_yaml(resolved, base_dir=False), config_hash=config_mod.config_hash(resolved),
                 integrator=integrator_cls.name, integrator_order=integrator_cls.order,
                 integrator_equations=" ".join((integrator_cls.__doc__ or "").split()))
    steps = recorder.steps
    last_t = float(steps["time"][-1]) if recorder.n_steps else 0.0
    attrs.update(status=status[0], status_reason=status[1], status_message=status[2], status_time=last_t,
                 n_steps=int(recorder.n_steps), final_time=last_t, wall_time=float(wall_time))
    if recorder.n_steps and "volume_drift" in steps:
        attrs["volume_drift"] = float(steps["volume_drift"][-1])
    return recorder.dataset(model.static(), attrs)


def simulate(config, *, output=None, progress=None, overrides=None):
    """Run a simulation from a config (a dict or a YAML path) and return its trajectory.

    ``overrides``: ``["section.key=value", ...]`` applied after the file.  The config is
    resolved and checked first (:func:`cortex.config.resolve`): a bad key or value raises
    ``cortex.config.ConfigError`` (a ValueError) before any work.  See :func:`run`.
    """
    from cortex import config as config_mod

    resolved = config_mod.resolve(config, overrides)
    return run(resolved, output=output, progress=progress)
