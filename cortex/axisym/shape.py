"""Meridian of an up-down symmetric axisymmetric shape, and its differential geometry.

The surface is X(s, phi) = (x(s) cos phi, x(s) sin phi, z(s)); the half meridian
runs from the pole (s = 0, x = 0, z < 0) to the equator (s = L_h, z = 0), with s
the arc length (units of R). It is stored as N + 1 knots uniform in s and
interpolated by quintic splines with the exact reflection parities
(x odd/even, z even/odd about pole/equator; see :mod:`cortex.axisym.splines`).

The knot label s is arc length only up to the interpolation error, so all
geometric quantities are computed in parametrisation-invariant form
(AXISYM.md section 1): with ' = d/ds of the label and J = |X'|,

    cos psi = x'/J,  sin psi = z'/J,  C1 = (x' z'' - z' x'') / J^3,
    C2 = sin psi / x,  H = C1 + C2,
    dC2/ds_true = (cos psi / x)(C1 - C2),  c = d ln x / ds_true = x' / (J x).

The ODE (cortex.axisym.ode) is written in the label s as dy/ds = J f(y), so it
is consistent even where J differs from 1 by round-off.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .splines import EVEN, ODD, ParitySpline, joined

__all__ = ["Geometry", "Shape", "sphere", "shape_from_samples"]

# 6-point Gauss-Legendre rule on [0, 1], for arc lengths, areas and volumes.
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(6)
GL_NODES = 0.5 * (_GL_NODES + 1.0)
GL_WEIGHTS = 0.5 * _GL_WEIGHTS


@dataclass(frozen=True)
class Geometry:
    """Geometric coefficients of the meridian at m points (all arrays of shape (m,)).

    Attributes
    ----------
    s : knot-label positions (~ arc length from the pole, units of R)
    x, z : cylindrical radius and height (R)
    jac : J = |dX/ds| (dimensionless, 1 up to interpolation error)
    cos_psi, sin_psi : tangent angle psi: e_s = (cos psi, sin psi) in the (x, z) plane
    c1, c2 : meridional and azimuthal curvature C_s^s, C_phi^phi (1/R); at the
        pole both equal the polar curvature kappa
    dH : dH/ds along the true arc length (1/R^2)
    c : d ln x / ds_true = cos psi / x (1/R); 0 where ``pole`` is True
    pole : boolean mask of the points at the pole (s == 0), where the ODE uses the
        analytic limits
    """

    s: np.ndarray
    x: np.ndarray
    z: np.ndarray
    jac: np.ndarray
    cos_psi: np.ndarray
    sin_psi: np.ndarray
    c1: np.ndarray
    c2: np.ndarray
    dH: np.ndarray
    c: np.ndarray
    pole: np.ndarray


class Shape:
    """Half meridian given at N + 1 knots uniform in arc length.

    Parameters
    ----------
    x, z : arrays (N + 1,)
        Knot positions from the pole (x[0] = 0, z[0] < 0) to the equator
        (z[N] = 0), equally spaced in arc length (units of R).
    half_length : float
        Arc length L_h from the pole to the equator (R).

    Use :func:`sphere` or :func:`shape_from_samples` to build one from other data.
    """

    def __init__(self, x, z, half_length: float):
        x = np.array(x, dtype=float)
        z = np.array(z, dtype=float)
        _check_knots(x, z, half_length)
        x[0] = 0.0  # exact parities at the ends
        z[-1] = 0.0
        self.x = x
        self.z = z
        self.half_length = float(half_length)
        self.n_intervals = x.size - 1
        self.s = np.linspace(0.0, self.half_length, self.n_intervals + 1)
        # one vector-valued spline evaluates x, z and their derivatives at once
        self._xz_spline = ParitySpline(np.stack([x, z], axis=-1), self.half_length,
                                       np.array([ODD, EVEN]), np.array([EVEN, ODD]))
        self._pole_cutoff = 0.05 * self.half_length / self.n_intervals

    # ------------------------------------------------------------------ geometry
    def derivatives(self, s, order: int = 3) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Derivatives 0..order of x and z with respect to the label at points s."""
        both = self._xz_spline.evaluate(s, order)  # (order + 1, m, 2)
        xs = [both[nu, ..., 0] for nu in range(order + 1)]
        zs = [both[nu, ..., 1] for nu in range(order + 1)]
        return xs, zs

    def gauss_derivatives(self, order: int = 1) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Derivatives 0..order of x and z at the 6 Gauss-Legendre points of every knot interval,
        flattened interval by interval (as :meth:`derivatives` at ``s_i + h GL_NODES``, to round-off)."""
        both = self._xz_spline.at_fractions(GL_NODES, order).reshape(order + 1, -1, 2)
        return [both[nu, :, 0] for nu in range(order + 1)], [both[nu, :, 1] for nu in range(order + 1)]

    def knot_derivatives(self, order: int = 1) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Derivatives 0..order of x and z at the knots (as :meth:`derivatives` at ``self.s``, to round-off)."""
        both = self._xz_spline.at_fractions((0.0,), order, count=self.n_intervals + 1)[:, :, 0]
        return [both[nu, :, 0] for nu in range(order + 1)], [both[nu, :, 1] for nu in range(order + 1)]

    def quadrature_weights(self) -> np.ndarray:
        """Weights of the Gauss points of :meth:`gauss_derivatives` (label units, R)."""
        return np.tile((self.half_length / self.n_intervals) * GL_WEIGHTS, self.n_intervals)

    def geometry(self, s, also: ParitySpline | None = None):
        """All geometric coefficients of the ODE at the points s (array (m,), 0 <= s <= L_h).

        ``also``: a parity spline on the same knots (e.g. the active tension) evaluated at s in the
        same pass; then the result is (Geometry, its values (m,[ d])).
        """
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if also is None:
            both = self._xz_spline.evaluate(s, 3)
        else:
            every = joined(self._xz_spline, also).evaluate(s, 3)
            both, extra = every[..., :2], every[0, :, 2:]
            if np.ndim(also.values) == 1:
                extra = extra[:, 0]
        (x, xp, xpp, xppp), (z, zp, zpp, zppp) = ([both[nu, :, c] for nu in range(4)] for c in (0, 1))
        jac = np.hypot(xp, zp)
        cos_psi = xp / jac
        sin_psi = zp / jac
        cross = xp * zpp - zp * xpp
        c1 = cross / jac**3
        dc1_label = (xp * zppp - zp * xppp) / jac**3 - 3.0 * cross * (xp * xpp + zp * zpp) / jac**5
        dc1 = dc1_label / jac
        pole = s <= 0.0
        safe_x = np.where(pole, 1.0, x)
        c = np.where(pole, 0.0, xp / (jac * safe_x))
        c2 = np.where(pole, c1, sin_psi / safe_x)
        c2 = self._regularise_near_pole(s, c1, c2)
        dH = dc1 + c * (c1 - c2)
        geom = Geometry(s=s, x=x, z=z, jac=jac, cos_psi=cos_psi, sin_psi=sin_psi,
                        c1=c1, c2=c2, dH=dH, c=c, pole=pole)
        return geom if also is None else (geom, extra)

    def _regularise_near_pole(self, s, c1, c2):
        """Replace sin psi / x for 0 < s < s_c by C1 + (C2 - C1)(s_c) (s/s_c)^2.

        Within s_c = 0.05 knot spacings of the pole, z' ~ s is dominated by
        round-off; C2 - C1 is even and O(s^2) there (AXISYM.md section 7, pitfall 2).
        """
        near = (s > 0.0) & (s < self._pole_cutoff)
        if not np.any(near):
            return c2
        sc = np.array([self._pole_cutoff])
        (x_c, xp, xpp, _), (_, zp, zpp, _) = self.derivatives(sc, 3)
        jac = np.hypot(xp, zp)
        c1_c = (xp * zpp - zp * xpp) / jac**3
        c2_c = zp / jac / x_c
        c2 = c2.copy()
        c2[near] = c1[near] + (c2_c - c1_c)[0] * (s[near] / sc[0]) ** 2
        return c2

    # --------------------------------------------------------------- diagnostics
    @property
    def furrow_radius(self) -> float:
        """Equatorial radius x(L_h) (R)."""
        return float(self.x[-1])

    @property
    def pole_distance(self) -> float:
        """Pole-to-pole distance 2 |z(0)| along the symmetry axis (R)."""
        return float(-2.0 * self.z[0])

    @property
    def volume(self) -> float:
        """Enclosed volume 2 pi int_0^{L_h} x^2 z' ds (both halves; R^3)."""
        (x, _), (_, zp) = self.gauss_derivatives(1)
        return float(2.0 * np.pi * np.sum(self.quadrature_weights() * x**2 * zp))

    @property
    def area(self) -> float:
        """Surface area 4 pi int_0^{L_h} x J ds (both halves; R^2)."""
        (x, xp), (_, zp) = self.gauss_derivatives(1)
        jac = np.hypot(xp, zp)
        return float(4.0 * np.pi * np.sum(self.quadrature_weights() * x * jac))

    def sample_meridian(self, n_samples: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The full meridian, pole -> equator -> pole, at n_samples points (odd n).

        Returns (s, x, z), arrays (n_samples,), with s in [0, 2 L_h] the arc length
        from the lower pole; the equator is sample (n_samples - 1) // 2.
        """
        s_full = np.linspace(0.0, 2.0 * self.half_length, n_samples)
        s_half = np.minimum(s_full, 2.0 * self.half_length - s_full)
        upper = s_full > self.half_length
        (x,), (z,) = self.derivatives(s_half, 0)
        z = np.where(upper, -z, z)
        return s_full, x, z

    def __repr__(self) -> str:
        return (f"Shape(n_intervals={self.n_intervals}, half_length={self.half_length:.6g}, "
                f"furrow_radius={self.furrow_radius:.6g}, pole_distance={self.pole_distance:.6g})")


def _check_knots(x: np.ndarray, z: np.ndarray, half_length: float) -> None:
    if x.ndim != 1 or z.shape != x.shape:
        raise ValueError(f"x, z: need two 1D arrays of equal length, got shapes {x.shape}, {z.shape}")
    if x.size < 9:
        raise ValueError(f"x: need at least 9 knots, got {x.size}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(z))):
        raise ValueError("x, z: knot positions must be finite (found NaN or inf)")
    if not (np.isfinite(half_length) and half_length > 0):
        raise ValueError(f"half_length: must be positive and finite, got {half_length!r}")
    scale = max(np.max(np.abs(x)), np.max(np.abs(z)))
    if abs(x[0]) > 1e-9 * scale:
        raise ValueError(f"x: the first knot must be the pole on the axis (x[0] = 0), got x[0] = {x[0]!r}")
    if abs(z[-1]) > 1e-9 * scale:
        raise ValueError(f"z: the last knot must be the equator (z[-1] = 0), got z[-1] = {z[-1]!r}")
    if np.any(x[1:] <= 0):
        i = int(np.argmax(x[1:] <= 0)) + 1
        raise ValueError(f"x: the meridian must stay off the axis away from the pole, got x[{i}] = {x[i]!r}")
    if z[0] >= 0:
        raise ValueError(f"z: the pole must lie below the equator (z[0] < 0), got z[0] = {z[0]!r}")


def sphere(radius: float = 1.0, n_intervals: int = 200) -> Shape:
    """A sphere of the given radius (R), as a half meridian of n_intervals + 1 knots."""
    if not (np.isfinite(radius) and radius > 0):
        raise ValueError(f"radius: must be positive, got {radius!r}")
    n_intervals = _check_n_intervals(n_intervals)
    half_length = 0.5 * np.pi * radius
    theta = np.linspace(0.0, 0.5 * np.pi, n_intervals + 1)
    x = radius * np.sin(theta)
    z = -radius * np.cos(theta)
    x[0], z[-1] = 0.0, 0.0
    return Shape(x, z, half_length)


def _check_n_intervals(n_intervals) -> int:
    if int(n_intervals) != n_intervals or n_intervals < 8:
        raise ValueError(f"n_intervals: need an integer >= 8, got {n_intervals!r}")
    return int(n_intervals)


def _arc_length_of_spline(spl_x: ParitySpline, spl_z: ParitySpline, label: np.ndarray) -> np.ndarray:
    """Cumulative arc length at the (uniform) labels of two parity splines (6-point Gauss)."""
    h = label[1] - label[0]
    pts = (label[:-1, None] + h * GL_NODES[None, :]).ravel()
    speed = np.hypot(spl_x(pts, 1), spl_z(pts, 1)).reshape(-1, GL_NODES.size)
    return np.concatenate([[0.0], np.cumsum(h * speed @ GL_WEIGHTS)])


def shape_from_samples(x, z, n_intervals: int = 200, symmetry_tol: float = 1e-6) -> Shape:
    """Build a :class:`Shape` from meridian samples (x_i, z_i) in any spacing.

    Parameters
    ----------
    x, z : arrays (n,)
        Either the half meridian from the pole (x = 0, z < 0) to the equator
        (z = 0), or the full meridian from pole to pole; a full meridian must be
        up-down symmetric (z -> -z reflection, to ``symmetry_tol`` relative) and
        only its lower half is used. Samples must be ordered along the meridian.
    n_intervals : number of knot intervals of the result (uniform in arc length).

    The samples are interpolated in their index (with the pole and equator
    parities, so the sample spacing should vary smoothly and be symmetric about
    the pole), re-sampled uniformly in arc length, and refitted twice.
    """
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    n_intervals = _check_n_intervals(n_intervals)
    if x.ndim != 1 or x.shape != z.shape or x.size < 5:
        raise ValueError(f"x, z: need two 1D arrays of equal length >= 5, got shapes {x.shape}, {z.shape}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(z))):
        raise ValueError("x, z: samples must be finite (found NaN or inf)")
    scale = max(np.max(np.abs(x)), np.max(np.abs(z)))
    if z[-1] > symmetry_tol * scale and z[0] < 0:  # full meridian: check the mirror symmetry
        if not (np.allclose(x, x[::-1], atol=symmetry_tol * scale)
                and np.allclose(z, -z[::-1], atol=symmetry_tol * scale)):
            raise ValueError("x, z: the shape is not up-down symmetric "
                             f"(max |x - x_mirror| = {np.max(np.abs(x - x[::-1])):.3g}, "
                             f"max |z + z_mirror| = {np.max(np.abs(z + z[::-1])):.3g})")
        if x.size % 2 == 0:
            raise ValueError(f"x: a full meridian needs an odd number of samples (equator sample), got {x.size}")
        half = x.size // 2
        x, z = x[:half + 1], z[:half + 1]
    if abs(z[-1]) > symmetry_tol * scale:
        raise ValueError(f"z: the half meridian must end on the equator z = 0, got z[-1] = {z[-1]!r}")
    # index parameter scaled to the chord length (smooth for smoothly spaced samples,
    # symmetric about the pole and the equator); re-sampled uniformly in arc length below
    if abs(x[0]) > symmetry_tol * scale:
        raise ValueError(f"x: the meridian must start at the pole on the axis (x[0] = 0), got x[0] = {x[0]!r}")
    if z[0] >= 0:
        raise ValueError(f"z: the pole must lie below the equator (z[0] < 0), got z[0] = {z[0]!r}")
    steps = np.hypot(np.diff(x), np.diff(z))
    if np.any(steps <= 0):
        raise ValueError("x, z: consecutive samples must be distinct")
    label = np.linspace(0.0, float(np.sum(steps)), x.size)
    xu, zu = x.copy(), z.copy()
    xu[0], zu[-1] = 0.0, 0.0
    spl_x = ParitySpline(xu, label[-1], ODD, EVEN)
    spl_z = ParitySpline(zu, label[-1], EVEN, ODD)
    # two passes: arc length of the spline, then invert it at uniform arc lengths
    for _ in range(2):
        arc = _arc_length_of_spline(spl_x, spl_z, label)
        target = np.linspace(0.0, arc[-1], n_intervals + 1)
        new_label = np.interp(target, arc, label)
        xs, zs = spl_x(new_label), spl_z(new_label)
        xs[0], zs[-1] = 0.0, 0.0
        spl_x = ParitySpline(xs, arc[-1], ODD, EVEN)
        spl_z = ParitySpline(zs, arc[-1], EVEN, ODD)
        label = np.linspace(0.0, arc[-1], n_intervals + 1)
    return Shape(xs, zs, arc[-1])
