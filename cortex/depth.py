"""Reachable furrow depth (issue 11, item 2): how deep each integrator takes the furrow, with and
without tangential mesh regularisation (``mesh.regularisation``, :mod:`cortex.regularise`).

A depth run is a furrow trajectory run until it fails, reaches ``time.furrow_stop`` (0.1 R in the
study) or ``time.t_end``.  :func:`reachable_depth` makes one row per run (dimension ``run``):

* ``n_nodes``, ``integrator``, ``dt``, ``fit``, ``regularisation`` — the run (``fit`` e.g.
  ``quadratic 1-ring collocation``; ``isotropic-flips``: the method with
  ``mesh.regularisation.flips``, ``-remesh`` with ``mesh.regularisation.remesh``,
  ``-remesh-curvature`` with its curvature target);
* ``status``, ``reason``, ``end_time`` [t_a], ``furrow_radius`` [R] — where and why it ended
  (the furrow radius of its last step: the reachable depth);
* ``min_triangle_quality``, ``max_fit_condition``, ``max_volume_drift`` — the mesh at the end;
* ``max_furrow_asymmetry`` — the largest ``furrow_asymmetry`` of the run's steps (the azimuthal
  Fourier amplitudes of the furrow section, :func:`cortex.dynamics.furrow_modes`: how far the neck
  left the circle; NaN for a trajectory without it);
* ``waist_radius`` [R], ``waist_offset`` [R] — the neck of the last saved frame
  (:func:`cortex.dynamics.waist`: the smallest section radius along the axis and its distance
  from the centroid's plane). It equals ``furrow_radius`` for a mirror-symmetric furrow; a neck that
  slid along the axis shows as an offset and a waist below the furrow radius;
* ``growth_time`` [t_a] — the first time the largest normal speed is GROWTH above its smallest
  value so far (the onset of a growing mode: in the runs measured the furrow's own speed falls
  from 2.2 to 0.09 R/t_a over t = 0…4 at 2562 nodes while a grid-scale mode makes it grow; in a
  deep furrow, R_f < 0.35, it rises again, as the 1D reference's does: a conservative cutoff
  there); NaN if never;
* ``curve_difference`` — for a regularised run, the largest relative difference of its furrow
  radius from the unregularised run of the same (N, integrator, Δt, fit) over the times both ran
  and before either had a growing mode (t < ``compared_until``), and ``agrees_until``, the last
  time up to which the two agree within AGREEMENT (0.5 %); NaN for the unregularised runs;
* with an axisymmetric ``reference`` run of the same physics: ``furrow_radius_1d``, its furrow
  radius at ``end_time``, and ``lag_1d`` = furrow_radius / furrow_radius_1d − 1 (the 3D
  discretisation error of the reached depth; NaN past the reference's end).

:func:`cortex.plotting.plot_reachable_depth` draws the furrow-radius curves and the reachable
depth per run.
"""

from __future__ import annotations

import numpy as np

__all__ = ["GROWTH", "AGREEMENT", "growth_time", "reachable_depth", "furrow_curve", "load_run",
           "regularisation_settings", "regularisation_label", "label_pattern"]

#: A normal speed this factor above its smallest value so far marks a growing mode.
GROWTH = 1.25
#: The regularised furrow-radius curve "agrees" with the unregularised one within this (relative).
AGREEMENT = 5e-3


def growth_time(time: np.ndarray, speed: np.ndarray, factor: float = GROWTH) -> float:
    """First time at which ``speed`` exceeds ``factor`` × its running minimum (NaN if never).

    >>> growth_time(np.arange(5.0), np.array([3.0, 2.0, 1.0, 1.1, 2.0]))
    4.0
    """
    speed = np.asarray(speed, dtype=float)
    above = np.flatnonzero(speed > factor * np.minimum.accumulate(speed))
    return float(np.asarray(time)[above[0]]) if above.size else float("nan")


def furrow_curve(ds, name="furrow_radius"):
    """(time, values of ``name``) of a run's steps, float arrays."""
    return np.asarray(ds["time"].values, dtype=float), np.asarray(ds[name].values, dtype=float)


def regularisation_label(method: str = "none", flips: bool = False, remesh: bool = False,
                         remesh_target: str = "local", tangential_flow: float = 0.0) -> str:
    """The name of a mesh regularisation (``mesh.regularisation`` keys): the method, ``-flips``
    with edge flips, ``-remesh`` with remeshing to the ``local`` target, ``-remesh-curvature``
    with the ``curvature`` one, ``-flow<α>`` with ``tangential_flow`` α > 0; the depth table's
    ``regularisation`` column and the depth study's ``regularisations``
    (:func:`regularisation_settings` is the inverse).

    >>> regularisation_label("isotropic", flips=True, remesh=True, remesh_target="curvature")
    'isotropic-flips-remesh-curvature'
    >>> regularisation_label("umbrella", flips=True, tangential_flow=0.2)
    'umbrella-flips-flow0.2'
    """
    label = str(method) + ("-flips" if flips else "")
    if remesh:
        label += "-remesh" if remesh_target == "local" else f"-remesh-{remesh_target}"
    if tangential_flow:
        label += f"-flow{float(tangential_flow):g}"
    return label


def label_pattern() -> str:
    """The regular expression of every :func:`regularisation_label` (the methods of
    :data:`cortex.regularise.METHODS`, the targets of :data:`cortex.remesh.TARGETS`)."""
    from cortex.regularise import METHODS
    from cortex.remesh import TARGETS

    others = [t for t in TARGETS if t != "local"]
    return (rf"(?:{'|'.join(METHODS)})(?:-flips)?(?:-remesh(?:-(?:{'|'.join(others)}))?)?"
            r"(?:-flow(?:0?\.[0-9]+|1|1\.0*|[0-9.]+e-?[0-9]+))?")


def regularisation_settings(label: str) -> dict:
    """The ``mesh.regularisation`` keys of a :func:`regularisation_label` (ValueError naming
    ``depth.regularisations`` for anything else).

    >>> regularisation_settings("umbrella-flips")
    {'method': 'umbrella', 'flips': True, 'remesh': False}
    >>> regularisation_settings("isotropic-flips-remesh-curvature")
    {'method': 'isotropic', 'flips': True, 'remesh': True, 'remesh_target': 'curvature'}
    """
    import re

    text = str(label)
    if re.fullmatch(label_pattern(), text) is None:
        from cortex.regularise import METHODS

        raise ValueError(f"depth.regularisations: {label!r} is not a regularisation: a method ({', '.join(METHODS)}) "
                         "with optional -flips, -remesh or -remesh-curvature and -flow<fraction in (0, 1]>, e.g. umbrella-flips-flow0.2")
    text, _, flow = text.partition("-flow")
    head, _, target = text.partition("-remesh")
    method = head.removesuffix("-flips")
    out = dict(method=method, flips=head.endswith("-flips"), remesh="-remesh" in text)
    if out["remesh"]:
        out["remesh_target"] = target.lstrip("-") or "local"
    if flow:
        out["tangential_flow"] = float(flow)
        if not 0.0 < out["tangential_flow"] <= 1.0:
            raise ValueError(f"depth.regularisations: {label!r}: the tangential flow fraction must be in (0, 1]")
    if method == "none" and (out["flips"] or out["remesh"] or flow):
        raise ValueError(f"depth.regularisations: {label!r}: flips, remeshing and a tangential flow need a method "
                         "other than none")
    return out


def _regularisation(ds) -> str:
    """The run's :func:`regularisation_label` from its ``mesh.regularisation`` attributes."""
    return regularisation_label(str(ds.attrs.get("mesh_regularisation_method", "none")),
                                bool(int(ds.attrs.get("mesh_regularisation_flips", 0) or 0)),
                                bool(int(ds.attrs.get("mesh_regularisation_remesh", 0) or 0)),
                                str(ds.attrs.get("mesh_regularisation_remesh_target", "local")),
                                float(ds.attrs.get("mesh_regularisation_tangential_flow", 0.0) or 0.0))


def _fit(ds) -> str:
    """The run's surface fit and solve, e.g. ``quadratic 1-ring collocation``: a regularised run is
    compared with the unregularised run of the same fit (a quartic run is not paired with a
    quadratic one)."""
    degree = int(ds.attrs.get("solver_fit_degree", 2))
    name = {2: "quadratic", 3: "cubic", 4: "quartic"}.get(degree, f"degree-{degree}")
    return f"{name} {int(ds.attrs.get('solver_fit_rings', 1))}-ring {ds.attrs.get('solver_method', 'collocation')}"


def load_run(run):
    """A trajectory Dataset from a path (or the Dataset itself)."""
    import xarray as xr

    return run if isinstance(run, xr.Dataset) else xr.load_dataset(run)


def _last_waist(ds) -> dict:
    """``waist_radius`` and ``waist_offset`` of the run's last saved frame
    (:func:`cortex.dynamics.waist` about the run's division axis); NaN without saved frames."""
    from cortex import scenes
    from cortex.dynamics import waist
    from cortex.trajectory import mesh_at

    if "position" not in ds or ds.sizes.get("frame", 0) == 0:
        return dict(waist_radius=float("nan"), waist_offset=float("nan"))
    axis = scenes.tilted_axis(ds.attrs.get("active_axis", (0.0, 0.0, 1.0)), float(ds.attrs.get("active_tilt", 0.0)))
    radius, offset = waist(mesh_at(ds), axis)
    return dict(waist_radius=radius, waist_offset=offset)


def reachable_depth(runs, reference=None):
    """One row per depth run (NetCDF paths or Datasets), see the module docstring; ``reference``:
    the axisymmetric run (path or Dataset) the 3D depths are compared with, or None."""
    import xarray as xr

    datasets = [load_run(r) for r in runs]
    ref = furrow_curve(load_run(reference)) if reference is not None else None
    rows = []
    for ds in datasets:
        t, r = furrow_curve(ds)
        speed = furrow_curve(ds, "max_normal_speed")[1]
        rows.append(dict(
            n_nodes=int(ds.attrs["n_nodes"]), integrator=str(ds.attrs["integrator"]), dt=float(ds.attrs["time_dt"]),
            fit=_fit(ds), regularisation=_regularisation(ds), status=str(ds.attrs["status"]), reason=str(ds.attrs["status_reason"]),
            end_time=float(t[-1]), furrow_radius=float(r[-1]),
            min_triangle_quality=float(np.nanmin(ds["triangle_quality"].values)),
            max_fit_condition=float(np.nanmax(ds["fit_condition"].values)),
            max_volume_drift=float(np.nanmax(np.abs(ds["volume_drift"].values))),
            max_furrow_asymmetry=(float(np.nanmax(ds["furrow_asymmetry"].values)) if "furrow_asymmetry" in ds
                                  else float("nan")),
            growth_time=growth_time(t, speed), curve=(t, r), **_last_waist(ds)))
        if ref is not None:
            inside = ref[0][0] <= t[-1] <= ref[0][-1] + 1e-12
            r1 = float(np.interp(t[-1], *ref)) if inside else float("nan")
            rows[-1].update(furrow_radius_1d=r1, lag_1d=float(r[-1] / r1 - 1.0) if inside else float("nan"))
    for row in rows:
        row["curve_difference"] = row["compared_until"] = row["agrees_until"] = float("nan")
        if row["regularisation"] == "none":
            continue
        partner = [p for p in rows if p["regularisation"] == "none" and
                   (p["n_nodes"], p["integrator"], p["dt"], p["fit"]) == (row["n_nodes"], row["integrator"], row["dt"],
                                                                          row["fit"])]
        if not partner:
            continue
        p = partner[0]
        until = np.nanmin([row["end_time"], p["end_time"], row["growth_time"], p["growth_time"]])
        (ta, ra), (tb, rb) = p["curve"], row["curve"]
        s = ta < until if until > ta[0] else ta <= until
        row["compared_until"] = float(until)
        difference = np.abs(np.interp(ta[s], tb, rb) / ra[s] - 1.0)
        row["curve_difference"] = float(np.max(difference))
        off = np.flatnonzero(difference > AGREEMENT)
        row["agrees_until"] = float(ta[s][off[0] - 1] if off.size and off[0] > 0 else ta[s][-1] if not off.size else ta[0])
    names = [k for k in rows[0] if k != "curve"] if rows else []
    out = xr.Dataset({k: ("run", np.array([row[k] for row in rows])) for k in names})
    units = dict(dt="t_a", end_time="t_a", furrow_radius="R", growth_time="t_a", compared_until="t_a", agrees_until="t_a",
                 furrow_radius_1d="R", lag_1d="1")
    for k, u in units.items():
        if k in out:
            out[k].attrs["units"] = u
    out.attrs.update(title="Reachable furrow depth per integrator and mesh regularisation", growth_factor=GROWTH)
    return out
