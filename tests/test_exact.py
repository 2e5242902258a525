"""Tests of cortex.exact: spherical harmonics, exact sphere flows, error norms."""

import math

import numpy as np
import pytest
from scipy.special import sph_harm_y

from cortex.exact import (
    deformable_sphere_velocity,
    error_norms,
    fixed_sphere_velocity,
    random_modes,
    real_sph_harm,
    real_sph_harm_grad,
    sphere_mode_response,
    sphere_pressure,
    zeta_from_modes,
)

LMAX = 4
ALL_LM = [(l, m) for l in range(LMAX + 1) for m in range(-l, l + 1)]
POLES = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])


def random_unit(n, seed=0):
    p = np.random.default_rng(seed).normal(size=(n, 3))
    return p / np.linalg.norm(p, axis=1)[:, None]


def sample_points():
    return np.vstack([random_unit(40, 1), POLES, [[1.0, 0, 0], [0, -1.0, 0]]])


def quadrature(nz=12, nphi=24):
    """Gauss-Legendre in cos(theta) x uniform phi: exact for the degrees used here."""
    z, wz = np.polynomial.legendre.leggauss(nz)
    phi = 2 * np.pi * np.arange(nphi) / nphi
    Z, PHI = np.meshgrid(z, phi, indexing="ij")
    s = np.sqrt(1 - Z**2)
    pts = np.stack([s * np.cos(PHI), s * np.sin(PHI), Z], axis=-1).reshape(-1, 3)
    w = (wz[:, None] * np.full(nphi, 2 * np.pi / nphi)[None, :]).ravel()
    return pts, w


def tangent_basis(u):
    """Two orthonormal tangent vectors at each unit vector (valid at the poles)."""
    a = np.where(np.abs(u[:, [0]]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    t1 = a - np.sum(a * u, axis=1)[:, None] * u
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    t2 = np.cross(u, t1)
    return t1, t2


# --------------------------------------------------------------------------- harmonics


def test_orthonormality_quadrature():
    pts, w = quadrature()
    Y = np.array([real_sph_harm(l, m, pts) for l, m in ALL_LM])
    gram = (Y * w) @ Y.T
    np.testing.assert_allclose(gram, np.eye(len(ALL_LM)), atol=1e-13)


def test_orthonormality_shifted_center():
    c = np.array([0.3, -1.2, 2.0])
    pts, w = quadrature()
    Y = np.array([real_sph_harm(l, m, 2.5 * pts + c, center=c) for l, m in ALL_LM])
    np.testing.assert_allclose((Y * w) @ Y.T, np.eye(len(ALL_LM)), atol=1e-13)


def test_agrees_with_scipy_complex():
    u = random_unit(60, 3)
    th = np.arccos(np.clip(u[:, 2], -1, 1))
    ph = np.mod(np.arctan2(u[:, 1], u[:, 0]), 2 * np.pi)
    for l in range(9):
        for m in range(-l, l + 1):
            yc = sph_harm_y(l, abs(m), th, ph)
            if m > 0:
                ref = math.sqrt(2) * yc.real
            elif m < 0:
                ref = math.sqrt(2) * yc.imag
            else:
                ref = yc.real
            np.testing.assert_allclose(real_sph_harm(l, m, u), ref, atol=1e-13, err_msg=f"l={l} m={m}")


def test_explicit_low_order():
    u = random_unit(20, 4)
    x, y, z = u.T
    c1 = math.sqrt(3 / (4 * math.pi))
    np.testing.assert_allclose(real_sph_harm(0, 0, u), 1 / math.sqrt(4 * math.pi))
    np.testing.assert_allclose(real_sph_harm(1, 0, u), c1 * z, atol=1e-15)
    np.testing.assert_allclose(real_sph_harm(1, 1, u), -c1 * x, atol=1e-15)  # Condon-Shortley
    np.testing.assert_allclose(real_sph_harm(1, -1, u), -c1 * y, atol=1e-15)
    np.testing.assert_allclose(
        real_sph_harm(2, 0, u), math.sqrt(5 / (16 * math.pi)) * (3 * z**2 - 1), atol=1e-15
    )


def _fd_tangent_derivative(l, m, u, t, h):
    plus = real_sph_harm(l, m, np.cos(h) * u + np.sin(h) * t)
    minus = real_sph_harm(l, m, np.cos(h) * u - np.sin(h) * t)
    return (plus - minus) / (2 * np.sin(h))


@pytest.mark.parametrize("l,m", ALL_LM + [(7, 0), (7, 1), (7, -3), (8, 8), (6, -6)])
def test_gradient_vs_finite_differences_including_poles(l, m):
    u = sample_points()
    G = real_sph_harm_grad(l, m, u)
    assert G.shape == (len(u), 3)
    assert np.all(np.isfinite(G))
    np.testing.assert_allclose(np.sum(G * u, axis=1), 0.0, atol=1e-13)  # tangent
    t1, t2 = tangent_basis(u)
    h = 1e-5
    scale = max(1.0, np.abs(G).max())
    for t in (t1, t2):
        fd = _fd_tangent_derivative(l, m, u, t, h)
        np.testing.assert_allclose(np.sum(G * t, axis=1), fd, atol=1e-8 * scale)


def test_gradient_spherical_components_away_from_poles():
    """Compare with d_theta Y e_theta + (sin theta)^-1 d_phi Y e_phi from scipy's derivatives."""
    u = random_unit(30, 5)
    th = np.arccos(u[:, 2])
    ph = np.mod(np.arctan2(u[:, 1], u[:, 0]), 2 * np.pi)
    e_th = np.stack([np.cos(th) * np.cos(ph), np.cos(th) * np.sin(ph), -np.sin(th)], axis=1)
    e_ph = np.stack([-np.sin(ph), np.cos(ph), 0 * ph], axis=1)
    for l, m in [(2, 1), (3, -2), (4, 0), (4, 3)]:
        y, dy = sph_harm_y(l, abs(m), th, ph, diff_n=1)
        dth, dph = dy[..., 0], dy[..., 1]
        np.testing.assert_allclose(dph, 1j * abs(m) * y, atol=1e-12)
        part = (lambda c: c.real) if m >= 0 else (lambda c: c.imag)
        f = math.sqrt(2) if m != 0 else 1.0
        ref = f * (part(dth)[:, None] * e_th + (part(dph) / np.sin(th))[:, None] * e_ph)
        np.testing.assert_allclose(real_sph_harm_grad(l, m, u), ref, atol=1e-12)


def test_gradient_at_poles_exact_values():
    # Y_11 = -c x  ->  grad_s at the north pole = -c e_x ; Y_1-1 -> -c e_y
    c1 = math.sqrt(3 / (4 * math.pi))
    np.testing.assert_allclose(real_sph_harm_grad(1, 1, POLES), [[-c1, 0, 0]] * 2, atol=1e-15)
    np.testing.assert_allclose(real_sph_harm_grad(1, -1, POLES), [[0, -c1, 0]] * 2, atol=1e-15)
    # zonal modes and m >= 2 have zero gradient at the poles
    for l, m in [(2, 0), (3, 0), (2, 2), (3, -2), (4, 3)]:
        np.testing.assert_allclose(real_sph_harm_grad(l, m, POLES), 0.0, atol=1e-14)


@pytest.mark.parametrize("l,m", [(l, m) for l, m in ALL_LM if l >= 1] + [(6, 2)])
def test_laplacian_eigenvalue(l, m):
    """R^2 Delta_s Y = -l(l+1) Y, two ways (3D Laplacian of the 0-homogeneous extension
    Y(x/|x|), and the 3D divergence of the 0-homogeneous extension of grad_s Y), at r = 1."""
    u = sample_points()
    h = 1e-3
    eye = np.eye(3)
    lap = sum(
        real_sph_harm(l, m, u + h * eye[k]) - 2 * real_sph_harm(l, m, u) + real_sph_harm(l, m, u - h * eye[k])
        for k in range(3)
    ) / h**2
    div = sum(
        (real_sph_harm_grad(l, m, u + h * eye[k])[:, k] - real_sph_harm_grad(l, m, u - h * eye[k])[:, k])
        for k in range(3)
    ) / (2 * h)
    expect = -l * (l + 1) * real_sph_harm(l, m, u)
    tol = 1e-4 * l**4
    np.testing.assert_allclose(lap, expect, atol=tol)
    np.testing.assert_allclose(div, expect, atol=tol)


def test_zeta_from_modes():
    u = sample_points()
    modes = {(0, 0): 2.0, (2, 1): -0.5, (3, -3): 0.25}
    expect = 1.5 + sum(c * real_sph_harm(l, m, u) for (l, m), c in modes.items())
    np.testing.assert_allclose(zeta_from_modes(modes, u, zeta0=1.5), expect)
    np.testing.assert_allclose(zeta_from_modes({}, u, zeta0=0.7), 0.7)


# --------------------------------------------------------------------------- responses


ETAS = [(1.0, 1.0), (1.0, 0.5), (1.0, 2.0), (0.3, 4.0)]


@pytest.mark.parametrize("eta_s,eta_b", ETAS)
@pytest.mark.parametrize("R", [1.0, 2.5])
def test_response_reduces_to_S2_27_S2_28(eta_s, eta_b, R):
    for l in range(2, 9):
        a = l * (l + 1)
        v1, vn = sphere_mode_response(l, eta_s, eta_b, 0.0, R)
        assert v1 == 0.0
        assert vn == pytest.approx(-R / (2 * eta_b), rel=1e-15)
        for eta_cb in (0.0, 0.1):
            v1, vn = sphere_mode_response(l, eta_s, eta_b, eta_cb, R, fixed=True)
            assert vn == 0.0
            assert v1 == pytest.approx(R / ((eta_s + eta_b) * a - 2 * eta_s), rel=1e-15)


@pytest.mark.parametrize("eta_s,eta_b", ETAS)
@pytest.mark.parametrize("eta_cb", [1e-6, 0.01, 0.1, 1.0])
@pytest.mark.parametrize("R", [1.0, 0.7])
def test_eta_cb_correction_satisfies_AXISYM_9(eta_s, eta_b, eta_cb, R):
    """Both projections of AXISYM.md §9 (per unit c_l) with M_l = eta_cb (a-2) vn / R^2."""
    for l in range(2, 9):
        a = l * (l + 1)
        v1, vn = sphere_mode_response(l, eta_s, eta_b, eta_cb, R)
        M = eta_cb * (a - 2) * vn / R**2
        tang = ((eta_s / eta_b + 1) * a - 2 * eta_s / eta_b) * v1 - 2 * vn - (R / eta_b + 2 * M / eta_b)
        norm = a * v1 - 2 * vn - (R / eta_b + (a + 2) * M / (2 * eta_b))
        scale = R / eta_b
        assert abs(tang) < 1e-13 * scale
        assert abs(norm) < 1e-13 * scale
        assert v1 == pytest.approx(-M / (2 * eta_s), rel=1e-13)


def test_eta_cb_effect_size():
    # AXISYM §9 / MODEL §3: eta_cb = 0.01-0.1 changes v^n by roughly 1-95 % for l <= 4
    base = sphere_mode_response(2, 1.0, 1.0, 0.0)[1]
    small = sphere_mode_response(2, 1.0, 1.0, 1e-6)[1]
    assert abs(small / base - 1) < 3e-5  # eps = 4e-6 x (a/4 + 2) = 1.4e-5
    big = sphere_mode_response(4, 1.0, 1.0, 0.1)[1]
    assert 0.4 < 1 - big / base < 0.95


def test_response_l0_l1():
    assert sphere_mode_response(0, 1.0, 1.0) == (0.0, 0.0)
    assert sphere_mode_response(0, 1.0, 1.0, fixed=True) == (0.0, 0.0)
    with pytest.raises(ValueError, match="l=1"):
        sphere_mode_response(1, 1.0, 1.0)
    with pytest.raises(ValueError, match="l=1"):
        sphere_mode_response(1, 1.0, 1.0, fixed=True)


def test_sphere_velocities():
    c = np.array([0.5, -0.2, 1.0])
    R = 1.7
    u = sample_points()
    pts = c + R * u
    modes = random_modes((2, 3, 4), seed=3)
    modes[(0, 0)] = 5.0  # no flow
    vf = fixed_sphere_velocity(pts, modes, eta_s=1.0, eta_b=2.0, radius=R, center=c)
    vd = deformable_sphere_velocity(pts, modes, eta_s=1.0, eta_b=2.0, eta_cb=0.05, radius=R, center=c)
    assert vf.shape == vd.shape == (len(u), 3)
    assert np.all(np.isfinite(vf)) and np.all(np.isfinite(vd))
    np.testing.assert_allclose(np.sum(vf * u, axis=1), 0.0, atol=1e-13)  # tangential
    ef, ed = np.zeros_like(u), np.zeros_like(u)
    for (l, m), cf in modes.items():
        if l == 0:
            continue
        Y, G = real_sph_harm(l, m, u), real_sph_harm_grad(l, m, u)
        v1, _ = sphere_mode_response(l, 1.0, 2.0, radius=R, fixed=True)
        ef += cf * v1 * G
        v1, vn = sphere_mode_response(l, 1.0, 2.0, 0.05, R)
        ed += cf * (v1 * G + vn * Y[:, None] * u)
    np.testing.assert_allclose(vf, ef, atol=1e-13)
    np.testing.assert_allclose(vd, ed, atol=1e-13)
    # eta_cb = 0: purely normal, v^n = -R (zeta - mean) / (2 eta_b)
    vd0 = deformable_sphere_velocity(pts, modes, eta_s=1.0, eta_b=2.0, radius=R, center=c)
    zeta = zeta_from_modes(modes, pts, center=c) - 5.0 / math.sqrt(4 * math.pi)
    np.testing.assert_allclose(vd0, (-R * zeta / 4.0)[:, None] * u, atol=1e-13)


def test_volume_and_rigid_constraints():
    """The exact flows satisfy the constraints of MODEL.md §2 (quadrature)."""
    pts, w = quadrature(14, 28)
    modes = random_modes((0, 2, 3, 4), seed=7)
    for v in (fixed_sphere_velocity(pts, modes), deformable_sphere_velocity(pts, modes, eta_cb=0.1)):
        np.testing.assert_allclose(w @ np.sum(v * pts, axis=1), 0.0, atol=1e-13)
        np.testing.assert_allclose(w @ v, 0.0, atol=1e-13)
        np.testing.assert_allclose(w @ np.cross(pts, v), 0.0, atol=1e-13)


def test_l1_modes_rejected():
    u = sample_points()
    for f in (fixed_sphere_velocity, deformable_sphere_velocity):
        with pytest.raises(ValueError, match="l=1"):
            f(u, {(2, 0): 1.0, (1, -1): 0.5})


def test_sphere_pressure():
    assert sphere_pressure({}, zeta0=1.0) == pytest.approx(2.0)
    assert sphere_pressure({(0, 0): math.sqrt(4 * math.pi), (2, 1): 3.0}, zeta0=1.0, radius=2.0) == pytest.approx(2.0)
    # equals 2 <zeta>/R by quadrature
    pts, w = quadrature()
    modes = random_modes((0, 2, 3), seed=2)
    mean = w @ zeta_from_modes(modes, pts, zeta0=0.4) / (4 * math.pi)
    assert sphere_pressure(modes, zeta0=0.4, radius=3.0) == pytest.approx(2 * mean / 3.0, rel=1e-13)


# --------------------------------------------------------------------------- norms, helpers


def test_error_norms():
    pts, w = quadrature()
    v = deformable_sphere_velocity(pts, random_modes(), eta_cb=0.1)
    assert error_norms(v, v, w) == (0.0, 0.0)
    e2, einf = error_norms(1.1 * v, v, w)
    assert e2 == pytest.approx(0.1, rel=1e-12)
    assert einf == pytest.approx(0.1, rel=1e-12)
    s = v[:, 0]
    e2, einf = error_norms(1.1 * s, s, w)
    assert (e2, einf) == (pytest.approx(0.1), pytest.approx(0.1))
    # weighting: an error on a zero-weight node does not count in E2
    ve = np.ones((3, 3))
    vv = ve.copy()
    vv[2] += 1.0
    e2, einf = error_norms(vv, ve, np.array([1.0, 1.0, 0.0]))
    assert e2 == 0.0 and einf == pytest.approx(1.0)


def test_random_modes():
    a = random_modes((2, 3), seed=5, scale=2.0)
    b = random_modes((2, 3), seed=5, scale=2.0)
    assert a == b
    assert sorted(a) == sorted((l, m) for l in (2, 3) for m in range(-l, l + 1))
    assert a != random_modes((2, 3), seed=6)
    assert all(isinstance(c, float) for c in a.values())


# --------------------------------------------------------------------------- independent 3D check


def _force_residual(vel, zeta_f, P, eta_s, eta_b, eta_cb, u, h=1e-3):
    """Embedded force balance on the unit sphere, using 0-homogeneous extensions (R = 1)."""
    eye = np.eye(3)
    def grad_vec(f, x):  # f: (N,3)->(N,k); returns (N,k,3) d f_i / d x_j (one stacked call)
        n = len(x)
        shifts = np.concatenate([x + h*eye[j] for j in range(3)] + [x - h*eye[j] for j in range(3)])
        fs = f(shifts).reshape(6, n, -1)
        return np.stack([(fs[j] - fs[3 + j])/(2*h) for j in range(3)], axis=-1)
    def nrm(x): return x/np.linalg.norm(x,axis=1)[:,None]
    def vn(x): return np.sum(vel(x)*nrm(x),axis=1)
    def lap_s(f, x):  # 3D Laplacian of a 0-homogeneous scalar at r=1 = surface Laplacian
        n = len(x)
        shifts = np.concatenate([x] + [x + h*eye[k] for k in range(3)] + [x - h*eye[k] for k in range(3)])
        fs = f(shifts).reshape(7, n)
        return sum(fs[1 + k] - 2*fs[0] + fs[4 + k] for k in range(3))/h**2
    def M(x):
        return eta_cb * (-lap_s(vn, x) - 2*vn(x))
    def T(x):
        n = nrm(x); Pm = np.eye(3)[None] - n[:,:,None]*n[:,None,:]
        G = grad_vec(vel, x)
        PGP = Pm @ G @ Pm
        U = 0.5*(PGP + PGP.transpose(0,2,1))
        tr = np.trace(U, axis1=1, axis2=2)[:,None,None]
        Mx = M(x)[:,None,None]
        Tt = 2*eta_s*(U - 0.5*tr*Pm) + eta_b*tr*Pm + zeta_f(x)[:,None,None]*Pm + Mx*Pm
        gM = grad_vec(lambda y: M(y)[:,None], x)[:,0,:]     # surface gradient (0-homog.)
        gM = gM - np.sum(gM*n,axis=1)[:,None]*n
        return (Tt + n[:,:,None]*gM[:,None,:]).reshape(-1,9)
    DT = grad_vec(T, u).reshape(-1,3,3,3)  # [N,i,j,k] d T_ij / dx_k
    F = np.einsum('nijj->ni', DT) + P*u
    return F


@pytest.mark.parametrize("eta_s,eta_b,eta_cb", [(1.0, 1.0, 0.0), (1.0, 2.0, 0.1), (1.0, 0.5, 0.01), (0.7, 3.0, 1.0)])
def test_flows_satisfy_embedded_force_balance(eta_s, eta_b, eta_cb):
    """MODEL.md §2 directly (not the projected §9 equations): strain rate sym(P grad v P),
    tension 2 eta_s(U - tr U P/2) + eta_b tr U P + zeta P + M C, M = eta_cb DH/Dt with
    DH/Dt = -Delta_s v^n - 2 v^n, normal tension grad_s M; div_s(T + n (x) grad_s M) + P n = 0.
    Derivatives by finite differences of 0-homogeneous extensions (unit sphere). Deformable:
    all three components; fixed: tangential part (the normal part is the v^n = 0 reaction)."""
    u = np.vstack([random_unit(20, 11), POLES])
    modes = random_modes((2, 3, 4), seed=1)
    z0 = 1.3
    P = sphere_pressure(modes, z0)
    zeta = lambda x: zeta_from_modes(modes, x, z0)
    scale = max(abs(c) for c in modes.values())
    Fd = _force_residual(lambda x: deformable_sphere_velocity(x, modes, eta_s, eta_b, eta_cb), zeta, P,
                         eta_s, eta_b, eta_cb, u)
    Ff = _force_residual(lambda x: fixed_sphere_velocity(x, modes, eta_s, eta_b), zeta, P,
                         eta_s, eta_b, 0.0, u)
    Ff -= np.sum(Ff * u, axis=1)[:, None] * u
    assert np.abs(Fd).max() < 2e-4 * scale * max(1.0, 10 * eta_cb)
    assert np.abs(Ff).max() < 2e-4 * scale
    # the check has teeth: a wrong sign or a missing bending correction fails it
    Fw = _force_residual(lambda x: -deformable_sphere_velocity(x, modes, eta_s, eta_b, eta_cb), zeta, P,
                         eta_s, eta_b, eta_cb, u)
    assert np.abs(Fw).max() > 0.1 * scale
    if eta_cb >= 0.01:
        F0 = _force_residual(lambda x: deformable_sphere_velocity(x, modes, eta_s, eta_b, 0.0), zeta, P,
                             eta_s, eta_b, eta_cb, u)
        assert np.abs(F0).max() > 100 * np.abs(Fd).max()


@pytest.mark.parametrize("l", [20, 60, 120])
def test_high_degree_matches_scipy_and_is_finite(l):
    u = np.vstack([random_unit(40, 12), POLES, [[0, 0, 1 - 1e-14]]])
    u /= np.linalg.norm(u, axis=1)[:, None]
    th = np.arccos(np.clip(u[:, 2], -1, 1))
    ph = np.mod(np.arctan2(u[:, 1], u[:, 0]), 2 * np.pi)
    for m in (0, 1, -7, l // 2, -l, l):
        yc = sph_harm_y(l, abs(m), th, ph)
        ref = yc.real if m == 0 else math.sqrt(2) * (yc.real if m > 0 else yc.imag)
        np.testing.assert_allclose(real_sph_harm(l, m, u), ref, atol=1e-10 * math.sqrt(l))
        G = real_sph_harm_grad(l, m, u)
        assert np.all(np.isfinite(G))


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    "call,name",
    [
        (lambda: real_sph_harm(-1, 0, POLES), "l"),
        (lambda: real_sph_harm(2, 3, POLES), "m"),
        (lambda: real_sph_harm(2.5, 0, POLES), "l"),
        (lambda: real_sph_harm(2, 0, np.zeros((4, 2))), "points"),
        (lambda: real_sph_harm(2, 0, np.array([[np.nan, 0, 1.0]])), "points"),
        (lambda: real_sph_harm(2, 0, np.array([[0, 0, 0.0]])), "points"),
        (lambda: real_sph_harm_grad(2, 0, np.array([0, 0, 1.0])), "points"),
        (lambda: real_sph_harm_grad(2, 0, POLES, center=(0, 0)), "center"),
        (lambda: sphere_mode_response(2, 0.0, 1.0), "eta_s"),
        (lambda: sphere_mode_response(2, 1.0, -1.0), "eta_b"),
        (lambda: sphere_mode_response(2, 1.0, 1.0, eta_cb=-0.1), "eta_cb"),
        (lambda: sphere_mode_response(2, 1.0, 1.0, radius=0.0), "radius"),
        (lambda: sphere_mode_response(-2, 1.0, 1.0), "l"),
        (lambda: sphere_mode_response(2, float("nan"), 1.0), "eta_s"),
        (lambda: fixed_sphere_velocity(POLES, {(2, 0): 1.0}, eta_s=-1.0), "eta_s"),
        (lambda: fixed_sphere_velocity(POLES, {(2, 0): 1.0}, radius=-1.0), "radius"),
        (lambda: deformable_sphere_velocity(POLES, {(2, 5): 1.0}), "m"),
        (lambda: deformable_sphere_velocity(POLES, {(2, 0): np.inf}), "modes"),
        (lambda: deformable_sphere_velocity(POLES, [1.0]), "modes"),
        (lambda: deformable_sphere_velocity(POLES, {(2, 0): 1.0}, eta_cb=-1.0), "eta_cb"),
        (lambda: zeta_from_modes({(2, 0): 1.0}, POLES, zeta0=np.nan), "zeta0"),
        (lambda: sphere_pressure({(0, 0): 1.0}, radius=0.0), "radius"),
        (lambda: error_norms(np.ones((3, 3)), np.ones((2, 3)), np.ones(3)), "v_exact"),
        (lambda: error_norms(np.ones((3, 2)), np.ones((3, 2)), np.ones(3)), "v"),
        (lambda: error_norms(np.ones((3, 3)), np.ones((3, 3)), np.ones(2)), "weights"),
        (lambda: error_norms(np.ones((3, 3)), np.ones((3, 3)), -np.ones(3)), "weights"),
        (lambda: error_norms(np.ones((3, 3)), np.zeros((3, 3)), np.ones(3)), "v_exact"),
        (lambda: random_modes((2, -1)), "l_values"),
        (lambda: random_modes(seed=-3), "seed"),
    ],
)
def test_bad_inputs_raise_with_argument_name(call, name):
    with pytest.raises(ValueError, match=name):
        call()
