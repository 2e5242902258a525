"""Axisymmetric solver against the exact sphere solutions (MODEL.md section 3, AXISYM.md section 9)."""

import numpy as np
import pytest

from cortex.axisym import shape_from_samples, solve_flow, sphere
from cortex.exact import real_sph_harm, real_sph_harm_grad, sphere_mode_response

ZETA0 = 0.5
MODES = {2: 0.3, 4: -0.2}  # zeta_l0, coefficients of the orthonormal Y_l0


def meridian_points(shape):
    """Knots of the half meridian as 3D points in the phi = 0 plane, and e_s there."""
    geom = shape.geometry(shape.s)
    points = np.stack([shape.x, np.zeros_like(shape.x), shape.z], axis=-1)
    e_s = np.stack([geom.cos_psi, np.zeros_like(shape.x), geom.sin_psi], axis=-1)
    return points, e_s


def zeta_on(shape, modes=MODES):
    points, _ = meridian_points(shape)
    return ZETA0 + sum(c * real_sph_harm(l, 0, points) for l, c in modes.items())


def exact_flow(shape, eta_s, eta_b, eta_cb, fixed, modes=MODES):
    """(v^s, v^n) at the knots; v = v1 R grad_s Y + vn Y n, projected on e_s (outward n)."""
    points, e_s = meridian_points(shape)
    v_s = np.zeros(shape.s.size)
    v_n = np.zeros(shape.s.size)
    for l, c in modes.items():
        v1, vn = sphere_mode_response(l, eta_s, eta_b, eta_cb=eta_cb, radius=1.0, fixed=fixed)
        v_s += c * v1 * np.sum(real_sph_harm_grad(l, 0, points) * e_s, axis=-1)
        v_n += c * vn * real_sph_harm(l, 0, points)
    return v_s, v_n


def rel_max(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.fixture(scope="module")
def unit_sphere():
    return sphere(1.0, 200)


@pytest.mark.parametrize("method", ["linear", "solve_bvp"])
@pytest.mark.parametrize("eta_b", [0.5, 1.0, 2.0])
@pytest.mark.parametrize("l", [2, 4, None])
def test_deformable_sphere_matches_exact(unit_sphere, l, eta_b, method):
    modes = MODES if l is None else {l: MODES[l]}
    zeta = zeta_on(unit_sphere, modes)
    # eta_cb -> 0 (S2.27); at l = 4 the default eta_cb = 1e-6 still changes v^n by 2e-4
    sol = solve_flow(unit_sphere, zeta, eta_s=1.0, eta_b=eta_b, eta_cb=1e-8, method=method)  # S4 tolerances
    _, vn_limit = exact_flow(unit_sphere, 1.0, eta_b, 0.0, False, modes)
    assert rel_max(sol.v_n, vn_limit) <= 1e-4
    # the eta_cb-corrected solution, at tight tolerance: agreement far below the eta_cb effect
    tight = solve_flow(unit_sphere, zeta, eta_b=eta_b, eta_cb=1e-6, rtol=1e-6, atol=1e-8, method=method)
    vs_ex, vn_ex = exact_flow(unit_sphere, 1.0, eta_b, 1e-6, False, modes)
    assert rel_max(tight.v_n, vn_ex) <= 1e-7
    assert np.max(np.abs(tight.v_s - vs_ex)) <= 1e-9
    assert sol.pressure == pytest.approx(2.0 * ZETA0, rel=1e-8)  # P = 2 zeta_bar / R
    assert abs(sol.volume_rate[-1]) <= 1e-6


@pytest.mark.parametrize("method", ["linear", "solve_bvp"])
@pytest.mark.parametrize("eta_b", [0.5, 1.0, 2.0])
@pytest.mark.parametrize("l", [2, 4, None])
def test_fixed_sphere_matches_exact(unit_sphere, l, eta_b, method):
    modes = MODES if l is None else {l: MODES[l]}
    zeta = zeta_on(unit_sphere, modes)
    sol = solve_flow(unit_sphere, zeta, eta_b=eta_b, fixed=True, method=method)
    vs_ex, _ = exact_flow(unit_sphere, 1.0, eta_b, 0.0, True, modes)
    assert rel_max(sol.v_s, vs_ex) <= 1e-4
    tight = solve_flow(unit_sphere, zeta, eta_b=eta_b, fixed=True, rtol=1e-6, atol=1e-8, method=method)
    assert rel_max(tight.v_s, vs_ex) <= 1e-7
    assert np.all(sol.v_n == 0) and np.isnan(sol.pressure)


@pytest.mark.parametrize("eta_cb", [1e-2, 1e-1])
@pytest.mark.parametrize("l", [2, 4])
def test_bending_viscosity_correction(unit_sphere, l, eta_cb):
    """eta_cb changes v^n by 1-95 %: v^n, v^s and DH/Dt follow AXISYM.md section 9."""
    modes = {l: MODES[l]}
    sol = solve_flow(unit_sphere, zeta_on(unit_sphere, modes), eta_b=2.0, eta_cb=eta_cb, rtol=1e-6, atol=1e-8)
    vs_ex, vn_ex = exact_flow(unit_sphere, 1.0, 2.0, eta_cb, False, modes)
    _, vn_0 = exact_flow(unit_sphere, 1.0, 2.0, 0.0, False, modes)
    assert rel_max(vn_ex, vn_0) > 1e-2  # the effect is large ...
    assert rel_max(sol.v_n, vn_ex) <= 1e-6  # ... and reproduced
    assert rel_max(sol.v_s, vs_ex) <= 1e-6
    a = l * (l + 1)
    assert rel_max(sol.dH_dt, (a - 2) * vn_ex) <= 1e-6


def test_sphere_from_samples_same_answer(unit_sphere):
    theta = np.linspace(0.0, np.pi, 301)  # full meridian, pole to pole
    shape = shape_from_samples(np.sin(theta), -np.cos(theta), n_intervals=200)
    assert shape.half_length == pytest.approx(np.pi / 2, rel=1e-10)
    sol = solve_flow(shape, zeta_on(shape), eta_cb=1e-8)
    _, vn = exact_flow(shape, 1.0, 1.0, 0.0, False)
    assert rel_max(sol.v_n, vn) <= 1e-4


def test_sphere_geometry_and_exact_pole_parities(unit_sphere):
    s = np.concatenate([[0.0, 1e-12, 1e-6], np.linspace(0.01, np.pi / 2, 50)])
    g = unit_sphere.geometry(s)
    np.testing.assert_allclose(g.c1, 1.0, atol=1e-9)
    np.testing.assert_allclose(g.c2, 1.0, atol=1e-9)
    np.testing.assert_allclose(g.dH, 0.0, atol=1e-6)
    (x, _, _, _), (_, zp, _, _) = unit_sphere.derivatives(np.array([0.0]))
    assert x[0] == 0.0 and zp[0] == 0.0  # exactly, to the last bit
    assert unit_sphere.volume == pytest.approx(4 * np.pi / 3, rel=1e-12)
    assert unit_sphere.area == pytest.approx(4 * np.pi, rel=1e-12)
    assert unit_sphere.pole_distance == 2.0 and unit_sphere.furrow_radius == 1.0


def test_spheroid_curvatures():
    """Oblate/prolate spheroid x = a sin t, z = -c cos t: principal curvatures in closed form."""
    a, c = 1.2, 0.8
    t = np.linspace(0, np.pi / 2, 2001)
    shape = shape_from_samples(a * np.sin(t), -c * np.cos(t), n_intervals=200)
    g = shape.geometry(shape.s[1:])
    tt = np.arctan2(g.x / a, -g.z / c)
    denom = np.sqrt(a**2 * np.cos(tt) ** 2 + c**2 * np.sin(tt) ** 2)
    np.testing.assert_allclose(g.c1, a * c / denom**3, rtol=1e-6)
    np.testing.assert_allclose(g.c2, c / (a * denom), rtol=1e-6)
    assert shape.volume == pytest.approx(4 * np.pi * a * a * c / 3, rel=1e-9)


def test_nonuniform_zeta_on_deformed_shape_conserves_volume():
    t = np.linspace(0, np.pi / 2, 401)
    shape = shape_from_samples(1.1 * np.sin(t), -0.85 * np.cos(t))
    sol = solve_flow(shape, lambda s: 1 + 2 * np.exp(-10 * (s - shape.half_length) ** 2))
    assert abs(sol.volume_rate[-1]) <= 1e-6
    assert sol.v_s[0] == 0.0 or abs(sol.v_s[0]) <= 1e-6
    assert np.all(np.isfinite(sol.v_n))


@pytest.mark.parametrize("kwargs, name", [
    (dict(eta_s=-1.0), "eta_s"),
    (dict(eta_b=0.0), "eta_b"),
    (dict(eta_cb=0.0), "eta_cb"),
    (dict(eta_b=float("nan")), "eta_b"),
    (dict(rtol=0.0), "rtol"),
    (dict(method="newton"), "method"),
])
def test_bad_solver_input_is_refused(unit_sphere, kwargs, name):
    with pytest.raises(ValueError, match=name):
        solve_flow(unit_sphere, 1.0, **kwargs)


def test_bad_zeta_and_shapes_are_refused(unit_sphere):
    with pytest.raises(ValueError, match="zeta"):
        solve_flow(unit_sphere, np.full(unit_sphere.s.size, np.nan))
    with pytest.raises(ValueError, match="zeta"):
        solve_flow(unit_sphere, np.ones(7))
    t = np.linspace(0, np.pi, 201)
    with pytest.raises(ValueError, match="not up-down symmetric"):
        shape_from_samples(np.sin(t) * (1 + 0.1 * t), -np.cos(t))
    with pytest.raises(ValueError, match="x"):
        shape_from_samples(np.sin(t[:101]) + 0.1, -np.cos(t[:101]))
    with pytest.raises(ValueError, match="radius"):
        sphere(-1.0)
    with pytest.raises(ValueError, match="n_intervals"):
        sphere(1.0, 3)
