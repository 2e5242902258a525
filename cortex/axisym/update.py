"""One explicit Euler shape update with re-parametrisation (S4.9, S4.10; AXISYM.md section 10).

Given the shape at t (knots s_i uniform in arc length on [0, L_h]), the active
tension at the knots and the flow:

1. Lagrangian move X^L_i = X_i + dt (v^s e_s + v^n n)_i  (S4.9),
2. Euler move X^E_i = X_i + dt v^n_i n_i (used only for zeta, S4.10),
3. arc lengths S_L(s_i), S_E(s_i) of both curves in the old label (parity
   splines, 6-point Gauss-Legendre per interval); new half length
   L_h' = S_L(L_h); S_E rescaled to end at L_h' (the two curves coincide to
   O(dt^2) per step; the rescaling keeps pole and equator in correspondence),
4. new knots sigma_j = j L_h'/N: positions X^L(S_L^{-1}(sigma_j)) and active
   tension zeta(S_E^{-1}(sigma_j)), i.e. zeta stays attached to points that move
   along the normal only, as in the 3D rule (MODEL.md section 4).

The inversion uses d(s) = S(s) - s S_N/s_N, smooth and odd about both ends, and
Newton's iteration on S(s) = sigma with S' = S_N/s_N + d'(s) (started from the
piecewise-linear inverse through the knots; quadratic convergence, 2 iterations at dt = 1e-3).
Both moved curves are splined together (one 4-column parity spline) so their
arc lengths come from one evaluation.
"""

from __future__ import annotations

import functools

import numpy as np

from . import kernels
from .shape import GL_NODES, GL_WEIGHTS, Shape
from .solve import FlowSolution
from .splines import EVEN, ODD, ParitySpline

__all__ = ["advance_shape", "curve_spline", "cumulative_arc_length", "invert_arc_length"]


_CURVE_POLE = np.array([ODD, EVEN])
_CURVE_EQUATOR = np.array([EVEN, ODD])
_MOVED_POLE = np.array([ODD, ODD, EVEN, EVEN])  # columns x_l, x_e, z_l, z_e of advance_shape
_MOVED_EQUATOR = np.array([EVEN, EVEN, ODD, ODD])


def curve_spline(x: np.ndarray, z: np.ndarray, half_length: float) -> ParitySpline:
    """Vector parity spline of a meridian curve (x odd/even, z even/odd) in a uniform label."""
    return ParitySpline(np.stack([x, z], axis=-1), half_length, _CURVE_POLE, _CURVE_EQUATOR)


def cumulative_arc_length(curve: ParitySpline, label: np.ndarray) -> np.ndarray:
    """Arc length S(label_i) from the pole of a curve spline at uniform labels (N + 1,).

    ``curve`` has columns (x, z) — or several curves (x1, z1, x2, z2, ...), then the
    result is (N + 1, n_curves).
    """
    h = label[1] - label[0]
    tangent = curve.at_fractions(GL_NODES, 1, count=label.size - 1)[1]  # (N, 6 Gauss points, columns)
    speed = np.hypot(tangent[:, :, 0::2], tangent[:, :, 1::2])
    arc = np.zeros((label.size, speed.shape[2]))
    np.cumsum(h * np.einsum("ikc,k->ic", speed, GL_WEIGHTS), axis=0, out=arc[1:])
    return arc[:, 0] if curve.values.shape[1] == 2 else arc


def invert_arc_length(arc: np.ndarray, label: np.ndarray, targets: np.ndarray,
                      max_iter: int = 50, tol: float = 1e-14) -> np.ndarray:
    """Labels l with S(l) = targets, for S given at the uniform labels (both (N + 1,)).

    S(l) = l S_N / l_N + d(l) with d odd about both ends (interpolated by a parity
    spline); solved by Newton's iteration l -> l - (S(l) - target) / S'(l).
    ``arc`` and ``targets`` may also be (N + 1, c): c curves inverted at once (one spline,
    one evaluation per iteration), the result (N + 1, c).
    """
    ratio = label[-1] / arc[-1]
    deviation = arc - np.multiply.outer(label, 1.0 / ratio)
    deviation[0] = deviation[-1] = 0.0
    spl_d = ParitySpline(deviation, label[-1], ODD, ODD)
    # start from the piecewise-linear inverse through the knots (error O(h^2 S''), one Newton
    # step fewer than from targets * ratio; the root is the same)
    if arc.ndim == 1:
        lab = np.interp(targets, arc, label)
    else:
        lab = np.stack([np.interp(targets[:, c], arc[:, c], label) for c in range(arc.shape[1])], axis=1)
    columns = None if arc.ndim == 1 else _column_labels(*arc.shape)
    step = label[1] - label[0]
    if arc.ndim == 2 and spl_d._polynomials.ndim == 3:
        lab = np.ascontiguousarray(lab)
        done = kernels.newton_labels(spl_d, lab, np.ascontiguousarray(targets, dtype=float),
                                     ratio, tol * label[-1], max_iter,
                                     -step, label[-1] + step)
        if done is not None and done != 0:
            if 0 < done <= max_iter:
                lab[0], lab[-1] = 0.0, label[-1]
                return lab
            raise ValueError("arc-length inversion did not converge (the time step moves points too far)")
    for _ in range(max_iter):
        if np.min(lab) >= -step and np.max(lab) <= label[-1] + step:
            d, dd = (v.reshape(lab.shape) for v in spl_d.values_and_slopes(lab.reshape(-1), columns))
        else:  # an iterate outside the half meridian (the parities continue the spline)
            d, dd = _evaluate_columns(spl_d, lab)
        new = lab - (lab / ratio + d - targets) / (1.0 / ratio + dd)
        change = np.max(np.abs(new - lab))
        lab = new
        if not np.isfinite(change):
            break
        if change <= tol * label[-1]:
            lab[0], lab[-1] = 0.0, label[-1]
            return lab
    raise ValueError("arc-length inversion did not converge (the time step moves points too far)")


@functools.lru_cache(maxsize=8)
def _column_labels(n: int, c: int) -> np.ndarray:
    """Column index of every entry of a C-ordered (n, c) array, flattened."""
    out = np.tile(np.arange(c), n)
    out.flags.writeable = False
    return out


def _evaluate_columns(spline: ParitySpline, points: np.ndarray) -> np.ndarray:
    """Value and first derivative of a spline at points: column c of a (m, c) spline at points[:, c]."""
    if points.ndim == 1:
        return spline.evaluate(points, 1)
    return spline.evaluate(points, 1, columns=np.broadcast_to(np.arange(points.shape[1]), points.shape))


def advance_shape(shape: Shape, zeta: np.ndarray, flow: FlowSolution, dt: float,
                  zeta_spline: ParitySpline | None = None) -> tuple[Shape, np.ndarray]:
    """One explicit Euler step: the new Shape and the active tension at its knots.

    Parameters
    ----------
    shape : Shape at time t (N + 1 knots)
    zeta : array (N + 1,), active tension at the knots at time t
    flow : FlowSolution on ``shape``
    dt : time step (t_a)
    zeta_spline : optional, the even/even parity spline of ``zeta`` on ``shape`` (built when not given)

    Raises ValueError when the moved meridian is not a valid shape (e.g. the neck
    crossed the axis).
    """
    system = flow.system
    if system is not None and system.shape is shape and system.knot_index is not None:
        geom, index = system._geometry, system.knot_index  # the solve's geometry at the knots (mesh nodes)
        cos_psi, sin_psi = geom.cos_psi[index], geom.sin_psi[index]
    else:
        (_, xp), (_, zp) = shape.knot_derivatives(1)
        jac = np.hypot(xp, zp)
        cos_psi, sin_psi = xp / jac, zp / jac
    normal_x, normal_z = sin_psi, -cos_psi
    n = shape.s.size
    # the Lagrangian (S4.9) and the Euler (S4.10, for zeta) moves, columns x_l, x_e, z_l, z_e
    moved = np.empty((n, 4))
    moved[:, 0] = shape.x + dt * (flow.v_s * cos_psi + flow.v_n * normal_x)
    moved[:, 2] = shape.z + dt * (flow.v_s * sin_psi + flow.v_n * normal_z)
    moved[:, 1] = shape.x + dt * flow.v_n * normal_x
    moved[:, 3] = shape.z + dt * flow.v_n * normal_z
    moved[0, :2] = 0.0  # pole on the axis, equator in z = 0 (v^s(L_h) = 0, psi = pi/2)
    moved[-1, 2:] = 0.0
    if not np.isfinite(moved).all():
        raise ValueError("the moved shape has non-finite coordinates")
    if np.any(moved[1:, 0] <= 0):
        raise ValueError(f"the meridian crossed the symmetry axis (min x = {np.min(moved[1:, 0]):.3g})")
    label = shape.s
    # both curves in one spline (x columns odd/even, z columns even/odd: two parity groups)
    curves = ParitySpline(moved, shape.half_length, _MOVED_POLE, _MOVED_EQUATOR)
    arcs = kernels.moved_arc_lengths(curves, GL_NODES, GL_WEIGHTS)
    if arcs is None:
        h = label[1] - label[0]
        tangent = curves.at_fractions(GL_NODES, 1, count=n - 1)[1]  # (N, 6 Gauss points, 4)
        speed = np.hypot(tangent[:, :, :2], tangent[:, :, 2:])
        arcs = np.zeros((n, 2))
        np.cumsum(h * np.einsum("ikc,k->ic", speed, GL_WEIGHTS), axis=0, out=arcs[1:])
    arc_l, arc_e = arcs[:, 0], arcs[:, 1]
    new_half_length = float(arc_l[-1])
    arc_e *= new_half_length / arc_e[-1]
    targets = np.linspace(0.0, new_half_length, n)
    labels = invert_arc_length(arcs, label, np.stack([targets, targets], axis=1))
    label_l, label_e = labels[:, 0], labels[:, 1]
    if zeta_spline is None:
        zeta_spline = ParitySpline(zeta, shape.half_length, EVEN, EVEN)
    # x_l, z_l at label_l (columns 0 and 2 of the curves) and zeta at label_e
    xz = curves.values_at(np.concatenate([label_l, label_l]), _final_columns(n))
    new_zeta = zeta_spline.values_at(label_e)
    new_shape = Shape(xz[:n], xz[n:], new_half_length)
    return new_shape, new_zeta


@functools.lru_cache(maxsize=8)
def _final_columns(n: int) -> np.ndarray:
    out = np.repeat(np.array([0, 2]), n)
    out.flags.writeable = False
    return out
