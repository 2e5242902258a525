"""The compiled kernels of the 1D step (cortex.axisym.kernels, numba) against the numpy code they
replace: the same numbers to round-off, and the same furrow trajectory with and without them."""

from __future__ import annotations

import numpy as np
import pytest

from cortex.axisym import kernels
from cortex.axisym.collocation import CollocationSystem, band_widths, _bc_entries
from cortex.axisym.model import AxisymmetricModel, volume_and_area
from cortex.axisym.shape import GL_NODES, GL_WEIGHTS, sphere
from cortex.axisym.splines import ODD, ParitySpline
from cortex.axisym.update import _MOVED_EQUATOR, _MOVED_POLE, invert_arc_length
from cortex.simulation import run
from conftest import furrowed_meridian

pytestmark = pytest.mark.skipif(not kernels.available(), reason="numba not installed (the numpy path is tested "
                                                                 "everywhere else)")


@pytest.fixture(scope="module")
def furrowed():
    """A furrowed, non-uniformly labelled meridian (R_f ~ 0.55), a furrow tension and a refined mesh."""
    shape, zeta = furrowed_meridian()
    model = AxisymmetricModel({"mesh": {"n_intervals": shape.n_intervals}}, shape=shape, zeta=zeta)
    mesh = np.sort(np.concatenate([shape.s, shape.s[:-1] + 0.37 * np.diff(shape.s)]))
    return model, shape, model.zeta_spline(shape, model.initial_zeta), mesh


def _relative(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b))


def _systems(furrowed, monkeypatch):
    model, shape, zeta, mesh = furrowed
    fast = CollocationSystem(shape, zeta, model.visc, mesh)
    with monkeypatch.context() as m:
        m.setitem(kernels._STATE, "kernel", None)
        m.setitem(kernels._STATE, "checked", True)
        slow = CollocationSystem(shape, zeta, model.visc, mesh)
    return fast, slow


def test_coefficients_and_geometry_equal_the_numpy_path(furrowed, monkeypatch):
    fast, slow = _systems(furrowed, monkeypatch)
    for name in ("a_nodes", "a_mid", "b_nodes", "b_mid", "d_nodes", "d_mid", "flux_nodes", "flux_mid", "zeta_nodes"):
        assert _relative(getattr(fast, name), getattr(slow, name)) <= 2e-15, name
    for a, b in zip(fast._lobatto, slow._lobatto):
        for x, y in zip(a[:4], b[:4]):
            assert _relative(x, y) <= 2e-15
    for field in ("x", "z", "jac", "cos_psi", "sin_psi", "c1", "c2", "c"):
        assert _relative(getattr(fast._geometry, field), getattr(slow._geometry, field)) <= 2e-15, field
    # dH: a third derivative, summed in another order (Horner against the power table)
    assert _relative(fast._geometry.dH, slow._geometry.dH) <= 1e-13
    assert np.array_equal(fast._geometry.pole, slow._geometry.pole) and fast._geometry.pole[0]
    # the exact pole parities the BVP needs: x = 0 and the pole limits of the rows
    assert fast._geometry.x[0] == 0.0 and fast.a_nodes[0, 0, 0] == 0.0 and fast.flux_nodes[0] == 0.0


def test_band_matrix_sources_and_residuals_equal_the_numpy_path(furrowed, monkeypatch):
    fast, slow = _systems(furrowed, monkeypatch)
    kl, ku = band_widths(fast.k, 3)
    band = kernels.band_matrix(slow.a_nodes, slow.a_mid, slow.h, kl, ku, 3, *_bc_entries(slow.n, slow.k, *slow.bc))
    reference = slow._band_matrix(slow.a_nodes, slow.a_mid)
    assert np.array_equal(band != 0, reference != 0)
    assert _relative(band, reference) <= 1e-15
    sources = np.stack([slow.b_nodes, slow.d_nodes], axis=-1), np.stack([slow.b_mid, slow.d_mid], axis=-1)
    rhs = kernels.interval_sources(slow.a_mid, *sources, slow.h, 3)
    h = slow.h[:, None, None]
    bi, bj = sources[0][:-1], sources[0][1:]
    const = h / 6.0 * (bi + bj + 4.0 * sources[1] - 0.5 * h * (slow.a_mid @ (bj - bi)))
    assert np.array_equal(rhs[:3], np.zeros((3, 2))) and np.array_equal(rhs[-3:], np.zeros((3, 2)))
    assert _relative(rhs[3:-3], const.reshape(-1, 2)) <= 1e-15
    # the solves: the same solution to the conditioning of the collocation matrix (~1e9) x eps
    y_fast, f_fast = fast.solve()
    with monkeypatch.context() as m:
        m.setitem(kernels._STATE, "kernel", None)
        m.setitem(kernels._STATE, "checked", True)
        y_slow, f_slow = slow.solve()
        rms_slow = slow.rms_residuals(y_slow, f_slow, 1e-2)
        eq_slow = slow.equation_residual(y_slow, f_slow)
    assert _relative(y_fast, y_slow) <= 1e-11
    # the residual estimate of the same (y, f): differences of O(1) terms relative to ~1e-5
    rms_fast = fast.rms_residuals(y_slow, f_slow, 1e-2)
    np.testing.assert_allclose(rms_fast, rms_slow, rtol=1e-6, atol=0)
    eq_fast = fast.equation_residual(y_slow, f_slow)
    assert eq_fast == pytest.approx(eq_slow, rel=1e-6) and eq_fast < 1e-8


def test_arc_lengths_and_newton_inversion_equal_the_numpy_path(furrowed, monkeypatch):
    _, shape, _, _ = furrowed
    rng = np.random.default_rng(5)
    noise = 1.0 + 1e-3 * rng.standard_normal((shape.s.size, 4))
    moved = np.stack([shape.x, shape.x, shape.z, shape.z], axis=-1) * noise
    moved[0, :2] = 0.0
    moved[-1, 2:] = 0.0
    curves = ParitySpline(moved, shape.half_length, _MOVED_POLE, _MOVED_EQUATOR)
    arcs = kernels.moved_arc_lengths(curves, GL_NODES, GL_WEIGHTS)
    h = shape.half_length / shape.n_intervals
    tangent = curves.at_fractions(GL_NODES, 1)[1]
    speed = np.hypot(tangent[:, :, :2], tangent[:, :, 2:])
    reference = np.concatenate([np.zeros((1, 2)), np.cumsum(h * np.einsum("ikc,k->ic", speed, GL_WEIGHTS), axis=0)])
    assert _relative(arcs, reference) <= 1e-15
    targets = np.stack([np.linspace(0.0, arcs[-1, c], shape.s.size) for c in range(2)], axis=1)
    fast = invert_arc_length(arcs, shape.s, targets)
    with monkeypatch.context() as m:
        m.setitem(kernels._STATE, "kernel", None)
        m.setitem(kernels._STATE, "checked", True)
        slow = invert_arc_length(arcs, shape.s, targets)
    np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-14 * shape.half_length)
    assert fast[0, 0] == 0.0 and fast[-1, 1] == shape.half_length
    # the root: S(l) = target with S = l / ratio + the odd/odd spline of the deviation
    for c in range(2):
        ratio = shape.s[-1] / arcs[-1, c]
        dev = arcs[:, c] - shape.s / ratio
        dev[0] = dev[-1] = 0.0
        residual = fast[:, c] / ratio + ParitySpline(dev, shape.s[-1], ODD, ODD)(fast[:, c]) - targets[:, c]
        assert np.max(np.abs(residual)) < 1e-13


def test_spline_values_equal_the_numpy_path(furrowed, monkeypatch):
    _, shape, zeta, _ = furrowed
    rng = np.random.default_rng(2)
    s = np.concatenate([[0.0, 1e-3 * shape.half_length, shape.half_length],
                        rng.uniform(0.0, shape.half_length, 200)])
    columns = rng.integers(0, 2, s.size)
    fast = shape._xz_spline.values_at(s, columns), zeta.values_at(s)
    monkeypatch.setitem(kernels._STATE, "kernel", None)
    monkeypatch.setitem(kernels._STATE, "checked", True)
    slow = shape._xz_spline.values_at(s, columns), zeta.values_at(s)
    for a, b in zip(fast, slow):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-15 * np.max(np.abs(b)))
    assert fast[0][0] == 0.0 or columns[0] == 1  # x(0) = 0 exactly (odd part)
    reference = shape._xz_spline.evaluate(s, 0)[0]  # the general evaluation
    np.testing.assert_allclose(fast[0], reference[np.arange(s.size), columns], rtol=0, atol=1e-14)


def test_volume_and_area_equal_the_numpy_path(furrowed, monkeypatch):
    _, shape, _, _ = furrowed
    fast = volume_and_area(shape)
    on_sphere = volume_and_area(sphere(1.0, 40))
    monkeypatch.setitem(kernels._STATE, "kernel", None)
    monkeypatch.setitem(kernels._STATE, "checked", True)
    np.testing.assert_allclose(fast, volume_and_area(shape), rtol=1e-14)
    np.testing.assert_allclose(on_sphere, (4.0 * np.pi / 3.0, 4.0 * np.pi), rtol=1e-10)  # the Gauss rule's error


def _trajectory():
    cfg = {"scene": "furrow", "model": "axisymmetric", "active": {"zeta_hat": 9.0}, "mesh": {"n_intervals": 100},
           "time": {"integrator": "explicit-euler", "dt": 1e-3, "t_end": 0.15, "save_every": 50}}
    from cortex.config import resolve

    return run(resolve(cfg))


def test_the_furrow_trajectory_is_the_same_without_the_kernels(monkeypatch):
    fast = _trajectory()
    monkeypatch.setitem(kernels._STATE, "kernel", None)
    monkeypatch.setitem(kernels._STATE, "checked", True)
    slow = _trajectory()
    assert fast.attrs["n_steps"] == slow.attrs["n_steps"] == 151
    np.testing.assert_array_equal(fast.bvp_nodes.values, slow.bvp_nodes.values)  # the same meshes
    assert _relative(fast.furrow_radius.values, slow.furrow_radius.values) <= 1e-12
    for name in ("x", "z", "zeta", "v_n"):
        assert _relative(fast[name].values[-1], slow[name].values[-1]) <= 1e-10, name


def test_cortex_numba_0_switches_the_kernels_off(monkeypatch):
    monkeypatch.setenv("CORTEX_NUMBA", "0")
    monkeypatch.setitem(kernels._STATE, "checked", False)
    monkeypatch.setitem(kernels._STATE, "kernel", None)
    assert not kernels.available()
    assert kernels.rms_residuals(None, None, np.ones(1), None, None, None, None, 1.0, 1, None) is None
