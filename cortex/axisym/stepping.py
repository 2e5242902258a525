r"""Time steps of the axisymmetric cortex beyond explicit Euler: the pieces.

The dynamics in material labels
===============================
Between two re-parametrisations the knots are *material* labels s_i: the shape
U = (x_i, z_i) moves with the flow, and the active tension, attached to points that
move along the normal only (S4.10), is seen by a material point to change as

    dX/dt = v^s e_s + v^n n   (S4.9),        dzeta/dt = (v^s / J) dzeta/ds   (J = dsigma/ds),

with (v^s, v^n) the flow on the current shape (the BVP; the label need not be arc
length, the ODE is written in the label). The shape equation is integrated by the
schemes below; the zeta equation, a pure advection, semi-Lagrangian: zeta^{n+1}(s) =
zeta^n(s + D(s)) with D the label displacement of the characteristic over the step
(trapezoidal rule with the speeds at the start and at the predicted end,
:func:`characteristic_shift`), interpolated by the quintic parity spline. (Treating
either advection explicitly is unstable: dzeta/dt = (v^s/J) zeta_s in a Runge-Kutta
stage blew up at dt = 5e-3, t = 1.1, and normal-motion labels, in which the bending
moment M = eta_cb DH/Dt carries the curvature along with v^s, blew up at t = 1.4.)
After each step the knots are re-parametrised to uniform arc length (as the explicit
rule, cortex.axisym.update).

Stiffness and the approximate Jacobian W
=======================================
The stiff part of the shape equation is the relaxation of short shape modes by the
active tension: the normal force C_ab t^ab of the normal balance depends on the shape.
Moving the shape by a normal displacement u changes it, at fixed tensions, by
T dC1[u] + t_phi^phi dC2[u] (:func:`cortex.axisym.ode.normal_force_linearisation`).
Let L y = source be the collocated flow BVP on the current shape; then

    W u := the velocity v^s e_s + v^n n of the BVP solution z of
           L z = G[u_n] e_Q  (homogeneous BCs, its own P; u_n = u . n)

is the part of dU'/dU due to that force (the changes of the tensions and of the other
coefficients with the shape are left out). Measured on the furrow at R_f = 0.6 for a
normal displacement u: |W u - J u| / |J u| = 0.2 % for a bump of width 0.03 (|J u| ~ 500,
the stiff part) and 2 % for cos(12 s); for cos(2 s) 16 % (a non-stiff mode).
Solving (I - g W) k = r costs one back-substitution with the banded LU of L - g G:

    (L - g G) z = G[r_n] e_Q,        k = r + g (z^s e_s + z^n n),

and for r = U' itself k is directly the flow with the normal balance taken at the shape
moved by g k (linearised) — the 1D form of the 3D prototype's step (issue 7 (b), the
total tensions of the current flow).

Schemes (cortex.axisym.integrators)
===================================
* linearly implicit Euler: k = (I - dt W)^{-1} U'(U^n), U^{n+1} = U^n + dt k. First order.
* ROS2 (Verwer, Spee, Blom & Hundsdorfer, SIAM J. Sci. Comput. 20, 1999):

      (I - gamma dt W) k1 = U'(U^n)
      (I - gamma dt W) k2 = U'(U^n + dt k1) - 2 k1
      U^{n+1} = U^n + dt (3/2 k1 + 1/2 k2),     error estimate dt/2 (k1 + k2)

  second order for *any* W (the order conditions do not involve W), L-stable for the
  exact Jacobian for gamma = 1 +- 1/sqrt 2. gamma = 1 - 1/sqrt 2 is used: the stability
  function's error constant gamma - gamma^2 - 1/6 is 0.04 against -1.37 for gamma =
  1 + 1/sqrt 2 (Verwer's choice, made for positivity), and with the stiff modes at
  |dt lambda| ~ 1 that decides the accuracy: at dt = 5e-3 the furrow radius at t = 0.5
  was 2.5e-5 from the dt -> 0 limit against 1.6e-4 with gamma = 1 + 1/sqrt 2, the volume
  drift 2.7e-5 against 1.0e-4. Per step: the flow at U^n (the diagnostics, the frozen
  tensions), one LU of L - gamma dt G with two back-substitutions, the flow at the stage
  shape: three banded LUs.

Volume: every stage velocity has zero volume flux (V(L_h) = 0 in each BVP solve), so the
volume changes only through the scheme's truncation error: O(dt) drift for the first-order
schemes, O(dt^2) for ROS2. The optional conservative correction (time.volume_correction,
AxisymmetricModel.corrected) moves each new shape along its normal by (V_0 - V)/A.

Units: lengths R, times t_a, tensions eta_s / t_a.
"""

from __future__ import annotations

import numpy as np

from .collocation import CollocationSystem
from .ode import Q, VN, VS, hoop_tension, normal_force_linearisation, normal_force_source
from .shape import GL_NODES, GL_WEIGHTS, Shape
from .splines import EVEN, ODD, ParitySpline
from .update import curve_spline, invert_arc_length

__all__ = ["ROS2_GAMMA", "knot_rates", "frozen_tensions", "normal_force_shift", "normal_force_rhs",
           "reparametrise", "advected", "characteristic_shift"]

ROS2_GAMMA = 1.0 - 1.0 / np.sqrt(2.0)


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
    geom = knot_geometry if knot_geometry is not None else system.knot_geometry()
    vals = system.at_knots(y, f)
    vs, vn = (vals[VS] if tangential else 0.0), vals[VN]
    out = np.empty((3, shape.s.size))
    out[0] = vs * geom.cos_psi + vn * geom.sin_psi
    out[1] = vs * geom.sin_psi - vn * geom.cos_psi
    out[2] = vals[VS] / geom.jac
    out[0, 0] = 0.0  # pole on the axis, equator in z = 0 (exact parities)
    out[1, -1] = 0.0
    out[2, 0] = out[2, -1] = 0.0
    return out


def advected(zeta: ParitySpline, shift: np.ndarray) -> np.ndarray:
    """zeta(s_i + shift_i) at the knots s_i of the spline (semi-Lagrangian remap)."""
    label = np.linspace(0.0, zeta.half_length, zeta.values.shape[0])
    return zeta(label + shift)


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


def reparametrise(x: np.ndarray, z: np.ndarray, zeta: np.ndarray, half_length: float,
                  target_volume: float | None = None) -> tuple[Shape, np.ndarray]:
    """New knots uniform in arc length for a shape and tension given at uniform labels.

    Parameters
    ----------
    x, z, zeta : arrays (N + 1,) at labels i * half_length / N
    half_length : the label length (R)
    target_volume : optional, the conservative volume correction: the new knots are moved
        along the normal by the uniform distance delta = (V_target - V) / A (V, A of the curve,
        from the same 6-point Gauss evaluation as its arc length; one Newton step, the
        remaining error O(delta^2 H A)). The moved knots are uniform in the arc length of the
        moved curve up to delta psi(s) (~1e-5; the ODE is written in the label, J = 1 + delta C1),
        its half length L + delta pi/2.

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
    h = label[1] - label[0]
    values, slopes = curve.at_fractions(GL_NODES, 1, count=label.size - 1).reshape(2, -1, 2)  # Gauss points
    speed = np.hypot(slopes[:, 0], slopes[:, 1])
    weights = np.tile(h * GL_WEIGHTS, label.size - 1)
    arc = np.concatenate([[0.0], np.cumsum((weights * speed).reshape(label.size - 1, -1).sum(axis=1))])
    new_half_length = float(arc[-1])
    targets = np.linspace(0.0, new_half_length, label.size)
    lab = invert_arc_length(arc, label, targets)
    new_zeta = ParitySpline(zeta, half_length, EVEN, EVEN)(lab)
    if target_volume is None:
        xz = curve(lab)
        return Shape(xz[:, 0], xz[:, 1], new_half_length), new_zeta
    volume = 2.0 * np.pi * np.sum(weights * values[:, 0] ** 2 * slopes[:, 1])
    area = 4.0 * np.pi * np.sum(weights * values[:, 0] * speed)
    delta = (target_volume - volume) / area
    xz, dxz = curve.evaluate(lab, 1)
    jac = np.hypot(dxz[:, 0], dxz[:, 1])
    new_x = xz[:, 0] + delta * dxz[:, 1] / jac
    new_z = xz[:, 1] - delta * dxz[:, 0] / jac
    new_x[0], new_z[-1] = 0.0, 0.0
    return Shape(new_x, new_z, new_half_length + delta * 0.5 * np.pi), new_zeta
