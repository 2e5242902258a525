"""The 1D step's fast paths against the general code they replace (issue 10, item 5): the same
numbers to round-off, and the parities exact where the BVP needs them."""

from __future__ import annotations

import numpy as np
import pytest

from cortex.axisym.collocation import _LOBATTO_OFFSET, CollocationSystem, HermiteSolution
from cortex.axisym.model import AxisymmetricModel
from cortex.axisym.ode import VN
from cortex.axisym.shape import GL_NODES, GL_WEIGHTS
from cortex.axisym.splines import EVEN, ODD, ParitySpline, joined
from cortex.axisym.update import invert_arc_length
from conftest import furrowed_meridian


@pytest.fixture(scope="module")
def furrowed():
    """A furrowed, non-uniformly labelled meridian (R_f ~ 0.55) and a furrow tension on it."""
    return furrowed_meridian()


def test_at_fractions_equals_evaluate(furrowed):
    shape, zeta = furrowed
    h = shape.half_length / shape.n_intervals
    splines = [shape._xz_spline, ParitySpline(zeta, shape.half_length, EVEN, EVEN),
               ParitySpline(np.sin(shape.s / shape.half_length * np.pi), shape.half_length, ODD, ODD)]
    for spl in splines:
        for fractions, count in ((GL_NODES, shape.n_intervals), ((0.0,), shape.n_intervals + 1), ((0.0, 0.25, 0.9), 5)):
            points = (np.arange(count)[:, None] * h + h * np.asarray(fractions)[None, :]).ravel()
            fast = spl.at_fractions(fractions, 3, count=count)
            slow = spl.evaluate(points, 3)
            fast = fast.reshape(slow.shape)
            for nu in range(4):
                # round-off of the nu-th derivative of a piece: eps |f| / h^nu (a knot is t = 0 of one
                # piece in at_fractions, possibly t = 1 - eps of the previous one in evaluate)
                tol = 1e-13 * np.max(np.abs(slow[0])) / h ** nu + 1e-12 * np.max(np.abs(slow[nu]))
                assert np.max(np.abs(fast[nu] - slow[nu])) <= tol, (nu, fractions)
    # exact parities at the pole: x and z' (odd derivatives of even parts, even of odd parts) vanish
    knots = shape._xz_spline.at_fractions((0.0,), 3, count=shape.n_intervals + 1)
    assert knots[0, 0, 0, 0] == 0.0 and knots[1, 0, 0, 1] == 0.0 and knots[2, 0, 0, 0] == 0.0
    assert knots[3, 0, 0, 1] == 0.0
    with pytest.raises(ValueError, match="fractions in"):
        shape._xz_spline.at_fractions((1.0,), 0)


def test_gauss_volume_and_area_against_the_sphere():
    model = AxisymmetricModel({"mesh": {"n_intervals": 40}})
    shape = model.initial_shape
    # the quadrature of the fast path reproduces the sphere's 4 pi / 3 and 4 pi
    assert shape.volume == pytest.approx(4.0 * np.pi / 3.0, rel=1e-10)
    assert shape.area == pytest.approx(4.0 * np.pi, rel=1e-10)
    assert shape.quadrature_weights().sum() == pytest.approx(shape.half_length, rel=1e-14)
    assert GL_WEIGHTS.sum() == pytest.approx(1.0, rel=1e-15)


def test_columns_and_joined_evaluation_equal_the_separate_ones(furrowed):
    shape, zeta = furrowed
    rng = np.random.default_rng(3)
    values = rng.normal(size=(shape.n_intervals + 1, 3))
    values[0] = values[-1] = 0.0
    spl = ParitySpline(values, shape.half_length, ODD, ODD)
    points = rng.uniform(0.0, shape.half_length, size=(30, 3))
    points[0] = 0.0
    points[1] = 0.3 * shape.half_length / shape.n_intervals  # in the pole zone
    cols = spl.evaluate(points, 2, columns=np.broadcast_to(np.arange(3), points.shape))
    for c in range(3):
        ref = spl.evaluate(points[:, c], 2)[..., c]
        assert np.max(np.abs(cols[..., c] - ref)) <= 1e-12 * (1.0 + np.max(np.abs(ref)))
    z = ParitySpline(zeta, shape.half_length, EVEN, EVEN)
    s = np.concatenate([[0.0], rng.uniform(0.0, shape.half_length, 50)])
    both = joined(shape._xz_spline, z).evaluate(s, 3)
    np.testing.assert_allclose(both[..., :2], shape._xz_spline.evaluate(s, 3), rtol=0, atol=1e-12)
    np.testing.assert_allclose(both[..., 2], z.evaluate(s, 3), rtol=0, atol=1e-9)
    geom, zeta_at = shape.geometry(s, also=z)
    assert np.array_equal(zeta_at, both[0, :, 2])
    np.testing.assert_allclose(geom.c1, shape.geometry(s).c1, rtol=1e-13, atol=1e-12)
    with pytest.raises(ValueError, match="share their knots"):
        joined(z, ParitySpline(zeta[:-1], shape.half_length, EVEN, EVEN))


def test_joint_arc_length_inversion_equals_one_by_one(furrowed):
    shape, _ = furrowed
    label = shape.s
    arcs = np.stack([label + 0.01 * np.sin(2 * np.pi * label / label[-1]),
                     label * 1.02 + 0.005 * np.sin(4 * np.pi * label / label[-1])], axis=1)
    targets = np.stack([np.linspace(0, arcs[-1, c], label.size) for c in range(2)], axis=1)
    together = invert_arc_length(arcs, label, targets)
    for c in range(2):
        alone = invert_arc_length(arcs[:, c], label, targets[:, c])
        np.testing.assert_allclose(together[:, c], alone, rtol=0, atol=1e-14 * label[-1])
        # the root: S(l) = target, S = l / ratio + spline of the deviation
        ratio = label[-1] / arcs[-1, c]
        dev = arcs[:, c] - label / ratio
        dev[0] = dev[-1] = 0.0
        residual = alone / ratio + ParitySpline(dev, label[-1], ODD, ODD)(alone) - targets[:, c]
        assert np.max(np.abs(residual)) < 1e-13


def test_rms_residuals_and_two_column_solve_equal_the_general_code(furrowed):
    shape, zeta = furrowed
    model = AxisymmetricModel({"mesh": {"n_intervals": shape.n_intervals}}, shape=shape, zeta=zeta)
    mesh = np.sort(np.concatenate([shape.s, shape.s[:-1] + 0.37 * np.diff(shape.s)]))
    system = CollocationSystem(shape, model.zeta_spline(shape, model.initial_zeta), model.visc, mesh)
    y, f = system.solve()
    y2, f2 = system.solve_factored(system.factor())
    np.testing.assert_allclose(y, y2, rtol=0, atol=1e-12 * np.max(np.abs(y)))
    np.testing.assert_allclose(f, f2, rtol=0, atol=1e-12 * np.max(np.abs(f)))
    # the residual estimate through the general Hermite interpolant at the Lobatto points
    scale = 1e-2
    rows = system.k + 1
    sol = HermiteSolution(system.mesh, y[:rows], f[:rows])
    middle = system.mesh[:-1] + 0.5 * system.h
    r2 = 0.0
    for (a, b, d, flux, _), pts in zip(system._lobatto, (middle - _LOBATTO_OFFSET * system.h,
                                                          middle + _LOBATTO_OFFSET * system.h)):
        yy = sol(pts)
        fy = np.einsum("mij,jm->im", a, yy[:system.k]) + b.T + d.T * y[-1, 0]
        fy = np.concatenate([fy, (flux * yy[VN])[None]])  # V' = 2 pi J x v^n
        r = (sol(pts, 1) - fy) / (scale + np.abs(fy))
        r2 = r2 + np.sum(r * r, axis=0)
    expected = np.sqrt(0.5 * 49.0 / 90.0 * r2)
    np.testing.assert_allclose(system.rms_residuals(y, f, scale), expected, rtol=1e-9, atol=1e-11)  # r: differences of O(1) terms
