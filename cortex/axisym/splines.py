"""Quintic interpolating splines on a half meridian with exact reflection parities.

A quantity f(s) on the half meridian 0 <= s <= L_h (pole at s = 0, equator at
s = L_h) of an up-down symmetric axisymmetric shape has a definite parity under
the reflection through the pole (s -> -s) and through the equator
(s -> 2 L_h - s):

=============  =====  =======
quantity       pole   equator
=============  =====  =======
x, v^s, d      odd    even / odd
z              even   odd
zeta, v^n, T   even   even
=============  =====  =======

Extending the knot values by these two reflections gives a periodic sequence
(period 2 L_h if both parities agree, 4 L_h otherwise) which is interpolated by
a *periodic cardinal quintic B-spline*: on a uniform grid the interpolation
matrix is circulant, so the coefficients are one FFT division (O(N log N), no
end conditions to choose). The interpolant is then evaluated as the exact odd
or even part about the pole, ``(S(s) +/- S(-s)) / 2``, so that for example
x(0) = 0 and z'(0) = 0 hold to the last bit (AXISYM.md section 7, pitfall 1:
an asymmetry of 1e-14 in z'(0) is amplified into O(1) residuals of the BVP).
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import BSpline

__all__ = ["ParitySpline", "EVEN", "ODD"]

EVEN = 1
ODD = -1

# Values of the centred cardinal quintic B-spline at the integers -2..2.
_B5_AT_INTEGERS = np.array([1.0, 26.0, 66.0, 26.0, 1.0]) / 120.0


def _extend_by_reflections(values: np.ndarray, pole: int, equator: int) -> np.ndarray:
    """Extend knot values f_0..f_N on [0, L_h] to one full period.

    Parameters
    ----------
    values : array (N + 1, ...) of values at s_i = i L_h / N.
    pole, equator : +1 (even) or -1 (odd) parity about s = 0 and s = L_h.

    Returns
    -------
    array (P, ...), the values at s_i = i L_h / N for i = 0 .. P - 1 with period
    P = 2N (equal parities) or 4N (opposite parities).
    """
    n = values.shape[0] - 1
    # [0, 2 L_h): f(2 L_h - s) = equator * f(s)
    mirrored = equator * values[n - 1:0:-1]
    half_period = np.concatenate([values, mirrored], axis=0)  # 2N samples
    if pole * equator == 1:
        return half_period
    # f(s + 2 L_h) = pole * equator * f(s) = -f(s): anti-periodic over 2 L_h
    return np.concatenate([half_period, -half_period], axis=0)


def _periodic_quintic_coefficients(samples: np.ndarray) -> np.ndarray:
    """B-spline coefficients c_j (centred at sample j) interpolating periodic samples."""
    period = samples.shape[0]
    kernel = np.zeros(period)
    kernel[0] = _B5_AT_INTEGERS[2]
    kernel[1] = kernel[-1] = _B5_AT_INTEGERS[3]
    kernel[2] = kernel[-2] = _B5_AT_INTEGERS[4]
    symbol = np.fft.rfft(kernel).real  # symmetric kernel: real, >= 16/120 > 0
    shape = (-1,) + (1,) * (samples.ndim - 1)
    spectrum = np.fft.rfft(samples, axis=0) / symbol.reshape(shape)
    return np.fft.irfft(spectrum, n=period, axis=0)


class ParitySpline:
    """Quintic spline through uniform knots on [0, L_h] with imposed end parities.

    Parameters
    ----------
    values : array (N + 1,) or (N + 1, d)
        Values at the knots s_i = i L_h / N, i = 0..N (N >= 4).
    half_length : float
        L_h, the knot interval end (arc length pole -> equator, units of R).
    pole, equator : int
        Parity about the pole and about the equator: ``EVEN`` (+1) or ``ODD`` (-1).

    Calling the spline, ``spl(s, nu=0)``, returns the nu-th derivative at the
    points ``s`` (any shape; the trailing value dimension d is appended). The
    result is exactly odd or even in s (evaluated as the parity part about the
    pole); the parity about the equator holds to round-off.
    """

    def __init__(self, values, half_length: float, pole: int, equator: int):
        values = np.asarray(values, dtype=float)
        if values.ndim < 1 or values.shape[0] < 5:
            raise ValueError(f"values: need at least 5 knot values, got shape {values.shape}")
        if not np.all(np.isfinite(values)):
            raise ValueError("values: knot values must be finite")
        if not (np.isfinite(half_length) and half_length > 0):
            raise ValueError(f"half_length: must be positive, got {half_length!r}")
        self.values = values
        self.half_length = float(half_length)
        self.pole = int(pole)
        self.equator = int(equator)
        n = values.shape[0] - 1
        self.spacing = self.half_length / n
        samples = _extend_by_reflections(values, self.pole, self.equator)
        period = samples.shape[0]
        coef = _periodic_quintic_coefficients(samples)
        # basis functions centred at j = -2 .. P + 2 cover the base interval [0, P h]
        centres = np.arange(-2, period + 3)
        coef = coef[centres % period]
        knots = self.spacing * np.arange(-5, period + 6, dtype=float)
        self._spline = BSpline(knots, coef, 5, extrapolate="periodic")

    def __call__(self, s, nu: int = 0) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        plus = self._spline(s, nu)
        minus = self._spline(-s, nu)
        # d^nu/ds^nu of f(-s) is (-1)^nu f^(nu)(-s)
        sign = self.pole * (-1) ** nu
        return 0.5 * (plus + sign * minus)

    def derivatives(self, s, orders=(0, 1, 2, 3)) -> list[np.ndarray]:
        """The listed derivatives at the points s (one evaluation per order)."""
        return [self(s, nu) for nu in orders]
