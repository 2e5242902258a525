r"""Time steps of the axisymmetric cortex beyond explicit Euler.

The dynamics in normal-motion labels
====================================
Between two re-parametrisations the knots are labels s_i that move with the normal
velocity only, as ζ's carriers in S4.10 (and as the nodes of the 3D model, MODEL.md
section 4): the shape U = (x_i, z_i) and the active tension zeta_i at the labels evolve by

    dX/dt    = v^n n,          dzeta/dt = 0,

with v^n the flow on the current shape (the BVP; the label need not be arc length,
the ODE is written in the label). The tangential flow v^s only re-parametrises the
curve, so the shape is the one of S4.9 (which moves it with v^s e_s + v^n n), and
zeta stays attached to points that move along the normal (S4.10) exactly, with no
advection term to limit the step (a material-label form, dzeta/dt = v^s dzeta/dsigma,
is an explicit advection and was unstable at dt = 5e-3). After each step the knots
are re-parametrised to uniform arc length (quintic parity splines, as the explicit
rule); zeta is interpolated there, a semi-Lagrangian remap. Explicit Euler on this
system is S4.9/S4.10 up to O(dt^2) per step (cortex.axisym.update).

Stiffness and the approximate Jacobian W
=======================================
The stiff part of F is the relaxation of short shape modes by the active tension:
the normal force C_ab t^ab of the normal balance depends on the shape. Moving the
shape by a normal displacement u changes it, at fixed tensions, by
T dC1[u] + t_phi^phi dC2[u] (:func:`cortex.axisym.ode.normal_force_linearisation`).
Let L y = source be the collocated flow BVP on the current shape; then

    W u := z^n n for the BVP solution z of
           L z = G[u_n] e_Q  (homogeneous BCs, its own P; u_n = u . n),

is the part of dF/dU due to that force (the changes of the tensions and of the
other coefficients with the shape are left out). Solving (I - g W) k = r costs
one BVP solve with the same banded structure: k = r + g W k gives

    (L - g G) z = G[r_n] e_Q,        k = r + g W-part of z,

i.e. the normal balance taken at the shape moved by g k (linearised) — the 1D form
of the 3D prototype's step (issue 7 (b): the total tensions of the current flow).

Schemes
=======
* ``linearly-implicit`` (theta = 1): k = (I - dt W)^{-1} F(U^n), U^{n+1} = U^n + dt k.
  First order, damps the stiff modes (L-stable for W = dF/dU).
* ``rosenbrock2`` (ROS2 of Verwer, Spee, Blom & Hundsdorfer, SIAM J. Sci. Comput. 20,
  1999), gamma = 1 + 1/sqrt(2):

      (I - gamma dt W) k1 = F(U^n)
      (I - gamma dt W) k2 = F(U^n + dt k1) - 2 k1
      U^{n+1} = U^n + dt (3/2 k1 + 1/2 k2),     error estimate dt/2 (k1 + k2)

  Second order for *any* W (the order conditions do not involve W), L-stable for the
  exact Jacobian. Per step: the flow at U^n (needed anyway for the diagnostics and the
  frozen tensions), one factorisation of L - gamma dt G with two back-substitutions, and
  the flow at the stage shape U^n + dt k1: three banded LUs.

Volume: every stage velocity has zero volume flux (V(L_h) = 0 for each BVP solve), so
the volume changes only through the scheme's truncation error: O(dt) drift for the
first-order schemes, O(dt^2) for ROS2. An optional conservative correction moves the
new shape along its normal by the uniform dV / A (``volume_correction``).

Units: lengths R, times t_a, tensions eta_s / t_a.
"""

from __future__ import annotations

import numpy as np

from .collocation import CollocationSystem, HermiteSolution
from .ode import Q, VN, VS, hoop_tension, normal_force_linearisation, normal_force_source
from .shape import Shape
from .splines import EVEN, ODD, ParitySpline
from .update import curve_spline, cumulative_arc_length, invert_arc_length

__all__ = ["ROS2_GAMMA", "knot_rates", "frozen_tensions", "normal_force_shift", "normal_force_rhs",
           "reparametrise", "labelled_shape", "volume_corrected"]

ROS2_GAMMA = 1.0 - 1.0 / np.sqrt(2.0)


def _at_knots(system: CollocationSystem, y: np.ndarray, f: np.ndarray) -> np.ndarray:
    """The collocation unknowns at the shape knots (nodal values where the knots are nodes)."""
    knots = system.shape.s
    mesh = system.mesh
    if mesh.size == knots.size and np.array_equal(mesh, knots):
        return y
    return HermiteSolution(mesh, y, f)(knots)


def knot_rates(system: CollocationSystem, y: np.ndarray, f: np.ndarray, knot_geometry=None,
               tangential: bool = True) -> np.ndarray:
    """Knot velocities of the system's shape for the BVP solution (y, f).

    Returns array (3, N + 1): dx/dt, dz/dt = v^s e_s + v^n n (``tangential``; else v^n n)
    (R/t_a) and the label speed v^s / J of the material points relative to the labels of
    normal motion (1/t_a). ``y`` may be any solution of the system (also one of a shifted
    or homogeneous solve). ``knot_geometry``: the shape's Geometry at its knots (computed
    when not given).
    """
    shape = system.shape
    geom = knot_geometry if knot_geometry is not None else shape.geometry(shape.s)
    vals = _at_knots(system, y, f)
    vs, vn = (vals[VS] if tangential else 0.0), vals[VN]
    out = np.empty((3, shape.s.size))
    out[0] = vs * geom.cos_psi + vn * geom.sin_psi
    out[1] = vs * geom.sin_psi - vn * geom.cos_psi
    out[2] = vals[VS] / geom.jac
    out[0, 0] = 0.0  # pole on the axis, equator in z = 0 (exact parities)
    out[1, -1] = 0.0
    out[2, 0] = out[2, -1] = 0.0
    return out


def advected(zeta_knots: np.ndarray, half_length: float, shift: np.ndarray) -> np.ndarray:
    """zeta(s_i + shift_i) for zeta given at uniform labels (even/even parity spline)."""
    label = np.linspace(0.0, half_length, zeta_knots.size)
    return ParitySpline(zeta_knots, half_length, EVEN, EVEN)(label + shift)


def characteristic_shift(rate_start: np.ndarray, rate_end: np.ndarray, half_length: float, dt: float) -> np.ndarray:
    """Label displacement D of the characteristic of zeta_t = (v^s/J) zeta_s that ends at each knot.

    Trapezoidal rule along the characteristic (second order): D = dt/2 [a_0(s + D) + a_1(s)],
    with a_0, a_1 the label speeds v^s/J at the start and (predicted) end of the step,
    one fixed-point pass from D = dt a_0(s). a is odd about pole and equator.
    """
    label = np.linspace(0.0, half_length, rate_start.size)
    spline = ParitySpline(rate_start, half_length, ODD, ODD)
    first = dt * rate_start
    return 0.5 * dt * (spline(label + first) + rate_end)


def frozen_tensions(system: CollocationSystem, y: np.ndarray, f: np.ndarray):
    """(T, t_phi^phi) of the solution (y, f) at the nodes and at the midpoints (for the shift)."""
    mid = system.midpoint_state(y, f)
    t_nodes = hoop_tension(system.geom_nodes, system.zeta_nodes, y, system.visc)
    t_mid = hoop_tension(system.geom_mid, system.zeta_mid, mid, system.visc)
    return (y[1].copy(), t_nodes), (mid[1].copy(), t_mid)


def normal_force_shift(system: CollocationSystem, tensions, gdt: float):
    """(g_nodes, g_mid): gdt * G in the Q row, to add to J A (the normal force at X + gdt v^n n)."""
    k = system.k
    out = []
    for geom, a, (tension, hoop) in ((system.geom_nodes, system.a_nodes, tensions[0]),
                                     (system.geom_mid, system.a_mid, tensions[1])):
        g = np.zeros_like(a)
        g[:, Q, :] = gdt * normal_force_linearisation(geom, a, tension, hoop)[:, :k]
        out.append(g)
    return tuple(out)


def normal_force_rhs(system: CollocationSystem, tensions, u_knots: np.ndarray):
    """(b_nodes, b_mid): the Q-row source G[u] for a normal displacement u given at the knots.

    u is interpolated by an even/even parity spline (v^n parities); its arc-length
    derivatives are taken as label derivatives / J (the base shape is parametrised by
    arc length up to interpolation error, J' ~ 0).
    """
    shape = system.shape
    spline = ParitySpline(u_knots, shape.half_length, EVEN, EVEN)
    out = []
    for geom, points, (tension, hoop) in ((system.geom_nodes, system.mesh, tensions[0]),
                                          (system.geom_mid, system.mesh[:-1] + 0.5 * system.h, tensions[1])):
        u, du, ddu = spline.evaluate(points, 2)
        b = np.zeros((points.size, system.k))
        b[:, Q] = normal_force_source(geom, tension, hoop, u, du / geom.jac, ddu / geom.jac**2)
        out.append(b)
    return tuple(out)


def labelled_shape(x: np.ndarray, z: np.ndarray, half_length: float) -> Shape:
    """A Shape whose knots are the given points at uniform *labels* on [0, half_length].

    The label need not be arc length (the stages of a step keep the labels of its start).
    """
    return Shape(x, z, half_length)


def reparametrise(x: np.ndarray, z: np.ndarray, zeta: np.ndarray, half_length: float) -> tuple[Shape, np.ndarray]:
    """New knots uniform in arc length for a shape and tension given at uniform labels.

    Parameters
    ----------
    x, z, zeta : arrays (N + 1,) at labels i * half_length / N
    half_length : the label length (R)

    Returns (Shape with N + 1 knots uniform in arc length, zeta at its knots).
    Raises ValueError when the curve is not a valid meridian.
    """
    x = np.array(x, dtype=float)
    z = np.array(z, dtype=float)
    x[0], z[-1] = 0.0, 0.0
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(z)) and np.all(np.isfinite(zeta))):
        raise ValueError("the moved shape has non-finite coordinates")
    if np.any(x[1:] <= 0):
        raise ValueError(f"the meridian crossed the symmetry axis (min x = {np.min(x[1:]):.3g})")
    label = np.linspace(0.0, half_length, x.size)
    curve = curve_spline(x, z, half_length)
    arc = cumulative_arc_length(curve, label)
    new_half_length = float(arc[-1])
    targets = np.linspace(0.0, new_half_length, label.size)
    lab = invert_arc_length(arc, label, targets)
    xz = curve(lab)
    new_zeta = ParitySpline(zeta, half_length, EVEN, EVEN)(lab)
    return Shape(xz[:, 0], xz[:, 1], new_half_length), new_zeta


def volume_corrected(shape: Shape, target_volume: float) -> Shape:
    """The shape moved along its normal by the uniform distance (V_target - V) / A (one Newton step).

    Conservative correction of the volume drift of a time step (O(dt^2) per step for a
    first-order scheme); the knots are re-parametrised to arc length afterwards.
    """
    geom = shape.geometry(shape.s)
    delta = (target_volume - shape.volume) / shape.area
    x = shape.x + delta * geom.sin_psi
    z = shape.z - delta * geom.cos_psi
    new, _ = reparametrise(x, z, np.zeros_like(x), shape.half_length)
    return new

