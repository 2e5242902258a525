r"""First-order ODE system of the axisymmetric active viscous cortex.

Derivation (full version: ``shared/design/AXISYM.md``; conventions of MODEL.md)
==============================================================================

Meridian (x(s), z(s)) in arc length s from the pole, tangent angle psi
(x' = cos psi, z' = sin psi), outward normal n = (sin psi, -cos psi) in the (x, z)
plane. Curvatures C1 = C_s^s = psi', C2 = C_phi^phi = sin psi / x, H = C1 + C2,
c = cos psi / x = (ln x)'. Velocity v = v^s e_s + v^n n (v^phi = 0).

Kinematics::

    u_s^s = v^s' + C1 v^n,      u_phi^phi = c v^s + C2 v^n,
    DH/Dt = -(x v^n')'/x - (C1^2 + C2^2) v^n + v^s H'.

Constitutive law (mixed components, isotropic active tension zeta, bending
moment M = eta_cb DH/Dt, normal tension t_n^s = M')::

    t_s^s     = eta_s (u_s - u_phi) + eta_b (u_s + u_phi) + zeta + M C1
    t_phi^phi = eta_s (u_phi - u_s) + eta_b (u_s + u_phi) + zeta + M C2

Force balance (tangential, normal; P = inside - outside pressure)::

    T' + c (t_s^s - t_phi^phi) + C1 M' = 0
    M'' + c M' - C1 t_s^s - C2 t_phi^phi = -P

State y = [v^s, T = t_s^s, v^n, w = v^n', M, Q = M', V] (7 components) and the
parameter P, with e = eta_s + eta_b, r = (eta_b - eta_s)/e, K = 4 eta_s eta_b / e,
T~ = T - zeta - C1 M, u_phi = c v^s + C2 v^n, t_phi^phi = zeta + C2 M + r T~ + K u_phi::

    v^s' = T~/e - r u_phi - C1 v^n
    T'   = -c [ (1 - r) T~ + (C1 - C2) M - K u_phi ] - C1 Q
    v^n' = w
    w'   = -c w - (C1^2 + C2^2) v^n + H' v^s - M / eta_cb
    M'   = Q
    Q'   = C1 T + C2 t_phi^phi - P - c Q
    V'   = 2 pi x v^n                          (volume rate of the cap 0..s)

The system is linear, y' = A(s) y + b(s) + d(s) P. The bending variables are the
physical M and Q (not DH/Dt and its derivative), so that the Q row is the normal
force balance in units of pressure and solve_bvp's residual control is not
dominated by a 1/eta_cb amplification (AXISYM.md section 8).

Pole (s = 0, x = 0) — a regular singular point, c ~ 1/s. With the regularity
conditions v^s = w = Q = 0 and kappa = C1(0) = C2(0)::

    v^s' = T~/(2 eta_b) - kappa v^n,   T' = 0,   v^n' = w,
    w'   = (-2 kappa^2 v^n - M/eta_cb) / 2,   M' = Q,
    Q'   = (2 kappa T - P) / 2,           V' = 0.

The ODE is integrated in the knot label of the shape splines (arc length up to
interpolation error): dy/ds_label = J f with J = |dX/ds_label|.

Fixed shape (v^n = 0 imposed, normal balance dropped): y = [v^s, T], the first two
rows with v^n = M = Q = 0. This is exact on a sphere (where H' = 0, so
M = eta_cb v^s H' = 0); on other fixed shapes it neglects the bending moment
eta_cb v^s H', a relative effect of order eta_cb.
"""

from __future__ import annotations

import functools

import numpy as np

from .shape import Geometry

__all__ = ["N_STATE", "STATE_NAMES", "deformable_coefficients", "fixed_coefficients", "Viscosities",
           "hoop_tension", "normal_force_linearisation", "normal_force_source"]

STATE_NAMES = ("v_s", "tension_ss", "v_n", "dv_n", "bending_moment", "normal_tension", "volume_rate")
N_STATE = len(STATE_NAMES)
VS, T, VN, W, M, Q, V = range(N_STATE)


class Viscosities:
    """The three viscosities (units of eta_s) and the combinations used by the ODE."""

    def __init__(self, eta_s: float, eta_b: float, eta_cb: float):
        self.eta_s = float(eta_s)
        self.eta_b = float(eta_b)
        self.eta_cb = float(eta_cb)
        self.e = self.eta_s + self.eta_b
        self.r = (self.eta_b - self.eta_s) / self.e
        self.K = 4.0 * self.eta_s * self.eta_b / self.e


def deformable_coefficients(geom: Geometry, zeta: np.ndarray, visc: Viscosities, points_first: bool = False,
                            without_volume: bool = False):
    """Coefficients of y' = A y + b + d P for the deformable shell.

    Parameters
    ----------
    geom : Geometry at m points
    zeta : array (m,), active tension at the same points
    visc : Viscosities
    points_first : bool
        Return A as (m, 7, 7) and b, d as (m, 7) (C-contiguous) instead of (7, 7, m), (7, m).
    without_volume : bool (with points_first)
        The 6 states without V: A (m, 6, 6), b, d (m, 6), contiguous, and a 4th result, the
        volume flux J 2 pi x (m,) of V' = flux v^n (V feeds back into no other row).

    Returns
    -------
    A : array (7, 7, m); b : array (7, m); d : array (7, m) — already multiplied by
    the parametrisation speed J, i.e. derivatives with respect to the knot label.
    """
    m = geom.s.size
    e, r, K, eta_cb = visc.e, visc.r, visc.K, visc.eta_cb
    c, c1, c2 = geom.c, geom.c1, geom.c2
    n = N_STATE - 1 if without_volume else N_STATE
    # the non-zero entries, one contiguous row each (then one multiplication by J and one scatter
    # into A: the same numbers as filling A entry by entry and multiplying A by J)
    entries = _A_ENTRIES if without_volume else _A_ENTRIES_V
    E = np.empty((len(entries) + 4, m))
    # v^s' = (T - zeta - C1 M)/e - r (c v^s + C2 v^n) - C1 v^n
    np.multiply(-r, c, out=E[0])  # VS, VS
    E[1] = 1.0 / e  # VS, T
    E[2] = -r * c2 - c1  # VS, VN
    np.divide(-c1, e, out=E[3])  # VS, M
    # T' = -c [(1 - r)(T - zeta - C1 M) + (C1 - C2) M - K (c v^s + C2 v^n)] - C1 Q
    E[4] = K * c * c  # T, VS
    np.multiply(-(1.0 - r), c, out=E[5])  # T, T
    E[6] = K * c * c2  # T, VN
    E[7] = -c * ((c1 - c2) - (1.0 - r) * c1)  # T, M
    np.negative(c1, out=E[8])  # T, Q
    # v^n' = w
    E[9] = 1.0  # VN, W
    # w' = -c w - (C1^2 + C2^2) v^n + H' v^s - M / eta_cb
    np.negative(c, out=E[10])  # W, W
    E[11] = -(c1 * c1 + c2 * c2)  # W, VN
    E[12] = geom.dH  # W, VS
    E[13] = -1.0 / eta_cb  # W, M
    # M' = Q
    E[14] = 1.0  # M, Q
    # Q' = C1 T + C2 [zeta + C2 M + r (T - zeta - C1 M) + K (c v^s + C2 v^n)] - P - c Q
    E[15] = c1 + r * c2  # Q, T
    E[16] = c2 * (c2 - r * c1)  # Q, M
    E[17] = K * c * c2  # Q, VS
    E[18] = K * c2 * c2  # Q, VN
    np.negative(c, out=E[19])  # Q, Q
    # V' = 2 pi x v^n
    flux = 2.0 * np.pi * geom.x
    if not without_volume:
        E[20] = flux  # V, VN
    nb = len(entries)
    # the sources: b (VS, T, Q rows) and d (Q row)
    np.divide(-zeta, e, out=E[nb])  # b VS
    E[nb + 1] = (1.0 - r) * c * zeta  # b T
    E[nb + 2] = (1.0 - r) * c2 * zeta  # b Q
    E[nb + 3] = -1.0  # d Q
    if np.any(geom.pole):
        _pole_limits_entries(E, entries, geom.pole, c1, zeta, visc)
        flux = np.where(geom.pole, 0.0, flux)  # the pole row V' = 0 (x = 0 there anyway)
    jac = geom.jac
    E *= jac
    A = np.zeros((m, n * n))
    A[:, _flat_index(entries, n)] = E[:nb].T
    A = A.reshape(m, n, n)
    b = np.zeros((m, n))
    d = np.zeros((m, n))
    b[:, (VS, T, Q)] = E[nb:nb + 3].T
    d[:, Q] = E[nb + 3]
    if without_volume:
        return A, b, d, flux * jac
    if points_first:
        return A, b, d
    return np.moveaxis(A, 0, 2), b.T, d.T


#: (row, column) of the non-zero entries of A, in the order deformable_coefficients fills them
_A_ENTRIES = ((VS, VS), (VS, T), (VS, VN), (VS, M), (T, VS), (T, T), (T, VN), (T, M), (T, Q), (VN, W), (W, W),
              (W, VN), (W, VS), (W, M), (M, Q), (Q, T), (Q, M), (Q, VS), (Q, VN), (Q, Q))
_A_ENTRIES_V = _A_ENTRIES + ((V, VN),)


@functools.lru_cache(maxsize=4)
def _flat_index(entries: tuple, n: int) -> np.ndarray:
    out = np.array([i * n + j for i, j in entries])
    out.flags.writeable = False
    return out


def _pole_limits_entries(E, entries, pole, kappa_all, zeta_all, visc: Viscosities) -> None:
    """The regular pole limits (as :func:`_pole_limits`) in the entry rows of deformable_coefficients."""
    pole = np.flatnonzero(pole)
    kappa = kappa_all[pole]
    zeta = zeta_all[pole]
    two_eta_b = 2.0 * visc.eta_b
    nb = len(entries)
    where = {entry: i for i, entry in enumerate(entries)}
    E[:, pole] = 0.0
    E[where[VS, T], pole] = 1.0 / two_eta_b
    E[where[VS, M], pole] = -kappa / two_eta_b
    E[where[VS, VN], pole] = -kappa
    E[nb, pole] = -zeta / two_eta_b  # b VS
    E[where[VN, W], pole] = 1.0
    E[where[W, VN], pole] = -kappa * kappa
    E[where[W, M], pole] = -0.5 / visc.eta_cb
    E[where[M, Q], pole] = 1.0
    E[where[Q, T], pole] = kappa
    E[nb + 3, pole] = -0.5  # d Q


def _pole_limits(A, b, d, pole, kappa_all, zeta_all, visc: Viscosities) -> None:
    """Overwrite the rows at the pole points by the regular limits (in place; points-first layout)."""
    pole = np.flatnonzero(pole)
    kappa = kappa_all[pole]
    zeta = zeta_all[pole]
    two_eta_b = 2.0 * visc.eta_b
    A[pole] = 0.0
    b[pole] = 0.0
    d[pole] = 0.0
    A[pole, VS, T] = 1.0 / two_eta_b
    A[pole, VS, M] = -kappa / two_eta_b
    A[pole, VS, VN] = -kappa
    b[pole, VS] = -zeta / two_eta_b
    A[pole, VN, W] = 1.0
    A[pole, W, VN] = -kappa * kappa
    A[pole, W, M] = -0.5 / visc.eta_cb
    A[pole, M, Q] = 1.0
    A[pole, Q, T] = kappa
    d[pole, Q] = -0.5


def fixed_coefficients(geom: Geometry, zeta: np.ndarray, visc: Viscosities):
    """Coefficients of y' = A y + b for the fixed shape, y = [v^s, T].

    Returns A : array (2, 2, m) and b : array (2, m), multiplied by J.
    """
    m = geom.s.size
    e, r, K = visc.e, visc.r, visc.K
    c = geom.c
    A = np.zeros((2, 2, m))
    b = np.zeros((2, m))
    A[0, 0] = -r * c
    A[0, 1] = 1.0 / e
    b[0] = -zeta / e
    A[1, 0] = K * c * c
    A[1, 1] = -(1.0 - r) * c
    b[1] = (1.0 - r) * c * zeta
    pole = geom.pole
    if np.any(pole):
        A[:, :, pole] = 0.0
        b[:, pole] = 0.0
        A[0, 1, pole] = 1.0 / (2.0 * visc.eta_b)
        b[0, pole] = -zeta[pole] / (2.0 * visc.eta_b)
    A *= geom.jac
    b *= geom.jac
    return A, b


# ---------------------------------------------------------------------------------------------
# The normal force at a moved shape (used by the implicit integrators)
#
# Displacing the shape along its normal by u(s) changes the curvatures by (first order, arc
# length sigma, ' = d/dsigma)
#
#     dC1 = -(u'' + C1^2 u),      dC2 = -((cos psi / x) u' + C2^2 u),
#
# (their sum is dH = -(Delta_s + C:C) u, AXISYM.md section 2), so the normal force C_ab t^ab of
# the Q row, at fixed tensions T = t_s^s and t_phi^phi, changes by  T dC1 + t_phi^phi dC2.  With
# u = (a time step) x v^n, u' = w and u'' = v^n'' = f_W (the w row of the system), this is linear
# in the state. At the pole (c u' -> u''(0), t_phi^phi = T, and the Q row halved) it reads
# -T (u''(0) + kappa^2 u), with u''(0) the pole limit of the w row.


def hoop_tension(geom: Geometry, zeta: np.ndarray, y: np.ndarray, visc: Viscosities) -> np.ndarray:
    """The azimuthal tension t_phi^phi (eta_s / t_a) from the state y (rows as STATE_NAMES, m points).

    t_phi^phi = zeta + C2 M + r (T - zeta - C1 M) + K (c v^s + C2 v^n); at the pole t_phi^phi = T.
    """
    tilde = y[T] - zeta - geom.c1 * y[M]
    u_phi = geom.c * y[VS] + geom.c2 * y[VN]
    hoop = zeta + geom.c2 * y[M] + visc.r * tilde + visc.K * u_phi
    return np.where(geom.pole, y[T], hoop)


def normal_force_linearisation(geom: Geometry, a: np.ndarray, tension: np.ndarray, hoop: np.ndarray) -> np.ndarray:
    """Row G (m, k): J (T dC1[v^n] + t_phi^phi dC2[v^n]) = G y for a unit-time normal displacement v^n.

    Parameters
    ----------
    geom : Geometry at m points
    a : array (m, k, k), k >= 6: the label-form coefficients J A (rows/columns as STATE_NAMES)
    tension, hoop : arrays (m,): the (frozen) tensions t_s^s, t_phi^phi

    Adding dt * G to the Q row of J A makes the normal balance act on the shape moved by
    dt v^n n, linearised (fixed tensions). Units: G y in eta_s / (R^2 t_a) per t_a.
    """
    jac, c1, c2 = geom.jac, geom.c1, geom.c2
    g = -tension[:, None] * a[:, W, :]
    g[:, VN] -= jac * (tension * c1 * c1 + hoop * c2 * c2)
    g[:, W] -= jac * hoop * geom.c
    pole = geom.pole
    if np.any(pole):
        g[pole] = -tension[pole, None] * a[pole, W, :]
        g[pole, VN] -= (jac * tension * c1 * c1)[pole]
    return g


def normal_force_source(geom: Geometry, tension: np.ndarray, hoop: np.ndarray, u: np.ndarray,
                        du: np.ndarray, ddu: np.ndarray) -> np.ndarray:
    """J (T dC1[u] + t_phi^phi dC2[u]) for a given normal displacement field u (m,).

    u, du, ddu : u and its first and second derivatives along the arc length at the points.
    The Q-row source of the same linearisation as :func:`normal_force_linearisation`.
    """
    jac, c1, c2 = geom.jac, geom.c1, geom.c2
    src = -jac * (tension * (ddu + c1 * c1 * u) + hoop * (geom.c * du + c2 * c2 * u))
    pole = geom.pole
    if np.any(pole):
        src[pole] = -(jac * tension * (ddu + c1 * c1 * u))[pole]
    return src

