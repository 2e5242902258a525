"""Exact solutions of the active viscous cortex on a sphere (MODEL.md §3, AXISYM.md §9).

A sphere of radius ``R`` centred at ``center`` carries an active tension
``zeta = zeta0 + sum_lm c_lm Y_lm`` expanded in real orthonormal spherical harmonics.
For every ``l >= 2`` the flow of one mode is

    v = c_lm * ( v1_l * R grad_s Y_lm  +  vn_l * Y_lm * n ),

with ``n`` the outward unit normal and ``R grad_s Y = d_theta Y e_theta +
(sin theta)^-1 d_phi Y e_phi`` the unit-sphere surface gradient (see
:func:`sphere_mode_response` for ``v1_l``, ``vn_l``). ``l = 0`` only sets the
pressure ``P = 2 zeta_mean / R``; ``l = 1`` is fixed by the no-translation /
no-rotation constraints and is rejected.

Conventions
-----------
* Spherical angles of the direction ``u = (X - center) / |X - center|``: polar angle
  ``theta`` from ``+z`` (``cos theta = u_z``), azimuth ``phi = atan2(u_y, u_x)``.
  Only the direction of a point is used, never its distance from the centre
  (points need not lie exactly on the sphere; they must differ from the centre).
* ``P_l^m`` includes the Condon-Shortley phase ``(-1)^m`` (as ``scipy.special``).
  With scipy's complex ``Y_l^m = N_lm P_l^m(cos theta) e^{i m phi}``
  (``scipy.special.sph_harm_y(l, m, theta, phi)``) the real harmonics are

      Y_lm = sqrt(2) Re Y_l^m     (m > 0)
      Y_l0 = Y_l^0                (m = 0)
      Y_lm = sqrt(2) Im Y_l^|m|   (m < 0)

  and ``int Y_lm Y_l'm' dOmega = delta_ll' delta_mm'`` over the unit sphere.
* Evaluation is singularity free: ``P_l^m(z) = (1 - z^2)^{m/2} Q_l^m(z)`` with a
  polynomial ``Q_l^m`` and ``sin^m(theta) e^{i m phi} = (u_x + i u_y)^m``, so
  ``Y_lm`` is a polynomial ``F(u)`` of the unit vector. The surface gradient is the
  tangential projection ``(I - u u^T) grad F(u)`` of its Cartesian gradient: exact
  and finite at the poles. ``Q_l^m`` (normalised) comes from the stable three-term
  recurrence in ``l``; its ``z``-derivative from ``dQ_l^m/dz = -Q_l^{m+1}``.

Units: lengths in R, viscosities in eta_s, tensions in zeta units; velocities
returned are in (tension x length / viscosity), e.g. R zeta / eta_s.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from cortex.checks import finite as _check_finite
from cortex.checks import integer as _check_int
from cortex.checks import nonnegative as _check_nonnegative
from cortex.checks import positive as _check_positive

__all__ = [
    "real_sph_harm",
    "real_sph_harm_grad",
    "zeta_from_modes",
    "sphere_mode_response",
    "fixed_sphere_velocity",
    "deformable_sphere_velocity",
    "sphere_pressure",
    "error_norms",
    "random_modes",
]


# --------------------------------------------------------------------------- validation


def _check_lm(l, m):
    l = _check_int("l", l, 0)
    m = _check_int("m", m)
    if abs(m) > l:
        raise ValueError(f"m must satisfy |m| <= l (l={l}), got m={m!r}")
    return l, m


def _check_center(center):
    try:
        c = np.asarray(center, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"center must be a finite 3-vector, got {center!r}") from None
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise ValueError(f"center must be a finite 3-vector, got {center!r}")
    return c


def _unit_directions(points, center):
    """Return the (N, 3) unit directions of ``points - center`` (validated)."""
    c = _check_center(center)
    try:
        p = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("points must be a real array of shape (N, 3)") from None
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("points must be finite (found NaN or inf)")
    d = p - c
    r = np.linalg.norm(d, axis=1)
    if np.any(r == 0.0):
        raise ValueError("points must differ from center (direction undefined)")
    return d / r[:, None]


def _check_modes(modes):
    """Validate a {(l, m): coefficient} dict; return a list of (l, m, c)."""
    if not isinstance(modes, dict):
        raise ValueError(f"modes must be a dict {{(l, m): coefficient}}, got {type(modes).__name__}")
    out = []
    for key, coef in modes.items():
        if not (isinstance(key, tuple) and len(key) == 2):
            raise ValueError(f"modes keys must be (l, m) tuples, got {key!r}")
        try:
            l, m = _check_lm(*key)
        except ValueError as exc:
            raise ValueError(f"modes key {key!r}: {exc}") from None
        if isinstance(coef, (complex, np.complexfloating)) and not isinstance(coef, numbers.Real):
            raise ValueError(f"modes[{key!r}] must be a real number, got {coef!r}")
        c = _check_finite(f"modes[{key!r}]", coef)
        out.append((l, m, c))
    return out


# --------------------------------------------------------------------------- harmonics


def _qbar(l, m, z):
    """Normalised polynomial part of P_l^m: N_lm P_l^m(z) = (1-z^2)^{m/2} Qbar_l^m(z).

    ``m >= 0``; N_lm = sqrt((2l+1)/(4 pi) (l-m)!/(l+m)!); Condon-Shortley phase included.
    Returns zeros if m > l. Shape of ``z``.
    """
    z = np.asarray(z, dtype=float)
    if m > l:
        return np.zeros_like(z)
    # Qbar_m^m = (-1)^m sqrt((2m+1)/(4 pi) prod_{k=1}^m (2k-1)/(2k))
    c = math.sqrt(1.0 / (4.0 * math.pi))
    for k in range(1, m + 1):
        c *= -math.sqrt((2.0 * k + 1.0) / (2.0 * k))
    q_prev = np.full_like(z, c)  # l = m
    if l == m:
        return q_prev
    q = z * math.sqrt(2.0 * m + 3.0) * q_prev  # l = m + 1
    for ll in range(m + 2, l + 1):
        a = math.sqrt((4.0 * ll * ll - 1.0) / (ll * ll - m * m))
        b = math.sqrt(((ll - 1.0) ** 2 - m * m) / (4.0 * (ll - 1.0) ** 2 - 1.0))
        q_prev, q = q, a * (z * q - b * q_prev)
    return q


def _azimuthal(mabs, x, y):
    """Re and Im of (x + i y)^mabs (= sin^m(theta) cos / sin (m phi) on the unit sphere)."""
    w = np.ones_like(x) + 0j
    base = x + 1j * y
    for _ in range(mabs):
        w = w * base
    return w.real, w.imag


def _harm_and_grad(l, m, u, want_grad):
    x, y, z = u[:, 0], u[:, 1], u[:, 2]
    mabs = abs(m)
    scale = math.sqrt(2.0) if m != 0 else 1.0
    q = scale * _qbar(l, mabs, z)
    re, im = _azimuthal(mabs, x, y)
    az = re if m >= 0 else im
    Y = q * az
    if not want_grad:
        return Y, None
    # dQbar_l^m/dz = -sqrt((l+m+1)(l-m)) Qbar_l^{m+1}
    dq = -scale * math.sqrt((l + mabs + 1.0) * (l - mabs)) * _qbar(l, mabs + 1, z) if mabs < l else np.zeros_like(z)
    # derivatives of Re/Im (x+iy)^m: d_x w = m w', d_y w = i m w', w' = (x+iy)^(m-1)
    if mabs == 0:
        dax = np.zeros_like(x)
        day = np.zeros_like(x)
    else:
        re1, im1 = _azimuthal(mabs - 1, x, y)
        if m > 0:  # Re
            dax, day = mabs * re1, -mabs * im1
        else:  # Im
            dax, day = mabs * im1, mabs * re1
    g = np.stack([q * dax, q * day, dq * az], axis=1)
    g -= np.sum(g * u, axis=1)[:, None] * u
    return Y, g


def real_sph_harm(l, m, points, center=(0.0, 0.0, 0.0)):
    """Real orthonormal spherical harmonic Y_lm of the direction of ``points - center``.

    Parameters
    ----------
    l, m : int
        Degree ``l >= 0`` and order ``|m| <= l``.
    points : array_like, shape (N, 3)
        Cartesian points (any length unit); only the direction from ``center`` is used.
    center : array_like, shape (3,)

    Returns
    -------
    ndarray, shape (N,)
        Dimensionless; unit-sphere normalisation ``int Y_lm^2 dOmega = 1``.
        ``m > 0``: sqrt(2) N_lm P_l^m(cos theta) cos(m phi); ``m < 0``:
        sqrt(2) N_l|m| P_l^|m|(cos theta) sin(|m| phi); ``m = 0``: N_l0 P_l(cos theta);
        P_l^m with the Condon-Shortley phase (module docstring).
    """
    l, m = _check_lm(l, m)
    u = _unit_directions(points, center)
    return _harm_and_grad(l, m, u, False)[0]


def real_sph_harm_grad(l, m, points, center=(0.0, 0.0, 0.0)):
    """Unit-sphere surface gradient of Y_lm, ``d_theta Y e_theta + (sin theta)^-1 d_phi Y e_phi``.

    Equal to ``R grad_s Y_lm`` on a sphere of radius R. Exact and finite everywhere,
    including the poles (points on the z axis through ``center``).

    Parameters
    ----------
    l, m, points, center : as in :func:`real_sph_harm`.

    Returns
    -------
    ndarray, shape (N, 3)
        Cartesian components of a vector tangent to the sphere at each point
        (dimensionless).
    """
    l, m = _check_lm(l, m)
    u = _unit_directions(points, center)
    return _harm_and_grad(l, m, u, True)[1]


def zeta_from_modes(modes, points, zeta0=0.0, center=(0.0, 0.0, 0.0)):
    """Active tension ``zeta = zeta0 + sum c_lm Y_lm`` at ``points``.

    Parameters
    ----------
    modes : dict {(l, m): float}
        Coefficients of the real orthonormal harmonics (tension units).
    points : array_like, shape (N, 3)
    zeta0 : float
        Uniform background tension.
    center : array_like, shape (3,)

    Returns
    -------
    ndarray, shape (N,)
    """
    terms = _check_modes(modes)
    zeta0 = _check_finite("zeta0", zeta0)
    u = _unit_directions(points, center)
    zeta = np.full(u.shape[0], zeta0)
    for l, m, c in terms:
        zeta += c * _harm_and_grad(l, m, u, False)[0]
    return zeta


# --------------------------------------------------------------------------- flows


def sphere_mode_response(l, eta_s, eta_b, eta_cb=0.0, radius=1.0, fixed=False, friction=0.0):
    """Velocity of one harmonic per unit coefficient: ``v = v1 R grad_s Y_lm + vn Y_lm n``.

    Deformable sphere (volume conserved; MODEL.md §3, AXISYM.md §9), a = l(l+1),
    eps = eta_cb (a - 2) / R^2::

        vn = -R / [2 eta_b + eps (a eta_b / (2 eta_s) + (a + 2) / 2)],
        v1 = -eps vn / (2 eta_s)

    (eta_cb = 0: S2.27, vn = -R/(2 eta_b), v1 = 0). Fixed sphere (v^n = 0 imposed,
    S2.28, independent of eta_cb)::

        v1 = R / ((eta_s + eta_b) a - 2 eta_s),   vn = 0

    With friction γ against a fluid at rest (force density −γ v; the rigid-mode constraints
    are then absent), k = (eta_s + eta_b) a − 2 eta_s, the tangential and normal projections
    of the force balance read (per unit zeta_lm)::

        (k + γR²) v1 − (2 eta_b + 2 eps) vn = R
        eta_b a v1 − (2 eta_b + γR²/2 + (a + 2) eps / 2) vn = R

    (fixed sphere: v1 = R / (k + γR²)); with γ > 0 the l = 1 modes are determined too.

    Parameters
    ----------
    l : int
        Degree; ``l = 0`` gives (0, 0) (a uniform tension only sets P); ``l = 1``
        raises ValueError (fixed by the rigid-mode constraints, not a flow).
    eta_s, eta_b : float > 0
        Shear and bulk viscosity.
    eta_cb : float >= 0
        Bending (curvature-rate) viscosity, units eta_s R^2.
    radius : float > 0
    fixed : bool
    friction : float >= 0
        Friction coefficient γ with the outer fluid (at rest), units eta_s / R^2.

    Returns
    -------
    (v1, vn) : tuple of float
        Velocity per unit zeta_lm, in units of R / eta_s (length / viscosity).
    """
    l = _check_int("l", l, 0)
    eta_s = _check_positive("eta_s", eta_s)
    eta_b = _check_positive("eta_b", eta_b)
    eta_cb = _check_nonnegative("eta_cb", eta_cb)
    R = _check_positive("radius", radius)
    gamma = _check_nonnegative("friction", friction) * R**2
    if l == 1 and gamma == 0:
        raise ValueError("l=1 is fixed by the rigid-mode constraints, not a flow (got l=1)")
    if l == 0:
        return 0.0, 0.0
    a = l * (l + 1.0)
    k = (eta_s + eta_b) * a - 2.0 * eta_s
    if fixed:
        return R / (k + gamma), 0.0
    eps = eta_cb * (a - 2.0) / R**2
    if gamma == 0:
        vn = -R / (2.0 * eta_b + eps * (a * eta_b / (2.0 * eta_s) + (a + 2.0) / 2.0))
        return -eps * vn / (2.0 * eta_s), vn
    matrix = np.array([[k + gamma, -(2.0 * eta_b + 2.0 * eps)],
                       [eta_b * a, -(2.0 * eta_b + gamma / 2.0 + (a + 2.0) * eps / 2.0)]])
    v1, vn = np.linalg.solve(matrix, [R, R])
    return float(v1), float(vn)


def _sphere_velocity(points, modes, eta_s, eta_b, eta_cb, radius, center, fixed, friction=0.0):
    terms = _check_modes(modes)
    eta_s = _check_positive("eta_s", eta_s)
    eta_b = _check_positive("eta_b", eta_b)
    eta_cb = _check_nonnegative("eta_cb", eta_cb)
    R = _check_positive("radius", radius)
    friction = _check_nonnegative("friction", friction)
    u = _unit_directions(points, center)
    for l, _m, _c in terms:
        if l == 1 and friction == 0:
            raise ValueError("modes with l=1 are fixed by the rigid-mode constraints, not a flow (got l=1)")
    v = np.zeros_like(u)
    for l, m, c in terms:
        if l == 0 or c == 0.0:
            continue
        v1, vn = sphere_mode_response(l, eta_s, eta_b, eta_cb, R, fixed=fixed, friction=friction)
        Y, G = _harm_and_grad(l, m, u, True)
        v += c * (v1 * G + vn * Y[:, None] * u)
    return v


def fixed_sphere_velocity(points, modes, eta_s=1.0, eta_b=1.0, radius=1.0, center=(0.0, 0.0, 0.0), friction=0.0):
    """Exact tangential flow on a fixed (rigid, v^n = 0) sphere, S2.28.

    ``v = sum c_lm R / ((eta_s + eta_b) l(l+1) - 2 eta_s) * R grad_s Y_lm``.

    Parameters
    ----------
    points : array_like, shape (N, 3)   points on the sphere (direction used)
    modes : dict {(l, m): float}         zeta coefficients; l = 0 ignored, l = 1 -> ValueError
    eta_s, eta_b : float > 0
    radius : float > 0
    center : array_like, shape (3,)

    Returns
    -------
    ndarray, shape (N, 3)   Cartesian velocity (R zeta / eta_s units).
    """
    return _sphere_velocity(points, modes, eta_s, eta_b, 0.0, radius, center, True, friction)


def deformable_sphere_velocity(points, modes, eta_s=1.0, eta_b=1.0, eta_cb=0.0, radius=1.0,
                               center=(0.0, 0.0, 0.0), friction=0.0):
    """Exact flow on a deformable, volume-conserving sphere (S2.27 with the eta_cb correction).

    ``v = sum c_lm (v1_l R grad_s Y_lm + vn_l Y_lm n)`` with (v1_l, vn_l) from
    :func:`sphere_mode_response`; ``n`` the outward normal (direction from ``center``).

    Parameters
    ----------
    points : array_like, shape (N, 3)
    modes : dict {(l, m): float}         l = 0 ignored, l = 1 -> ValueError
    eta_s, eta_b : float > 0
    eta_cb : float >= 0
    radius : float > 0
    center : array_like, shape (3,)

    Returns
    -------
    ndarray, shape (N, 3)   Cartesian velocity (R zeta / eta_s units).
    """
    return _sphere_velocity(points, modes, eta_s, eta_b, eta_cb, radius, center, False, friction)


def sphere_pressure(modes, zeta0=0.0, radius=1.0):
    """Pressure difference (inside - outside) ``P = 2 zeta_mean / R``.

    ``zeta_mean = zeta0 + c_00 Y_00 = zeta0 + c_00 / sqrt(4 pi)`` is the mean of zeta
    over the sphere. Same for the fixed and the deformable sphere and any eta_cb.

    Returns
    -------
    float   (tension / length units)
    """
    terms = _check_modes(modes)
    zeta0 = _check_finite("zeta0", zeta0)
    R = _check_positive("radius", radius)
    mean = zeta0 + sum(c for l, m, c in terms if l == 0) / math.sqrt(4.0 * math.pi)
    return 2.0 * mean / R


# --------------------------------------------------------------------------- errors, helpers


def error_norms(v, v_exact, weights):
    """Relative node-area-weighted errors of MODEL.md §3.

    ``E2 = sqrt(sum A |v - v_ex|^2) / sqrt(sum A |v_ex|^2)``,
    ``Einf = max |v - v_ex| / max |v_ex|``.

    Parameters
    ----------
    v, v_exact : array_like, shape (N, 3) or (N,)   (same shape)
    weights : array_like, shape (N,)   node areas A_nu, finite and >= 0

    Returns
    -------
    (E2, Einf) : tuple of float (dimensionless)
    """
    v = np.asarray(v, dtype=float)
    ve = np.asarray(v_exact, dtype=float)
    w = np.asarray(weights, dtype=float)
    if v.ndim not in (1, 2) or (v.ndim == 2 and v.shape[1] != 3):
        raise ValueError(f"v must have shape (N, 3) or (N,), got shape {v.shape}")
    if ve.shape != v.shape:
        raise ValueError(f"v_exact must have the shape of v {v.shape}, got shape {ve.shape}")
    if w.shape != (v.shape[0],):
        raise ValueError(f"weights must have shape ({v.shape[0]},), got shape {w.shape}")
    if v.shape[0] == 0:
        raise ValueError("v must contain at least one point, got N=0")
    for name, arr in (("v", v), ("v_exact", ve), ("weights", w)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite (found NaN or inf)")
    if np.any(w < 0):
        raise ValueError("weights must be non-negative")
    d = v - ve
    if v.ndim == 2:
        dn = np.linalg.norm(d, axis=1)
        en = np.linalg.norm(ve, axis=1)
    else:
        dn = np.abs(d)
        en = np.abs(ve)
    den2 = float(np.sum(w * en**2))
    deninf = float(np.max(en))
    if den2 <= 0.0 or deninf <= 0.0:
        raise ValueError("v_exact must be non-zero (with positive weight) for relative errors")
    return math.sqrt(float(np.sum(w * dn**2)) / den2), float(np.max(dn)) / deninf


def random_modes(l_values=(2, 3, 4), seed=0, scale=1.0):
    """Reproducible mode mixture: every (l, m), m = -l..l, for l in ``l_values``.

    Coefficients are ``scale * N(0, 1)`` from ``numpy.random.default_rng(seed)``,
    drawn in the order of ``l_values`` and increasing m.

    Returns
    -------
    dict {(l, m): float}
    """
    try:
        ls = list(l_values)
    except TypeError:
        raise ValueError(f"l_values must be an iterable of integers >= 0, got {l_values!r}") from None
    ls = [_check_int("l_values entry", l, 0) for l in ls]
    seed = _check_int("seed", seed, 0)
    scale = _check_finite("scale", scale)
    rng = np.random.default_rng(seed)
    modes = {}
    for l in ls:
        for m in range(-l, l + 1):
            modes[(l, m)] = scale * float(rng.standard_normal())
    return modes


def sphere_test_case(points, fixed, eta_s=1.0, eta_b=1.0, eta_cb=0.0, seed=1, zeta0=1.0,
                     l_values=(2, 3, 4), radius=1.0, center=(0.0, 0.0, 0.0)):
    """The validation case of MODEL.md §3: ζ = zeta0 + a seeded l = 2..4 mixture on a sphere.

    Returns ``(zeta (N,), v_exact (N, 3), P_exact)`` for the fixed (``fixed=True``) or the
    deformable sphere; the mixture is :func:`random_modes` ``(l_values, seed)``.
    """
    modes = random_modes(l_values, seed=seed)
    zeta = zeta_from_modes(modes, points, zeta0, center)
    if fixed:
        v_exact = fixed_sphere_velocity(points, modes, eta_s, eta_b, radius, center)
    else:
        v_exact = deformable_sphere_velocity(points, modes, eta_s, eta_b, eta_cb, radius, center)
    return zeta, v_exact, sphere_pressure(modes, zeta0, radius)
