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

import functools
import math

import numpy as np

__all__ = ["ParitySpline", "EVEN", "ODD", "joined"]

EVEN = 1
ODD = -1

# Values of the centred cardinal quintic B-spline at the integers -2..2.
_B5_AT_INTEGERS = np.array([1.0, 26.0, 66.0, 26.0, 1.0]) / 120.0
_DEGREE = 5
_OFFSETS = np.arange(-2, 4)  # B-splines centred at j-2 .. j+3 are non-zero on [j, j+1]
_LOW = 3  # intervals below the pole kept in the interval table (the pole zone is 3 spacings)


def _piece_matrix() -> np.ndarray:
    """M[q, p]: coefficient of t^p of the centred B5 at offset q = -2..3 on a unit interval.

    B5(x) = (1/120) sum_k (-1)^k C(6, k) (x + 3 - k)_+^5; for x = t - q, t in (0, 1),
    exactly the terms with k <= 3 - q are active.
    """
    M = np.zeros((_OFFSETS.size, _DEGREE + 1))
    for iq, q in enumerate(_OFFSETS):
        for k in range(0, 4 - q):
            a = 3 - q - k  # (t + a)^5 = sum_p C(5, p) a^(5-p) t^p
            for p in range(_DEGREE + 1):
                M[iq, p] += (-1) ** k * math.comb(6, k) * math.comb(5, p) * a ** (5 - p)
    return M / 120.0


_PIECES = _piece_matrix()


def _extend_by_reflections(values: np.ndarray, pole, equator, product: int) -> np.ndarray:
    """Extend knot values f_0..f_N on [0, L_h] to one full period.

    Parameters
    ----------
    values : array (N + 1, ...) of values at s_i = i L_h / N.
    pole, equator : +1 (even) or -1 (odd) parity about s = 0 and s = L_h (or per column).
    product : pole * equator (the same for all columns).

    Returns
    -------
    array (P, ...), the values at s_i = i L_h / N for i = 0 .. P - 1 with period
    P = 2N (equal parities) or 4N (opposite parities).
    """
    n = values.shape[0] - 1
    # [0, 2 L_h): f(2 L_h - s) = equator * f(s)
    mirrored = equator * values[n - 1:0:-1]
    half_period = np.concatenate([values, mirrored], axis=0)  # 2N samples
    if product == 1:
        return half_period
    # f(s + 2 L_h) = pole * equator * f(s) = -f(s): anti-periodic over 2 L_h
    return np.concatenate([half_period, -half_period], axis=0)


@functools.lru_cache(maxsize=16)
def _interpolation_symbol(period: int) -> np.ndarray:
    """rfft of the circulant interpolation kernel (B5 at the integers), real and >= 16/120."""
    kernel = np.zeros(period)
    kernel[0] = _B5_AT_INTEGERS[2]
    kernel[1] = kernel[-1] = _B5_AT_INTEGERS[3]
    kernel[2] = kernel[-2] = _B5_AT_INTEGERS[4]
    symbol = np.fft.rfft(kernel).real
    symbol.flags.writeable = False
    return symbol


@functools.lru_cache(maxsize=16)
def _neighbour_index(period: int) -> np.ndarray:
    """Indices (P, 6) of the B-splines centred at j-2 .. j+3 (periodic)."""
    index = (np.arange(period)[:, None] + _OFFSETS[None, :]) % period
    index.flags.writeable = False
    return index


@functools.lru_cache(maxsize=8)
def _derivative_table(max_order: int) -> tuple[np.ndarray, np.ndarray]:
    """Power index and factor for a unit spacing: d^nu/dt^nu of sum_p a_p t^p is sum_p a_p F[nu, p] t^I[nu, p]."""
    power = np.zeros((max_order + 1, _DEGREE + 1), dtype=np.intp)
    factor = np.zeros((max_order + 1, _DEGREE + 1))
    for nu in range(max_order + 1):
        for p in range(nu, _DEGREE + 1):
            power[nu, p] = p - nu
            factor[nu, p] = math.perm(p, nu)
    power.flags.writeable = False
    factor.flags.writeable = False
    return power, factor


def _derivative_weights(spacing: float, max_order: int) -> tuple[np.ndarray, np.ndarray]:
    """Power index and factor: d^nu/ds^nu of sum_p a_p t^p is sum_p a_p F[nu, p] t^I[nu, p] (t = s/h - j).

    (Not cached by spacing: every shape of a trajectory has its own; the table is.)
    """
    power, factor = _derivative_table(max_order)
    return power, factor / (spacing ** np.arange(max_order + 1))[:, None]


@functools.lru_cache(maxsize=32)
def _fraction_weights(fractions: tuple, max_order: int) -> np.ndarray:
    """W[nu, k, p]: d^nu/dt^nu of t^p at t = fractions[k] (the label scaling 1/h^nu left out)."""
    t = np.asarray(fractions, dtype=float)
    weights = np.zeros((max_order + 1, t.size, _DEGREE + 1))
    for nu in range(max_order + 1):
        for p in range(nu, _DEGREE + 1):
            weights[nu, :, p] = math.perm(p, nu) * t ** (p - nu)
    weights.flags.writeable = False
    return weights


@functools.lru_cache(maxsize=64)
def _fraction_tables(fractions: tuple, max_order: int, pole: tuple) -> tuple:
    """Weights of :meth:`ParitySpline.at_fractions` (without the label scaling 1/h^nu).

    plus (O, K, 6): derivative nu of t^p at t_k; minus (O, K, 6, d): the same at the mirror
    fractions times pole (-1)^nu / 2; mirror_j (3, K): the mirror intervals of intervals 0, 1, 2.
    """
    t = np.asarray(fractions)
    plus = _fraction_weights(fractions, max_order)
    mirror_t = tuple(float(x) for x in np.where(t > 0.0, 1.0 - t, 0.0))
    sign = np.multiply.outer(0.5 * (-1.0) ** np.arange(max_order + 1), np.asarray(pole, dtype=float))
    minus = _fraction_weights(mirror_t, max_order)[..., None] * sign[:, None, None, :]  # (O, K, 6, d)
    mirror_j = -np.arange(3)[:, None] - (t > 0.0)[None, :]
    out = (plus, minus, mirror_j)
    for arr in out:
        arr.flags.writeable = False
    return out


def _periodic_quintic_coefficients(samples: np.ndarray) -> np.ndarray:
    """B-spline coefficients c_j (centred at sample j) interpolating periodic samples."""
    period = samples.shape[0]
    symbol = _interpolation_symbol(period)  # symmetric kernel: real, >= 16/120 > 0
    shape = (-1,) + (1,) * (samples.ndim - 1)
    spectrum = np.fft.rfft(samples, axis=0) / symbol.reshape(shape)
    return np.fft.irfft(spectrum, n=period, axis=0)


@functools.lru_cache(maxsize=16)
def _coefficient_map(n: int, pole: int, equator: int) -> np.ndarray:
    """C (N + 9, N + 1): the B-spline coefficients c_-5 .. c_N+3 of the parity interpolant of knot
    values f_0 .. f_N, c = C f (the periodic FFT solve of :func:`_periodic_quintic_coefficients`
    applied to the unit vectors, once per N and parities).

    Those are the coefficients the interval polynomials of j = -3 .. N need (B-splines j-2 .. j+3);
    one matrix product per spline instead of two FFTs and a gather (the interpolation matrix is
    well conditioned, cond <= 120/16, so both give the same coefficients to round-off).
    """
    samples = _extend_by_reflections(np.eye(n + 1), pole, equator, pole * equator)
    coefficients = _periodic_quintic_coefficients(samples)
    out = np.ascontiguousarray(coefficients[np.arange(-_LOW - 2, n + 4) % coefficients.shape[0]])
    out.flags.writeable = False
    return out


@functools.lru_cache(maxsize=32)
def _parity_groups(pole: tuple, equator: tuple) -> tuple:
    """((pole, equator, columns), ...): the columns of a vector spline grouped by their parities
    (a slice where a group's columns are contiguous)."""
    groups: dict = {}
    for c, key in enumerate(zip(pole, equator)):
        groups.setdefault(key, []).append(c)
    out = []
    for (p, e), cols in groups.items():
        contiguous = cols == list(range(cols[0], cols[-1] + 1))
        out.append((int(p), int(e), slice(cols[0], cols[-1] + 1) if contiguous else np.array(cols)))
    return tuple(out)


@functools.lru_cache(maxsize=8)
def _pieces_for(d: int) -> np.ndarray:
    """kron(PIECES, I_d) (6 d, 6 d): maps the window [c_r .. c_r+5] (each d columns) to the power
    coefficients of interval r, both flattened offset/power-major."""
    out = np.kron(_PIECES, np.eye(d))
    out.flags.writeable = False
    return out


def _near_polynomials(values: np.ndarray, pole_key: tuple, equator_key: tuple) -> np.ndarray:
    """Power-basis coefficients (N + 4, 6[, d]) of the intervals j = -3 .. N of the parity spline of
    knot values (N + 1[, d]) with the per-column parities ``pole_key``, ``equator_key`` (tuples):
    the coefficients c = C f (:func:`_coefficient_map`), then for every interval the six B-splines
    j-2 .. j+3 times their pieces (one product over the overlapping windows of c)."""
    n = values.shape[0] - 1
    groups = _parity_groups(pole_key, equator_key)
    if len(groups) == 1:
        c = _coefficient_map(n, groups[0][0], groups[0][1]) @ values  # (N + 9[, d])
    else:
        c = np.empty((n + 9, values.shape[1]))
        for p, e, cols in groups:
            c[:, cols] = _coefficient_map(n, p, e) @ values[:, cols]
    d = 1 if values.ndim == 1 else values.shape[1]
    # row r of the window is c_r .. c_r+5 (6 d consecutive numbers of the C-ordered c)
    window = np.ndarray((n + 4, _OFFSETS.size * d), dtype=float, buffer=c, strides=(c.strides[0], c.itemsize))
    poly = window @ _pieces_for(d)  # (N + 4, 6 d): power-major, then column
    return poly if values.ndim == 1 else poly.reshape(n + 4, _DEGREE + 1, d)


class ParitySpline:
    """Quintic spline through uniform knots on [0, L_h] with imposed end parities.

    Parameters
    ----------
    values : array (N + 1,) or (N + 1, d)
        Values at the knots s_i = i L_h / N, i = 0..N (N >= 4).
    half_length : float
        L_h, the knot interval end (arc length pole -> equator, units of R).
    pole, equator : int or array (d,)
        Parity about the pole and about the equator: ``EVEN`` (+1) or ``ODD`` (-1),
        per column for vector values (the product pole * equator must be the same
        for all columns).

    ``spl(s, nu=0)`` returns the nu-th derivative at the points s (array (m,),
    result (m,) or (m, d)); ``spl.evaluate(s, max_order)`` returns all derivatives
    0..max_order at once, array (max_order + 1, m[, d]). Within three knot
    spacings of the pole the result is the exact odd or even part,
    ``(S(s) +/- S(-s)) / 2``; elsewhere the parity holds to round-off.
    """

    def __init__(self, values, half_length: float, pole, equator):
        values = np.asarray(values, dtype=float)
        if values.ndim < 1 or values.shape[0] < 5:
            raise ValueError(f"values: need at least 5 knot values, got shape {values.shape}")
        if not np.isfinite(values).all():
            raise ValueError("values: knot values must be finite")
        if not (math.isfinite(half_length) and half_length > 0):
            raise ValueError(f"half_length: must be positive, got {half_length!r}")
        pole = np.asarray(pole, dtype=float)
        equator = np.asarray(equator, dtype=float)
        product = (pole * equator).reshape(-1)
        if product.size > 1 and np.any(product != product[0]):
            raise ValueError("pole, equator: the parity product must be the same for all columns")
        self.values = values
        self.half_length = float(half_length)
        self.pole = pole if pole.ndim else int(pole)
        self._pole_key = tuple(pole.reshape(-1).tolist())
        self.equator = equator if equator.ndim else int(equator)
        n = values.shape[0] - 1
        self.spacing = self.half_length / n
        self._product = int(product[0])
        self.period_intervals = 2 * n if self._product == 1 else 4 * n
        self._coefficients = None
        # power-basis coefficients per interval [j h, (j + 1) h], t = s/h - j, for the intervals
        # j = -3 .. N that evaluations on [0, L_h] (and at -s near the pole) need; others lazily
        if values.ndim <= 2:
            columns = 1 if values.ndim == 1 else values.shape[1]
            keys = (self._pole_key if pole.ndim else (int(pole),) * columns,
                    tuple(equator.reshape(-1).tolist()) if equator.ndim else (int(equator),) * columns)
            self._polynomials = _near_polynomials(values, *keys)  # (N + 4, 6[, d])
        else:
            self._polynomials = self._interval_polynomials(np.arange(-_LOW, n + 1))
        self._full_polynomials = None
        self._n = n
        self._pole_zone = 3.0 * self.spacing

    @property
    def coefficients(self) -> np.ndarray:
        """B-spline coefficients (P, ...) of the whole period, centred at the knots (FFT solve; lazily)."""
        if self._coefficients is None:
            samples = _extend_by_reflections(self.values, np.asarray(self.pole, dtype=float),
                                             np.asarray(self.equator, dtype=float), self._product)
            self._coefficients = _periodic_quintic_coefficients(samples)
        return self._coefficients

    def _interval_polynomials(self, intervals: np.ndarray) -> np.ndarray:
        index = _neighbour_index(self.period_intervals)[intervals % self.period_intervals]
        neighbours = self.coefficients[index]  # (m, 6 offsets, ...)
        if neighbours.ndim == 2:
            return neighbours @ _PIECES  # (m, 6 powers)
        return np.ascontiguousarray(np.swapaxes(_PIECES, 0, 1) @ neighbours)  # (m, 6 powers, d)

    def _row_table(self) -> np.ndarray:
        """The interval polynomials as rows ((N + 4) d, 6): row (j + 3) d + c is column c on interval j."""
        table = self.__dict__.get("_rows")
        if table is None:
            poly = self._polynomials
            table = self._rows = np.ascontiguousarray(poly.transpose(0, 2, 1)).reshape(-1, _DEGREE + 1)
        return table

    @property
    def _weights(self) -> dict:
        """max_order -> (power index, factor) of :func:`_derivative_weights` for this spacing (cached)."""
        cache = self.__dict__.get("_weight_cache")
        if cache is None:
            cache = self._weight_cache = {}
        return cache

    def _polynomials_of(self, j: np.ndarray) -> np.ndarray:
        """Power-basis coefficients of the intervals j (any integers), (m, 6[, d])."""
        if j.size == 0 or (j.min() >= -_LOW and j.max() <= self._n):
            return self._polynomials.take(j + _LOW, axis=0)
        if self._full_polynomials is None:
            self._full_polynomials = self._interval_polynomials(np.arange(self.period_intervals))
        return self._full_polynomials.take(j % self.period_intervals, axis=0)

    def _evaluate_raw(self, s: np.ndarray, max_order: int, columns: np.ndarray | None = None) -> np.ndarray:
        """Derivatives 0..max_order of the periodic spline S at s (no parity symmetrisation);
        with ``columns`` (int (m,)) only column columns[i] at point s[i]: result (max_order + 1, m)."""
        u = s / self.spacing
        j = np.floor(u)
        t = u - j
        j = j.astype(np.intp)
        if columns is not None and self._polynomials.ndim == 3 and j.size and j.min() >= -_LOW and j.max() <= self._n:
            # one row per point from the (interval, column) table: no (m, 6, d) gather
            poly = self._row_table().take((j + _LOW) * self._polynomials.shape[2] + columns, axis=0)  # (m, 6)
        else:
            poly = self._polynomials_of(j)  # (m, 6, ...)
            if columns is not None:
                poly = poly[np.arange(s.size), :, columns]  # (m, 6)
        powers = np.empty((s.size, _DEGREE + 1))
        powers[:, 0] = 1.0
        powers[:, 1] = t
        for p in range(2, _DEGREE + 1):
            np.multiply(powers[:, p - 1], t, out=powers[:, p])
        weights = self._weights.get(max_order)
        if weights is None:
            weights = self._weights[max_order] = _derivative_weights(self.spacing, max_order)
        index, factor = weights
        weights = powers[:, index] * factor  # (m, max_order + 1, 6)
        if poly.ndim == 2:
            return (weights @ poly[:, :, None])[:, :, 0].T  # (max_order + 1, m)
        return np.moveaxis(weights @ poly, 0, 1)  # (max_order + 1, m, d)

    def evaluate(self, s, max_order: int = 0, columns=None) -> np.ndarray:
        """All derivatives 0..max_order at the points s: array (max_order + 1, m[, d]).

        ``columns`` (vector splines only): integer array of the shape of s, the column to
        evaluate at each point; the result is then (max_order + 1, *s.shape).
        """
        s = np.asarray(s, dtype=float)
        flat = s.reshape(-1)
        cols = None if columns is None else np.asarray(columns, dtype=np.intp).reshape(-1)
        near = np.abs(flat) < self._pole_zone
        if not np.any(near):
            out = self._evaluate_raw(flat, max_order, cols)
        else:
            sn = flat[near]
            both = self._evaluate_raw(np.concatenate([flat, -sn]), max_order,
                                      None if cols is None else np.concatenate([cols, cols[near]]))
            out, minus = both[:, :flat.size], both[:, flat.size:]
            plus = out[:, near]
            pole = self.pole if cols is None or np.ndim(self.pole) == 0 else self.pole[cols[near]]
            for nu in range(max_order + 1):
                # d^nu/ds^nu of f(-s) is (-1)^nu f^(nu)(-s)
                sign = pole * (-1) ** nu
                out[nu][near] = 0.5 * (plus[nu] + sign * minus[nu])
        return out.reshape((max_order + 1,) + s.shape + (out.shape[2:] if cols is None else ()))

    def values_and_slopes(self, s: np.ndarray, columns: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Value and first derivative at the points s (1D, -h <= s <= L_h + h; column ``columns[i]``
        at s[i] for a vector spline): the same numbers as ``evaluate(s, 1, columns)`` to round-off, by
        Horner's rule on one row of the interval table per point (no (m, 6, d) gather, no power table).
        """
        return self._horner(s, columns, True)

    def values_at(self, s: np.ndarray, columns: np.ndarray | None = None) -> np.ndarray:
        """The values alone, as :meth:`values_and_slopes` (compiled where cortex.axisym.kernels is)."""
        n_cols = self._polynomials.shape[2] if self._polynomials.ndim == 3 else None
        if (n_cols is None) == (columns is None) and s.size and -self.spacing <= s.min() and \
                s.max() <= self.half_length + self.spacing:
            from . import kernels

            fast = kernels.spline_values(self, s, columns)
            if fast is not None:
                return fast
        return self._horner(s, columns, False)[0]

    def _horner(self, s: np.ndarray, columns, slopes: bool):
        n_cols = self._polynomials.shape[2] if self._polynomials.ndim == 3 else None
        if (n_cols is None) != (columns is None):
            raise ValueError("values_and_slopes: columns are needed for (only) a vector spline")
        near = np.abs(s) < self._pole_zone
        n_near = int(np.count_nonzero(near))
        if n_near:  # the mirror points -s of the pole zone, for the exact odd/even part
            s = np.concatenate([s, -s[near]])
            if columns is not None:
                columns = np.concatenate([columns, columns[near]])
        u = s / self.spacing
        j = np.floor(u)
        t = u - j
        j = j.astype(np.intp)
        if j.size and (j.min() < -_LOW or j.max() > self._n):
            raise ValueError(f"values_and_slopes: points outside [-h, L_h + h] (half length {self.half_length!r})")
        rows = j + _LOW if columns is None else (j + _LOW) * n_cols + columns
        a = (self._polynomials if columns is None else self._row_table()).take(rows, axis=0)  # (m, 6)
        a = np.ascontiguousarray(a.T)  # (6, m): one contiguous row per power
        value = a[5] * t
        slope = 5.0 * a[5] * t if slopes else None
        for p in range(4, 0, -1):
            value += a[p]
            value *= t
            if slopes:
                slope += p * a[p]
                if p > 1:
                    slope *= t
        value += a[0]
        if slopes:
            slope /= self.spacing
        if n_near:
            m = s.size - n_near
            pole = self.pole if columns is None or np.ndim(self.pole) == 0 else self.pole[columns[m:]]
            # d/ds of f(-s) is -f'(-s): the value takes the sign pole, the slope -pole
            value[:m][near] = 0.5 * (value[:m][near] + pole * value[m:])
            value = value[:m]
            if slopes:
                slope[:m][near] = 0.5 * (slope[:m][near] - pole * slope[m:])
                slope = slope[:m]
        return value, slope

    def __call__(self, s, nu: int = 0) -> np.ndarray:
        return self.evaluate(s, nu)[nu]

    def at_fractions(self, fractions, max_order: int = 0, count: int | None = None) -> np.ndarray:
        """All derivatives 0..max_order at the points s = (j + t_k) h of every knot interval.

        The same values as :meth:`evaluate` at those points (to round-off), without locating the
        points: the fractions t_k in [0, 1) are the same in every interval (e.g. Gauss nodes, or
        0 for the knots), so the evaluation is one matrix product with the interval polynomials.

        Parameters
        ----------
        fractions : sequence of K numbers in [0, 1)
        max_order : highest derivative (label units, 1/h^nu included)
        count : intervals j = 0 .. count - 1 (default N, the whole half meridian; N + 1 with
            fractions (0,) gives the knots s_0 .. s_N)

        Returns
        -------
        array (max_order + 1, count, K[, d])

        >>> spl = ParitySpline(np.sin(np.linspace(0, np.pi / 2, 9)), np.pi / 2, ODD, EVEN)
        >>> knots = spl.at_fractions((0.0,), 1, count=9)[:, :, 0]
        >>> bool(np.allclose(knots, spl.evaluate(np.linspace(0, np.pi / 2, 9), 1), atol=1e-15))
        True
        """
        fractions = tuple(float(t) for t in np.atleast_1d(fractions))
        count = self._n if count is None else int(count)
        if not (0 < count <= self._n + 1) or not all(0.0 <= t < 1.0 for t in fractions):
            raise ValueError(f"at_fractions: need 0 < count <= {self._n + 1} and fractions in [0, 1), "
                             f"got count {count}, fractions {fractions}")
        plus_w, minus_w, mirror_j = _fraction_tables(fractions, max_order, self._pole_key)
        scale = (1.0 / self.spacing) ** np.arange(max_order + 1)
        plus_w = (plus_w * scale[:, None, None]).reshape(-1, _DEGREE + 1)
        minus_w = minus_w * scale[:, None, None, None]
        n_frac = len(fractions)
        table = self._polynomials if self._polynomials.ndim == 3 else self._polynomials[:, :, None]
        poly = table[_LOW:_LOW + count]  # (count, 6, d)
        out = plus_w @ poly  # (count, O K, d)
        # within three spacings of the pole the exact odd/even part (S(s) +/- S(-s)) / 2, as evaluate:
        # -s = (-j - 1 + (1 - t)) h, or -j h for t = 0 (the same interval: exact parity at s = 0);
        # minus_w carries the sign pole (-1)^nu and the factor 1/2
        near = min(3, count)
        mirror = (minus_w[None] * table[_LOW + mirror_j[:near]][:, None]).sum(axis=3)  # (near, O, K, d)
        out[:near] = 0.5 * out[:near] + mirror.reshape(near, -1, mirror.shape[-1])
        out = out.reshape(count, max_order + 1, n_frac, -1).transpose(1, 0, 2, 3)
        return out if self._polynomials.ndim == 3 else out[..., 0]

    def derivatives(self, s, orders=(0, 1, 2, 3)) -> list[np.ndarray]:
        """The listed derivatives at the points s."""
        all_orders = self.evaluate(s, max(orders))
        return [all_orders[nu] for nu in orders]


class _Joined(ParitySpline):
    """Several parity splines on the same knots evaluated as one (their columns side by side)."""

    def __init__(self, parts):
        first = parts[0]
        self.parts = parts
        self.half_length, self.spacing, self._n = first.half_length, first.spacing, first._n
        self._pole_zone = first._pole_zone
        tables = [p._polynomials if p._polynomials.ndim == 3 else p._polynomials[:, :, None] for p in parts]
        self._polynomials = np.concatenate(tables, axis=2)
        self.pole = np.concatenate([np.broadcast_to(np.asarray(p.pole, dtype=float), t.shape[2:])
                                    for p, t in zip(parts, tables)])
        self._pole_key = tuple(self.pole.tolist())

    def _polynomials_of(self, j: np.ndarray) -> np.ndarray:
        if j.size == 0 or (j.min() >= -_LOW and j.max() <= self._n):
            return self._polynomials.take(j + _LOW, axis=0)
        parts = [p._polynomials_of(j) for p in self.parts]
        return np.concatenate([q if q.ndim == 3 else q[:, :, None] for q in parts], axis=2)


def joined(*splines: ParitySpline) -> ParitySpline:
    """One evaluator of parity splines on the same knots (same half length and N): its columns are
    the splines' columns in order, ``evaluate`` gives them all in one pass (the same values).

    >>> a = ParitySpline(np.linspace(0, 1, 9) ** 2, 1.0, EVEN, EVEN)
    >>> b = ParitySpline(np.stack([np.linspace(0, 1, 9), np.ones(9)], axis=-1), 1.0, [ODD, EVEN], [EVEN, ODD])
    >>> both = joined(a, b).evaluate([0.0, 0.3, 1.0], 1)
    >>> bool(np.allclose(both[..., 0], a.evaluate([0.0, 0.3, 1.0], 1)) and np.allclose(both[..., 1:], b.evaluate([0.0, 0.3, 1.0], 1)))
    True
    """
    if not splines:
        raise ValueError("joined: need at least one spline")
    first = splines[0]
    for other in splines[1:]:
        if other._n != first._n or other.half_length != first.half_length:
            raise ValueError("joined: the splines must share their knots (N and half length)")
    return _Joined(list(splines))
