r"""Linear Lobatto IIIA collocation of the flow BVP: one banded LU per solve.

For a given shape and active tension the system of :mod:`cortex.axisym.ode` is
*linear*, y' = A(s) y + b(s) + d(s) P, so the collocation equations are a linear
system. ``scipy.integrate.solve_bvp`` treats it as nonlinear (Newton, its own
sparse Jacobian assembly and a general sparse LU); this module writes the same
discretisation down directly:

* P is carried as an 8th state with P' = 0, so that the unknowns
  Y = [y, P] at the mesh nodes s_0 .. s_{n-1} form a *banded* system;
* on each interval [s_i, s_{i+1}] (h_i) the 3-stage Lobatto IIIA scheme (the
  cubic collocation of solve_bvp / bvp4c), with F = Ã Y + b̃,

      Y_m = (Y_i + Y_{i+1})/2 - h/8 (F_{i+1} - F_i),
      Y_{i+1} - Y_i - h/6 (F_i + 4 F(s_m, Y_m) + F_{i+1}) = 0,

  is linear in (Y_i, Y_{i+1}):

      [-I - h/6 (Ã_i + 2Ã_m + h/2 Ã_m Ã_i)] Y_i + [I - h/6 (Ã_{i+1} + 2Ã_m - h/2 Ã_m Ã_{i+1})] Y_{i+1}
          = h/6 [b̃_i + b̃_{i+1} + 4 b̃_m - h/2 Ã_m (b̃_{i+1} - b̃_i)];

* rows ordered [pole conditions, interval 0, ..., interval n-2, equator
  conditions] give lower and upper bandwidth p + k - 1 and 2k - 1 - p (k states,
  p pole conditions: 11 and 11 for the deformable shell), solved by LAPACK's banded
  LU (dgbtrf/dgbtrs) — O(n), and the factorisation can be reused for several
  right-hand sides (the implicit integrators do).

The discrete solution is the same as solve_bvp's on the same mesh (both solve the
collocation equations; solve_bvp to its Newton tolerance). The residual estimate
(rms over each interval of y' - f of the cubic Hermite interpolant, relative to
atol/rtol + |f|, at the 5-point Lobatto points) is solve_bvp's, so the mesh
refinement (one node into intervals with residual above rtol, two above 100 rtol)
reaches the same tolerance.

Units as in :mod:`cortex.axisym.ode`.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.linalg import lapack

from . import kernels
from .ode import N_STATE, Q, V, VN, VS, W, Viscosities, deformable_coefficients, fixed_coefficients
from .shape import Geometry, Shape
from .splines import ParitySpline

__all__ = ["CollocationSystem", "HermiteSolution", "band_widths"]

_LOBATTO_OFFSET = 0.5 * (3.0 / 7.0) ** 0.5  # inner 5-point Lobatto nodes at the midpoint +- this * h


def _hermite_lobatto_weights() -> np.ndarray:
    """(7, 2, 1, 1): the cubic Hermite weights of y0, h f0, y1, h f1 for the value and of (y0 - y1)/h,
    h f0, h f1 for the derivative (times h), at the inner Lobatto fractions t = 1/2 -+ offset."""
    t = np.array([0.5 - _LOBATTO_OFFSET, 0.5 + _LOBATTO_OFFSET])
    t2, t3 = t * t, t * t * t
    w = np.stack([2 * t3 - 3 * t2 + 1, t3 - 2 * t2 + t, 3 * t2 - 2 * t3, t3 - t2,
                  6 * t2 - 6 * t, 3 * t2 - 4 * t + 1, 3 * t2 - 2 * t])
    w = w[:, :, None, None]
    w.flags.writeable = False
    return w


_HERMITE_LOBATTO = _hermite_lobatto_weights()
_HERMITE_LOBATTO_2D = np.ascontiguousarray(_HERMITE_LOBATTO[:, :, 0, 0])

# boundary conditions (state components set to zero) at the pole and at the equator (S4.7, S4.8);
# V(0) = 0 is the start of the flux quadrature, V(L_h) = 0 fixes P
_DEFORMABLE_BC = ((VS, W, Q), (VS, W, Q))
_FIXED_BC = ((0,), (0,))


def band_widths(k: int, p: int) -> tuple[int, int]:
    """(kl, ku) of the collocation matrix for k states and p pole conditions."""
    return p + k - 1, 2 * k - 1 - p


@functools.lru_cache(maxsize=32)
def _band_index(n: int, k: int, pole_bc: tuple, equator_bc: tuple):
    """Flat indices into the LAPACK band storage of the interval blocks and the BC entries.

    Returns (left, right, bc, shape): left/right (n-1, k, k) indices of the blocks multiplying
    Y_i and Y_{i+1}; bc (k,) indices of the unit BC entries; shape of the band array.
    """
    p = len(pole_bc)
    kl, ku = band_widths(k, p)
    n_unknowns = k * n
    ldab = 2 * kl + ku + 1
    interval = np.arange(n - 1)
    rows = p + k * interval[:, None, None] + np.arange(k)[None, :, None]  # (n-1, k, 1)
    cols_left = k * interval[:, None, None] + np.arange(k)[None, None, :]  # (n-1, 1, k)
    cols_right = cols_left + k

    def flat(r, c):
        return (kl + ku + r - c) * n_unknowns + c

    left = flat(rows, cols_left)
    right = flat(rows, cols_right)
    bc_rows = np.concatenate([np.arange(p), p + k * (n - 1) + np.arange(len(equator_bc))])
    bc_cols = np.concatenate([np.asarray(pole_bc), k * (n - 1) + np.asarray(equator_bc)])
    bc = flat(bc_rows, bc_cols)
    for arr in (left, right, bc):
        arr.flags.writeable = False
    return left, right, bc, (ldab, n_unknowns)


@functools.lru_cache(maxsize=32)
def _bc_entries(n: int, k: int, pole_bc: tuple, equator_bc: tuple):
    """(rows, columns) of the unit boundary-condition entries of the collocation matrix."""
    p = len(pole_bc)
    rows = np.concatenate([np.arange(p), p + k * (n - 1) + np.arange(len(equator_bc))])
    cols = np.concatenate([np.asarray(pole_bc), k * (n - 1) + np.asarray(equator_bc)])
    for arr in (rows, cols):
        arr.flags.writeable = False
    return rows, cols


class HermiteSolution:
    """Piecewise cubic Hermite interpolant of the collocation solution (solve_bvp's ``sol``).

    mesh (n,), y and f (rows, n): values and label derivatives at the nodes.

    ``sol(s, nu=0)`` returns the state (k, m) or its first derivative (nu = 1) at points s.
    """

    def __init__(self, mesh: np.ndarray, y: np.ndarray, f: np.ndarray):
        self.mesh, self.y, self.f = mesh, y, f

    def __call__(self, s, nu: int = 0) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        flat = s.reshape(-1)
        mesh = self.mesh
        i = np.clip(np.searchsorted(mesh, flat, side="right") - 1, 0, mesh.size - 2)
        h = mesh[i + 1] - mesh[i]
        t = (flat - mesh[i]) / h
        y0, y1 = self.y[:, i], self.y[:, i + 1]
        f0, f1 = self.f[:, i] * h, self.f[:, i + 1] * h
        if nu == 0:
            t2 = t * t
            t3 = t2 * t
            out = ((2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + t) * f0
                   + (3 * t2 - 2 * t3) * y1 + (t3 - t2) * f1)
        elif nu == 1:
            t2 = t * t
            out = ((6 * t2 - 6 * t) * (y0 - y1) + (3 * t2 - 4 * t + 1) * f0 + (3 * t2 - 2 * t) * f1) / h
        else:
            raise ValueError(f"nu: only 0 or 1, got {nu!r}")
        return out.reshape((self.y.shape[0],) + s.shape)


class CollocationSystem:
    """The linear collocation system of the flow BVP on one shape and mesh.

    The deformable system is solved in the 6 states [v^s, T, v^n, w, M, Q]: V, the
    volume rate of the cap, feeds back into no other row, so its collocation equations
    are the Lobatto IIIA (Simpson) quadrature of V' = 2 pi J x v^n, and P enters the
    Q row linearly. One banded LU (kl = ku = 8) solves for the source b and for the
    pressure source d; P is fixed by V(L_h) = 0 (the volume constraint). This is the
    same discrete solution as collocating all 7 states with P as an 8th (checked to
    round-off against solve_bvp on the same mesh).

    Parameters
    ----------
    shape : Shape (the label s may differ from arc length: the ODE is written in the label)
    zeta : ParitySpline, active tension in the label
    visc : Viscosities
    mesh : array (n,), collocation nodes, 0 = mesh[0] < ... < mesh[-1] = L_h (label units)
    fixed : bool, the fixed-shape system [v^s, T] instead of the deformable one
    lobatto : bool, also evaluate the coefficients at the two inner 5-point Lobatto
        points of each interval (needed by :meth:`rms_residuals`), in the same pass

    Attributes
    ----------
    k : number of states collocated per node (6, or 2 for a fixed shape)
    a_nodes, a_mid : arrays (n, k, k), (n-1, k, k): J A at nodes and midpoints
    b_nodes, b_mid : arrays (n, k), (n-1, k): J b; d_nodes, d_mid: J d (pressure source)
    flux_nodes, flux_mid : arrays (n,), (n-1,): J 2 pi x, V' = flux * v^n
    geom_nodes, geom_mid : Geometry at nodes and midpoints; zeta_nodes, zeta_mid
    """

    def __init__(self, shape: Shape, zeta: ParitySpline, visc: Viscosities, mesh: np.ndarray,
                 fixed: bool = False, lobatto: bool = True):
        self.shape, self.zeta, self.visc, self.fixed = shape, zeta, visc, bool(fixed)
        self.mesh = np.asarray(mesh, dtype=float)
        self.h = np.diff(self.mesh)
        n = self.mesh.size
        self.n = n
        self.k = 2 if fixed else N_STATE - 1
        self.bc = _FIXED_BC if fixed else _DEFORMABLE_BC
        middle = self.mesh[:-1] + 0.5 * self.h
        sets = [self.mesh, middle]
        if lobatto:
            offset = _LOBATTO_OFFSET * self.h
            sets += [middle - offset, middle + offset]
        c = self._coefficients(np.concatenate(sets))
        bounds = [0, n, 2 * n - 1, 3 * n - 2, 4 * n - 3][:len(sets) + 1]
        (self.a_nodes, self.b_nodes, self.d_nodes, self.flux_nodes, self.zeta_nodes) = (
            None if v is None else v[:n] for v in c[:5])
        (self.a_mid, self.b_mid, self.d_mid, self.flux_mid, self.zeta_mid) = (
            None if v is None else v[n:2 * n - 1] for v in c[:5])
        self._geometry = c[5]  # at all the points (nodes, midpoints[, Lobatto points])
        self._lobatto = ([tuple(None if v is None else v[lo:hi] for v in c[:5])
                          for lo, hi in ((bounds[2], bounds[3]), (bounds[3], bounds[4]))] if lobatto else None)
        # both inner Lobatto point sets as one block (2 (n-1) points: t = 1/2 - offset, then 1/2 + offset)
        self._lobatto_both = (tuple(None if v is None else v[bounds[2]:bounds[4]] for v in c[:4])
                              if lobatto else None)
        # where the shape's knots are mesh nodes (to round-off), their node indices
        knots = shape.s
        index = np.searchsorted(self.mesh, knots - 1e-12 * shape.half_length)
        np.minimum(index, n - 1, out=index)
        self.knot_index = index if np.all(np.abs(self.mesh[index] - knots) <= 1e-10 * shape.half_length) else None
        self._knot_geometry = None
        self._geom_nodes = self._geom_mid = None

    @property
    def geom_nodes(self):
        """Geometry at the mesh nodes."""
        if self._geom_nodes is None:
            self._geom_nodes = _slice_geometry(self._geometry, slice(0, self.n))
        return self._geom_nodes

    @property
    def geom_mid(self):
        """Geometry at the interval midpoints."""
        if self._geom_mid is None:
            self._geom_mid = _slice_geometry(self._geometry, slice(self.n, 2 * self.n - 1))
        return self._geom_mid

    def knot_geometry(self):
        """The shape's Geometry at its knots (a slice of the nodes' where the knots are nodes)."""
        if self._knot_geometry is None:
            if self.knot_index is not None:
                self._knot_geometry = _slice_geometry(self._geometry, self.knot_index)
            else:
                self._knot_geometry = self.shape.geometry(self.shape.s)
        return self._knot_geometry

    def at_knots(self, y: np.ndarray, f: np.ndarray) -> np.ndarray:
        """Rows of a solution (y, f) at the shape's knots: nodal values, or the Hermite interpolant."""
        if self.knot_index is not None:
            return y[:, self.knot_index]
        return HermiteSolution(self.mesh, y, f)(self.shape.s)

    # ------------------------------------------------------------------ coefficients
    def _coefficients(self, s: np.ndarray):
        """(J A (m, k, k), J b (m, k), J d (m, k) or None, flux (m,) or None, zeta (m,), Geometry)."""
        if not self.fixed:
            fast = _compiled_coefficients(self.shape, self.zeta, s, self.visc)
            if fast is not None:
                return fast
        geom, zeta = self.shape.geometry(s, also=self.zeta)  # one spline pass for both
        if self.fixed:
            A, b = fixed_coefficients(geom, zeta, self.visc)
            return np.ascontiguousarray(np.moveaxis(A, 2, 0)), np.ascontiguousarray(b.T), None, None, zeta, geom
        A, b, d, flux = deformable_coefficients(geom, zeta, self.visc, points_first=True, without_volume=True)
        return A, b, d, flux, zeta, geom

    # ------------------------------------------------------------------ linear algebra
    def factor(self, shift: tuple | None = None):
        """Banded LU of the collocation matrix, optionally with extra operators added to J A.

        shift : None or (g_nodes (n, k, k), g_mid (n-1, k, k)) added to J A at nodes / midpoints.
        Returns an opaque factorisation for :meth:`solve_factored`.
        """
        factors = self._factor_only(shift)
        if not self.fixed:
            # the response to a unit pressure, and its volume flux
            (y_d, f_d), = self._back_substitute(factors, [(self.d_nodes, self.d_mid)])
            factors["pressure_response"] = (y_d, f_d, self._flux_integral(y_d, f_d))
        return factors

    def _factor_only(self, shift):
        a_nodes, a_mid = self.a_nodes, self.a_mid
        if shift is not None:
            a_nodes = a_nodes + shift[0]
            a_mid = a_mid + shift[1]
        kl, ku = band_widths(self.k, len(self.bc[0]))
        bc_rows, bc_cols = _bc_entries(self.n, self.k, *self.bc)
        ab = kernels.band_matrix(a_nodes, a_mid, self.h, kl, ku, len(self.bc[0]), bc_rows, bc_cols)
        if ab is None:
            ab = self._band_matrix(a_nodes, a_mid)
        lu, piv, info = lapack.dgbtrf(ab, kl, ku, overwrite_ab=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"collocation matrix is singular (dgbtrf info={info})")
        return {"lu": lu, "piv": piv, "kl": kl, "ku": ku, "a_nodes": a_nodes, "a_mid": a_mid}

    def _band_matrix(self, a_nodes, a_mid):
        """The collocation matrix in LAPACK band storage (numpy; kernels.band_matrix is the same)."""
        h = self.h[:, None, None]
        ai, aj = a_nodes[:-1], a_nodes[1:]
        eye = np.eye(self.k)
        half_h = 0.5 * h
        mid2 = 2.0 * a_mid
        left = a_mid @ ai
        left *= half_h
        left += ai
        left += mid2
        left *= -h / 6.0
        left -= eye
        right = a_mid @ aj
        right *= -half_h
        right += aj
        right += mid2
        right *= -h / 6.0
        right += eye
        idx_left, idx_right, idx_bc, band_shape = _band_index(self.n, self.k, *self.bc)
        ab = np.zeros(band_shape)
        flat = ab.reshape(-1)
        flat[idx_left] = left
        flat[idx_right] = right
        flat[idx_bc] = 1.0
        return ab

    def _back_substitute(self, factors, sources):
        """Solutions (y (n, k), f (n, k)) for sources [(b_nodes, b_mid), ...], one dgbtrs for all."""
        a_mid = factors["a_mid"]
        k, n, c = self.k, self.n, len(sources)
        p = len(self.bc[0])
        if c == 1:
            b_nodes, b_mid = sources[0][0][:, :, None], sources[0][1][:, :, None]
        else:
            b_nodes = np.stack([src[0] for src in sources], axis=-1)  # (n, k, c)
            b_mid = np.stack([src[1] for src in sources], axis=-1)
        rhs = kernels.interval_sources(a_mid, b_nodes, b_mid, self.h, p)
        if rhs is None:
            h = self.h[:, None, None]
            bi, bj = b_nodes[:-1], b_nodes[1:]
            const = h / 6.0 * (bi + bj + 4.0 * b_mid - 0.5 * h * (a_mid @ (bj - bi)))  # (n-1, k, c)
            rhs = np.zeros((k * n, c))
            rhs[p:p + k * (n - 1)] = const.reshape(-1, c)
        x, info = lapack.dgbtrs(factors["lu"], factors["kl"], factors["ku"], rhs, factors["piv"], overwrite_b=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"dgbtrs failed (info={info})")
        y = x.reshape(n, k, c)
        f = factors["a_nodes"] @ y + b_nodes
        return [(y[:, :, i], f[:, :, i]) for i in range(c)]

    def _flux_integral(self, y, f):
        """Cumulative V(s_i) = int_0^s_i 2 pi J x v^n (Simpson with the collocation midpoint), (n,)."""
        vn = y[:, VN]
        vn_mid = 0.5 * (vn[:-1] + vn[1:]) - self.h / 8.0 * (f[1:, VN] - f[:-1, VN])
        g, g_mid = self.flux_nodes * vn, self.flux_mid * vn_mid
        return np.concatenate([[0.0], np.cumsum(self.h / 6.0 * (g[:-1] + 4.0 * g_mid + g[1:]))])

    def solve_factored(self, factors, b_nodes: np.ndarray | None = None, b_mid: np.ndarray | None = None):
        """Solve with a factorisation from :meth:`factor` for a source (default: the shell's own b).

        Returns (Y (k + 2, n), F (k + 2, n)) in the order of ode.STATE_NAMES plus P (for the
        deformable shell: [v^s, T, v^n, w, M, Q, V, P]; fixed: [v^s, T]) and their label
        derivatives at the nodes (F = J f, including the shift of the factorisation).
        """
        if b_nodes is None:
            b_nodes, b_mid = self.b_nodes, self.b_mid
        (y, f), = self._back_substitute(factors, [(b_nodes, b_mid)])
        return self._with_pressure(factors, y, f)

    def _with_pressure(self, factors, y, f):
        """(Y, F) of :meth:`solve_factored` from the plain solution (y, f) of a source."""
        if self.fixed:
            return np.ascontiguousarray(y.T), np.ascontiguousarray(f.T)
        y_d, f_d, volume_d = factors["pressure_response"]
        volume = self._flux_integral(y, f)
        pressure = -volume[-1] / volume_d[-1]
        y = y + pressure * y_d
        f = f + pressure * f_d
        volume = volume + pressure * volume_d
        n = self.n
        Y = np.empty((self.k + 2, n))
        F = np.empty((self.k + 2, n))
        Y[:self.k], F[:self.k] = y.T, f.T
        Y[V], F[V] = volume, self.flux_nodes * y[:, VN]
        Y[V + 1], F[V + 1] = pressure, 0.0
        return Y, F

    def solve(self, shift=None, b_nodes=None, b_mid=None):
        """Factor and solve once: (Y, F) as :meth:`solve_factored` (the source and the unit
        pressure in one back-substitution)."""
        factors = self._factor_only(shift)
        if b_nodes is None:
            b_nodes, b_mid = self.b_nodes, self.b_mid
        if self.fixed:
            (y, f), = self._back_substitute(factors, [(b_nodes, b_mid)])
        else:
            (y, f), (y_d, f_d) = self._back_substitute(factors, [(b_nodes, b_mid), (self.d_nodes, self.d_mid)])
            factors["pressure_response"] = (y_d, f_d, self._flux_integral(y_d, f_d))
        return self._with_pressure(factors, y, f)

    # ------------------------------------------------------------------ accuracy
    def equation_residual(self, y: np.ndarray, f: np.ndarray) -> float:
        """Relative max-norm residual of the collocation equations for a plain solution (y, f).

        max_i |Y_{i+1} - Y_i - h/6 (F_i + 4 F(Y_m) + F_{i+1})| / max_i |Y_{i+1} - Y_i| over the
        collocated states: the round-off of the banded solve (the discrete force balance), ~1e-12.
        """
        k = self.k
        fast = kernels.equation_residual(y, f, self.h, self.a_mid, self.b_mid, None if self.fixed else self.d_mid, k)
        if fast is not None:
            return fast
        ym = self.midpoint_state(y[:k], f[:k])
        fm = _matvec(self.a_mid, ym.T).T + self.b_mid.T
        if not self.fixed:
            fm = fm + self.d_mid.T * y[-1, 0]
        res = y[:k, 1:] - y[:k, :-1] - self.h / 6.0 * (f[:k, :-1] + 4.0 * fm + f[:k, 1:])
        scale = np.max(np.abs(y[:k, 1:] - y[:k, :-1]), axis=1, keepdims=True)
        scale = np.where(scale > 0, scale, 1.0)
        return float(np.max(np.abs(res) / scale))

    def midpoint_state(self, y: np.ndarray, f: np.ndarray) -> np.ndarray:
        """The collocation solution at the interval midpoints (rows of y), shape (rows, n-1)."""
        return 0.5 * (y[:, :-1] + y[:, 1:]) - self.h / 8.0 * (f[:, 1:] - f[:, :-1])

    def rms_residuals(self, y: np.ndarray, f: np.ndarray, scale: float) -> np.ndarray:
        """solve_bvp's residual estimate per interval, relative to scale + |f| (scale = atol/rtol).

        y, f : from :meth:`solve` without shift (the plain system); rows as STATE_NAMES (+ P).
        The collocation residual at the midpoint is zero (exact linear solve); the rms is the
        5-point Lobatto quadrature of |y' - J f|^2 / (scale + |J f|)^2 of the cubic Hermite
        interpolant over the collocated components (and V).
        """
        if self._lobatto is None:
            raise ValueError("rms_residuals: the system was built with lobatto=False")
        rows = self.k if self.fixed else self.k + 1
        k, m = self.k, self.n - 1
        # the cubic Hermite interpolant at the fractions 1/2 -+ offset of every interval (fixed weights),
        # both fractions at once in the points-first layout (2, n-1, rows)
        a, b, d, flux = self._lobatto_both
        fast = kernels.rms_residuals(y, f, self.h, a, b, d, flux, scale, rows, _HERMITE_LOBATTO_2D)
        if fast is not None:
            return fast
        yt, ft = y[:rows].T, f[:rows].T  # (n, rows) views
        h = self.h[:, None]
        y0, y1 = yt[:-1], yt[1:]
        hf0, hf1 = ft[:-1] * h, ft[1:] * h
        w = _HERMITE_LOBATTO
        yy = w[0] * y0 + w[1] * hf0 + w[2] * y1 + w[3] * hf1  # (2, n-1, rows)
        dy = w[4] * ((y0 - y1) / h) + (w[5] * hf0 + w[6] * hf1) / h
        fy = np.empty_like(yy)
        fk = _matvec(a, yy[:, :, :k].reshape(2 * m, k)) + b
        if not self.fixed:
            fk += d * y[-1, 0]
            fy[:, :, k] = flux.reshape(2, m) * yy[:, :, VN]
        fy[:, :, :k] = fk.reshape(2, m, k)
        r = (dy - fy) / (scale + np.abs(fy))
        r *= r
        return np.sqrt(0.5 * 49.0 / 90.0 * r.sum(axis=(0, 2)))


def _compiled_coefficients(shape: Shape, zeta: ParitySpline, s: np.ndarray, visc: Viscosities):
    """CollocationSystem._coefficients of the deformable shell by the compiled kernel
    (:mod:`cortex.axisym.kernels`), or None where it does not apply (no numba; a tension spline
    that is not an even scalar one on the shape's knots; points inside the pole regularisation zone)."""
    spline = shape._xz_spline
    if (zeta._polynomials.ndim != 2 or np.ndim(zeta.pole) != 0 or zeta.pole != 1 or zeta._n != spline._n
            or zeta.spacing != spline.spacing
            or np.any((s > 0.0) & (s < shape._pole_cutoff))):
        return None
    result = kernels.deformable_geometry_coefficients(s, spline.spacing, spline._n, spline._polynomials,
                                                      zeta._polynomials, spline._pole_zone, visc)
    if result is None:
        return None
    A, b, d, flux, zeta_values, geometry = result
    return A, b, d, flux, zeta_values, Geometry(**geometry)


def _matvec(a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Stacked matrix-vector products a[m] @ x[m]: (m, k, k), (m, k) -> (m, k) (matmul, not einsum: 10x faster)."""
    return (a @ x[:, :, None])[:, :, 0]


def _slice_geometry(geom, part: slice):
    from .shape import Geometry

    return Geometry(**{name: getattr(geom, name)[part] for name in Geometry.__dataclass_fields__})


def refined_mesh(mesh: np.ndarray, rms: np.ndarray, rtol: float) -> np.ndarray:
    """solve_bvp's refinement: one node into intervals with rtol < rms < 100 rtol, two above."""
    h = np.diff(mesh)
    one = np.flatnonzero((rms > rtol) & (rms < 100 * rtol))
    two = np.flatnonzero(rms >= 100 * rtol)
    new = [mesh, mesh[one] + 0.5 * h[one], mesh[two] + h[two] / 3.0, mesh[two] + 2.0 * h[two] / 3.0]
    return np.sort(np.concatenate(new))
