"""Local fits and chart geometry against exact sphere and ellipsoid geometry (independent of the forces)."""

from __future__ import annotations

import numpy as np
import pytest

from cortex import exact
from cortex.fit import Geometry
from cortex.mesh import ellipsoid, icosphere, irregular_sphere

AXES = np.array([1.0, 0.7, 1.5])


def _ellipsoid_normal(x):
    g = x / AXES**2
    return g / np.linalg.norm(g, axis=-1, keepdims=True)


def _ellipsoid_mean_curvature(x, h=1e-5):
    """Sum of principal curvatures = 3D divergence of the extended unit normal (central differences)."""
    return sum(
        (_ellipsoid_normal(x + h * e)[:, i] - _ellipsoid_normal(x - h * e)[:, i]) / (2 * h)
        for i, e in enumerate(np.eye(3))
    )


@pytest.mark.parametrize("radius", [1.0, 3.0])
def test_sphere_normals_and_curvature(radius):
    errors = []
    for n in (642, 2562):
        m = icosphere(n, radius=radius)
        geo = Geometry(m)
        np.testing.assert_allclose(geo.normal, m.points / radius, atol=1e-4)
        errors.append(np.abs(geo.mean_curvature * radius - 2.0).max())
        np.testing.assert_allclose(np.einsum("nii->n", geo.curvature_tensor) * radius, geo.mean_curvature * radius)
    assert errors[1] <= 5e-3 and errors[0] / errors[1] >= 3.5, errors


def test_linear_fields_are_differentiated_exactly():
    """f = c·X is reproduced by the fit: ∂_α f = c·e_α at every node (also on irregular meshes)."""
    m = irregular_sphere(500)
    geo = Geometry(m, reference_neighbour=2)
    c = np.array([0.3, -1.2, 0.7])
    grad = geo.derivatives(m.points @ c)[:, 1:3]
    np.testing.assert_allclose(grad, geo.tangents @ c, atol=1e-12)


def test_ellipsoid_geometry_converges():
    """Normals and H on an ellipsoid (no symmetry to help): H is second order in the L2 norm."""
    l2, worst = [], []
    for n in (642, 2562, 10242):
        m = ellipsoid(n, axes=tuple(AXES))
        geo = Geometry(m)
        assert np.abs(1 - np.einsum("ni,ni->n", geo.normal, _ellipsoid_normal(m.points))).max() <= 1e-4
        err = geo.mean_curvature - _ellipsoid_mean_curvature(m.points)
        l2.append(np.sqrt(np.average(err**2, weights=m.node_areas)))
        worst.append(np.abs(err).max())
    # measured L2: 1.7e-2, 4.6e-3, 1.3e-3 (order 1.9, 1.8); max 5.1e-2, 1.8e-2, 7.5e-3 (order ~1.3)
    assert l2[0] / l2[1] >= 3.2 and l2[1] / l2[2] >= 3.2, l2
    assert worst[1] / worst[2] >= 2.0, worst


def test_quartic_fit_geometry_is_fourth_order_on_ellipsoid():
    errors = []
    for n in (642, 2562):
        m = ellipsoid(n, axes=tuple(AXES))
        err = Geometry(m, degree=4, rings=2).mean_curvature - _ellipsoid_mean_curvature(m.points)
        errors.append(np.sqrt(np.average(err**2, weights=m.node_areas)))
    assert errors[0] / errors[1] >= 8.0, errors  # measured 2.5e-3 → 2.5e-4


def test_geometry_independent_of_reference_neighbour():
    m = irregular_sphere(600)
    a, b = Geometry(m, 0), Geometry(m, 4)
    np.testing.assert_allclose(a.normal, b.normal, atol=1e-13)
    np.testing.assert_allclose(a.mean_curvature, b.mean_curvature, atol=1e-11)
    np.testing.assert_allclose(a.curvature_tensor, b.curvature_tensor, atol=1e-11)


def test_laplacian_of_harmonics():
    """Δ_s Y_lm = −l(l+1) Y_lm from the fitted Hessian and Christoffel symbols.

    Measured relative error (Y_31): L2 3.4e-3, 1.1e-3, 3.7e-4 and max 8.2e-3, 4.2e-3, 2.3e-3 at
    642, 2562, 10242 nodes: the 1-ring quadratic fit's second derivatives are only first order
    at nodes whose stencil is not centrally symmetric (the solution still converges at second
    order: those errors alternate from node to node and are smoothed by the solve).
    """
    l2, worst = [], []
    for n in (642, 2562):
        m = icosphere(n)
        geo = Geometry(m)
        y = exact.real_sph_harm(3, 1, m.points)
        d = geo.derivatives(y)
        hess = d[:, [[3, 5], [5, 4]]]
        lap = np.einsum("nab,nab->n", geo.inv_metric, hess) - np.einsum(
            "nab,ngab,ng->n", geo.inv_metric, geo.christoffel, d[:, 1:3]
        )
        err = np.abs(lap + 12 * y) / 12
        l2.append(np.sqrt(np.average(err**2, weights=m.node_areas)))
        worst.append(err.max())
    assert l2[1] <= 1.5e-3 and l2[0] / l2[1] >= 2.8, l2
    assert worst[1] <= 5e-3 and worst[0] / worst[1] >= 1.8, worst


def test_sparse_derivative_operators_match_the_fit():
    """The fit inversion as sparse (N, N) operators (seed S1.14): same derivatives as the weights."""
    m = irregular_sphere(300)
    geo = Geometry(m)
    f = np.sin(2 * m.points[:, 0]) + m.points[:, 1] * m.points[:, 2]
    d = geo.derivatives(f)
    for k, op in enumerate(geo.operators):
        assert op.shape == (m.n_nodes, m.n_nodes)
        np.testing.assert_allclose(op @ f, d[:, k], atol=1e-12)
    # each row couples a node only to its stencil (1-ring, 2-ring at valence < 5)
    assert geo.operators[1].getnnz(axis=1).max() <= geo.fit.stencil.shape[1]


# ---- fallback of the fits of degree > 2 (cortex.fit.FALLBACK_CONDITION) --------------------------
def _stencil_on_lines(xs, per=5):
    """In-plane points on the lines ξ = x (x in ``xs``), ``per`` points each, the node (0, 0) left out."""
    pts = np.array([(x, y) for x in xs for y in np.linspace(-1.0, 1.0, per) + 0.1 * x])
    return pts[np.abs(pts).sum(axis=1) > 1e-12]


def _padded(stencils):
    """(local, mask, scale) of a batch of hand-made stencils (column 0: the node at the origin)."""
    width = 1 + max(len(p) for p in stencils)
    local = np.zeros((len(stencils), width, 2))
    mask = np.zeros((len(stencils), width), dtype=bool)
    mask[:, 0] = True
    for i, p in enumerate(stencils):
        local[i, 1 : 1 + len(p)] = p
        mask[i, 1 : 1 + len(p)] = True
    scale = np.array([np.abs(p).max() for p in stencils])
    return local, mask, scale


def _healthy_stencil(seed=3):
    rng = np.random.default_rng(seed)
    ang = np.linspace(0.0, 2 * np.pi, 7)[:-1]
    rings = [r * np.c_[np.cos(ang + a), np.sin(ang + a)] for r, a in ((1.0, 0.0), (2.0, 0.3), (1.7, 0.6))]
    return np.concatenate(rings) + 0.05 * rng.normal(size=(18, 2))


@pytest.mark.parametrize("fallback_degree, expected", [(2, [4, 2, 2]), (3, [4, 2, 3])])
def test_fallback_where_the_quartic_is_singular(fallback_degree, expected, monkeypatch):
    """Points on three lines ξ = −1, 0, 1: ξ³ − ξ vanishes there (cubic and quartic singular, the
    quadratic determined); on four lines ξ = −1, 0, 1, 2 only the quartic is singular
    (ξ(ξ² − 1)(ξ − 2)).  Those nodes get the quadratic weights (with FALLBACK_DEGREE 3: the
    cubic's where that is determined), the healthy node the quartic's."""
    from cortex import fit
    from cortex.fit import FALLBACK_CONDITION, fit_weights

    monkeypatch.setattr(fit, "FALLBACK_DEGREE", fallback_degree)
    stencils = [_healthy_stencil(), _stencil_on_lines([-1.0, 0.0, 1.0]), _stencil_on_lines([-1.0, 0.0, 1.0, 2.0])]
    local, mask, scale = _padded(stencils)
    weights, condition, degrees = fit_weights(local, mask, scale, degree=4)
    assert weights.shape == (3, 6, local.shape[1]) and condition.shape == (3,)
    assert degrees.tolist() == expected
    for i, d in enumerate(expected):  # each node alone at its own degree: the same weights and condition
        w, c, _ = fit_weights(local[i : i + 1], mask[i : i + 1], scale[i : i + 1], degree=d)
        np.testing.assert_allclose(weights[i], w[0], rtol=1e-12, atol=1e-12)
        assert condition[i] == pytest.approx(c[0], rel=1e-12)
    assert np.all(condition <= FALLBACK_CONDITION)  # the condition of the fits used
    # the fallen-back quadratic is exact on a quadratic field: ∂ of f = 1 + 2ξ − η + 3ξ² − ξη + 0.5η²
    for i in (1, 2):
        xi, eta = local[i, :, 0], local[i, :, 1]
        f = 1 + 2 * xi - eta + 3 * xi**2 - xi * eta + 0.5 * eta**2
        np.testing.assert_allclose(weights[i] @ (f * mask[i]), [1, 2, -1, 6, 1, -1], atol=1e-11)
    # with only quadratic fits left, a singular stencil is an error naming the node
    on_a_line = np.c_[np.linspace(-1, 1, 9)[np.arange(9) != 4], np.zeros(8)]
    local, mask, scale = _padded([_healthy_stencil(), on_a_line])
    with pytest.raises(ValueError, match=r"degree-2 fit is singular at nodes \[1\]"):
        fit_weights(local, mask, scale, degree=4)


@pytest.mark.parametrize("mesh", [icosphere(2562), irregular_sphere(300, seed=2)], ids=["ico2562", "irregular300"])
def test_healthy_mesh_has_no_fallback_and_the_same_fit(mesh, monkeypatch):
    from cortex import fit

    geo = Geometry(mesh, degree=4, rings=2)
    assert geo.fit.fallbacks == 0 and np.all(geo.fit.degrees == 4)
    assert geo.fit.condition.max() < 1e-2 * fit.FALLBACK_CONDITION  # measured 5.8e2, 1.7e3
    monkeypatch.setattr(fit, "FALLBACK_CONDITION", np.inf)  # no fallback anywhere: the fit of before
    plain = Geometry(mesh, degree=4, rings=2)
    assert np.array_equal(plain.fit.weights, geo.fit.weights)
    assert np.array_equal(plain.fit.frame, geo.fit.frame)
    assert np.array_equal(plain.mean_curvature, geo.mean_curvature)


def test_geometry_fallback_uses_the_lower_degree_at_the_flagged_nodes(monkeypatch):
    """A threshold below the icosphere's quartic conditions (5.4e2 at 642 nodes) makes some nodes
    fall back: their weights are those of the quadratic fit on the same 2-ring stencil (both
    passes), the others' unchanged."""
    from cortex import fit

    mesh = icosphere(642)
    quartic = Geometry(mesh, degree=4, rings=2)
    quadratic = Geometry(mesh, degree=2, rings=2)
    monkeypatch.setattr(fit, "FALLBACK_CONDITION", 400.0)
    mixed = Geometry(mesh, degree=4, rings=2)
    low = quartic.fit.condition > 400.0
    assert 0 < low.sum() < mesh.n_nodes and mixed.fit.fallbacks == low.sum()
    np.testing.assert_array_equal(mixed.fit.degrees, np.where(low, 2, 4))
    np.testing.assert_array_equal(mixed.fit.weights[~low], quartic.fit.weights[~low])
    np.testing.assert_array_equal(mixed.fit.weights[low], quadratic.fit.weights[low])
    np.testing.assert_array_equal(mixed.mean_curvature[low], quadratic.mean_curvature[low])
    assert mixed.fit.condition.max() <= 400.0
