"""Scenes as data: named parameter sets of a run (MODEL.md §5).

A scene is a partial run configuration (the keys of ``cortex/schemas/run.yaml``) that
:func:`cortex.config.resolve` lays over the schema defaults before the user's own values,
plus the models that can run it.  The active-tension pattern of a scene is built from its
``active`` section by :func:`initial_tension`, one function for every model: it only needs
the polar angle about the division axis on the initial unit sphere (and, for harmonic
patterns, the positions).

An entry's ``observables`` (:data:`OBSERVABLES`) name the extra per-step diagnostics the 3D
model records for it (:mod:`cortex.dynamics`).  The division axis of every 3D scene is
``active.axis`` rotated about e_y toward e_x by ``active.tilt`` degrees (:func:`tilted_axis`).

Adding a scene = adding an entry here (and, if it needs a new kind of ζ pattern, a branch of
:func:`initial_tension` driven by its ``active`` keys, not by its name).

>>> sorted(SCENES)
['folds', 'furrow', 'furrow-shear', 'sphere-harmonics']
>>> SCENES["furrow"]["defaults"]["active"]["zeta_hat"]
9.0
"""

from __future__ import annotations

import numpy as np

#: name -> {"description", "models" (that can run it), "defaults" (a partial run config)}
SCENES: dict[str, dict] = {
    "furrow": {
        "description": "cleavage furrow: an equatorial ring of active tension "
                       "zeta0 + zeta_hat exp(-sigma |s - pi R/2|^p) about the division axis (MODEL.md §5)",
        "models": ("3d", "axisymmetric"),
        "axisymmetric": True,
        "defaults": {
            "active": {"zeta0": 1.0, "zeta_hat": 9.0, "sigma": 10.0, "p": 2.0},
            # dt for the default (implicit) integrators: bdf2 in 3D (stable to ~25x the explicit
            # limit, 2562 nodes), rosenbrock2 in 1D (furrow radius within 1.4e-4 of dt -> 0)
            "time": {"t_end": 5.0, "furrow_stop": 0.3, "dt": 5.0e-3},
        },
    },
    "sphere-harmonics": {
        "description": "sphere with zeta = zeta0 + sum of real spherical harmonics Y_lm (MODEL.md §3); "
                       "by default one step (the instantaneous flow), longer with time.t_end",
        "models": ("3d",),
        "axisymmetric": False,
        "defaults": {
            "active": {"zeta0": 1.0, "zeta_hat": 0.0, "seed": 1, "degrees": [2, 3, 4]},
            "time": {"t_end": 1.0e-3, "dt": 1.0e-3, "furrow_stop": 0.0, "save_every": 1,
                     "integrator": "explicit-euler"},  # the instantaneous flow of the sphere
        },
    },
    "furrow-shear": {
        "description": "the furrow with friction gamma against an outer fluid in simple shear "
                       "u_ext = shear_rate (X.e_z) e_x, the division axis tilted about e_y toward e_x by "
                       "active.tilt degrees; observable: the orientation of the division and long axes (MODEL.md §5)",
        "models": ("3d",),
        "axisymmetric": False,
        "observables": ("orientation", "folds"),
        "defaults": {
            "physics": {"friction": 1.0, "shear_rate": 1.0},
            "active": {"zeta0": 1.0, "zeta_hat": 9.0, "sigma": 10.0, "p": 2.0, "tilt": 30.0},
            "time": {"dt": 2.0e-3, "t_end": 1.5, "furrow_stop": 0.3, "save_every": 25},
        },
    },
    "folds": {
        "description": "a strong non-axisymmetric pattern zeta = zeta0 + 10 Y_44 whose four high-tension lobes "
                       "buckle the surface inward (negative mean curvature along the equator); or several "
                       "contractile rings with active.rings (set active.modes: null); observables: folded area "
                       "(H < 0) and the minimum mean curvature (MODEL.md §5). Measured at 642 nodes: the first "
                       "fold at t = 0.118, a grid-scale mode (status unstable) at t = 0.294",
        "models": ("3d",),
        "axisymmetric": False,
        "observables": ("folds",),
        "defaults": {
            "active": {"zeta0": 1.0, "zeta_hat": 0.0, "modes": [[4, 4, 10.0]]},
            "time": {"dt": 1.0e-3, "t_end": 0.25, "furrow_stop": 0.0, "save_every": 25},
        },
    },
}

#: observables a scene records beyond the common diagnostics (see :mod:`cortex.dynamics`):
#: ``orientation`` (division_axis, long_axis, axis_angle, inclinations; the furrow radius and pole
#: distance measured about the current division axis), ``folds`` (folded_area, min_mean_curvature).
OBSERVABLES = ("orientation", "folds")


def tilted_axis(axis, tilt_degrees: float) -> np.ndarray:
    """``axis`` (normalised) rotated about e_y by ``tilt_degrees``, e_z toward e_x.

    >>> tilted_axis([0, 0, 1], 90.0).round(12).tolist()
    [1.0, 0.0, 0.0]
    >>> tilted_axis([0, 0, 1], 30.0).round(6).tolist()
    [0.5, 0.0, 0.866025]
    """
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    t = np.radians(float(tilt_degrees))
    c, s = np.cos(t), np.sin(t)
    rot = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return rot @ a


def polar_angle(points: np.ndarray, axis, center=None) -> np.ndarray:
    """Polar angle θ ∈ [0, π] of each point about ``axis`` through ``center`` (default: origin)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    x = np.asarray(points, dtype=float) - (0.0 if center is None else np.asarray(center, dtype=float))
    cos = np.einsum("ni,i->n", x, a) / np.linalg.norm(x, axis=1)
    return np.arccos(np.clip(cos, -1.0, 1.0))


def ring_tension(arc: np.ndarray, zeta_hat: float, sigma: float, p: float, position: float = 0.5 * np.pi):
    """One contractile ring: ζ̂ exp(−σ |s − s_ring|^p), s the arc length from the pole (R)."""
    return zeta_hat * np.exp(-sigma * np.abs(np.asarray(arc, dtype=float) - position) ** p)


def harmonic_modes(active: dict) -> dict:
    """{(l, m): coefficient} of a config's ``active.modes`` ([l, m, c] triples) or
    ``active.seed`` + ``active.degrees`` (N(0,1) coefficients, :func:`cortex.exact.random_modes`)."""
    from cortex import exact

    if active.get("modes"):
        return {(int(l), int(m)): float(c) for l, m, c in active["modes"]}
    if active.get("degrees"):
        return exact.random_modes(tuple(int(l) for l in active["degrees"]), seed=int(active.get("seed") or 0))
    return {}


def initial_tension(active: dict, theta: np.ndarray, points: np.ndarray | None = None) -> np.ndarray:
    """The active tension ζ at t = 0 from a resolved ``active`` section [η_s/t_a].

    ``theta``: polar angle about the division axis on the initial unit sphere (s = Rθ, R = 1);
    ``points``: the unit-sphere positions (needed only for harmonic patterns, 3D).

    ζ = ζ_0 + ζ̂ exp(−σ|s − π/2|^p) + Σ c_lm Y_lm without ``active.rings``, and
    ζ = ζ_0 + Σ_rings ζ̂_k exp(−σ_k|s − s_k|^p_k) + Σ c_lm Y_lm with them (the rings replace
    the single equatorial ring, as the run schema says; s_k = the ring's ``position`` in radians).

    >>> z = initial_tension({"zeta0": 1.0, "zeta_hat": 9.0, "sigma": 10.0, "p": 2.0}, np.array([0.0, np.pi / 2]))
    >>> z.round(6).tolist()
    [1.0, 10.0]
    >>> rings = [{"position": 45.0, "zeta_hat": 2.0, "sigma": 10.0, "p": 2.0}]
    >>> initial_tension({"zeta0": 1.0, "zeta_hat": 9.0, "sigma": 10.0, "p": 2.0, "rings": rings},
    ...                 np.radians([45.0, 90.0])).round(4).tolist()
    [3.0, 1.0042]
    """
    theta = np.asarray(theta, dtype=float)
    zeta = np.full(theta.shape, float(active.get("zeta0", 1.0)))
    if active.get("zeta_hat") and not active.get("rings"):
        zeta += ring_tension(theta, float(active["zeta_hat"]), float(active["sigma"]), float(active["p"]))
    for ring in active.get("rings") or ():
        zeta += ring_tension(theta, float(ring["zeta_hat"]), float(ring["sigma"]), float(ring["p"]),
                             np.radians(float(ring["position"])))
    modes = harmonic_modes(active)
    if modes:
        if points is None:
            raise ValueError("active.modes: a harmonic pattern needs the 3D model (node positions)")
        from cortex import exact

        zeta += exact.zeta_from_modes(modes, np.asarray(points, dtype=float), zeta0=0.0)
    return zeta
