"""The compiled kernels of the local surface fits (cortex.fit_kernels, numba) against the numpy
code of cortex.fit they replace: the same frames, weights, shapes, condition numbers and fit
degrees to round-off on regular, irregular, jittered and furrowed meshes, quadratic and quartic
(with fallbacks); the same errors; CORTEX_NUMBA=0 switches them off."""

from __future__ import annotations

import numpy as np
import pytest

from cortex import fit, fit_kernels
from cortex.fit import Geometry, fit_surface, fit_weights
from cortex.mesh import icosphere, irregular_sphere

pytestmark = pytest.mark.skipif(not fit_kernels.available(), reason="numba not installed (the numpy path is tested "
                                                                    "everywhere else)")


@pytest.fixture(autouse=True)
def every_size(monkeypatch):
    """The kernels on the small stencil sets and meshes here too (below MIN_NODES the fits take
    the numpy path: test_small_meshes_take_the_numpy_path)."""
    monkeypatch.setattr(fit_kernels, "MIN_NODES", 0)


def test_small_meshes_take_the_numpy_path(monkeypatch):
    monkeypatch.setattr(fit_kernels, "MIN_NODES", 600)
    small, large = icosphere(162), icosphere(642)
    for mesh, compiled in ((small, False), (large, True)):
        stencil, mask = fit.select_stencils(mesh)
        out = fit_kernels.fit_surface(mesh.points, stencil, mask, mesh.vertex_normals, fit.reference_directions(mesh, 0),
                                      2, True)
        assert (out is not None) == compiled
        assert (fit_kernels.chart_geometry(np.zeros((mesh.n_nodes, 3, 3)), np.zeros((mesh.n_nodes, 6))) is not None) \
            == compiled


def _numpy(monkeypatch, f):
    """f() on the numpy path."""
    with monkeypatch.context() as m:
        m.setitem(fit_kernels._STATE, "kernel", None)
        m.setitem(fit_kernels._STATE, "checked", True)
        return f()


def _relative(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _jittered(n, seed=3, amount=0.15):
    """An icosphere whose nodes are moved along the surface by ~amount × the edge length (0.15:
    smallest angle 7.7°, quadratic conditions up to 1.7e2; 0.2 folds faces)."""
    m = icosphere(n)
    rng = np.random.default_rng(seed)
    step = rng.normal(size=m.points.shape) * amount * m.mean_edge_length
    p = m.points + step - np.einsum("ni,ni->n", step, m.points)[:, None] * m.points
    return m.moved(p / np.linalg.norm(p, axis=1, keepdims=True))


def _furrowed(n, depth=0.55, width=0.3):
    """An icosphere pinched at its equator: radius 1 − depth·exp(−(z/width)²) about the z axis
    (the stretched stencils of a furrow)."""
    m = icosphere(n)
    x, y, z = m.points.T
    f = 1.0 - depth * np.exp(-((z / width) ** 2))
    return m.moved(np.c_[x * f, y * f, z])


MESHES = {"ico642": lambda: icosphere(642), "ico2562": lambda: icosphere(2562),
          "irregular300": lambda: irregular_sphere(300, seed=2), "jittered642": lambda: _jittered(642),
          "furrow642": lambda: _furrowed(642), "furrow2562": lambda: _furrowed(2562)}
EPS = np.finfo(float).eps


def _bound(condition):
    """Round-off bound of the differences: the sums in another order and another factorisation
    of normal matrices with (equilibrated) condition up to max(condition).  Measured relative
    differences / (eps max(condition)): frames 0.01-0.8, weights 0.02-1.3, shapes 0.03-4.6 (a
    few eps where the condition is ~3), conditions 0.02-3.6; e.g. the jittered 642-node mesh
    (0.25, folded; quadratic, condition 3.9e3): frames 2.3e-14, weights 1.6e-13, conditions 5.5e-13; the
    quartic 642-node furrow (7.8e5): 3.3e-13, 4.1e-12, 2.8e-11."""
    return 1e-14 + 10.0 * EPS * float(np.max(condition))


def _assert_same_fit(fast, slow):
    bound = _bound(slow.condition)
    assert np.array_equal(fast.stencil, slow.stencil) and np.array_equal(fast.mask, slow.mask)
    assert np.array_equal(fast.degrees, slow.degrees) and fast.degrees.dtype == slow.degrees.dtype
    assert (fast.rings, fast.degree) == (slow.rings, slow.degree)
    for name in ("frame", "weights", "shape"):
        assert _relative(getattr(fast, name), getattr(slow, name)) <= bound, name
    assert np.max(np.abs(fast.condition / slow.condition - 1.0)) <= bound


# every mesh quadratic (1-ring) and quartic (2-ring), but the 2562-node furrow's quartic (the
# 642-node one covers it, at a fifth of the numpy path's time)
CASES = [(name, 2, 1) for name in MESHES] + [(name, 4, 2) for name in MESHES if name != "furrow2562"]


@pytest.mark.parametrize("name, degree, rings", CASES)
def test_fit_surface_equals_the_numpy_path(name, degree, rings, monkeypatch):
    mesh = MESHES[name]()
    fast = fit_surface(mesh, degree=degree, rings=rings)
    slow = _numpy(monkeypatch, lambda: fit_surface(mesh, degree=degree, rings=rings))
    _assert_same_fit(fast, slow)
    assert (fast.rings, fast.degree) == (rings, degree)
    # the derivative weights are exact on the fitted polynomials: ∂ of the coordinates = the tangents
    geo = Geometry(mesh, degree=degree, rings=rings)
    np.testing.assert_allclose(geo.derivatives(mesh.points)[:, 1:3], geo.tangents, atol=1e-11)


def test_no_realign_and_reference_neighbour(monkeypatch):
    mesh = _jittered(642, seed=5)
    for kwargs in (dict(realign=False), dict(reference_neighbour=3)):
        fast = fit_surface(mesh, **kwargs)
        slow = _numpy(monkeypatch, lambda: fit_surface(mesh, **kwargs))
        _assert_same_fit(fast, slow)


@pytest.mark.parametrize("name", ["ico642", "furrow642"])
def test_quartic_fallback_equals_the_numpy_path(name, monkeypatch):
    """A threshold among the quartic conditions (ico642: 2.0e2-5.4e2) makes a part of the nodes
    fall back to the quadratic, in both passes: the same nodes and weights on both paths."""
    mesh = MESHES[name]()
    monkeypatch.setattr(fit, "FALLBACK_CONDITION", 400.0)
    fast = fit_surface(mesh, degree=4, rings=2)
    slow = _numpy(monkeypatch, lambda: fit_surface(mesh, degree=4, rings=2))
    assert 0 < slow.fallbacks < mesh.n_nodes
    _assert_same_fit(fast, slow)
    assert fast.condition.max() <= 400.0


def _stencils():
    """Padded (local, mask, scale) of three 18-node stencils: healthy, on three lines ξ = −1, 0, 1
    (cubic and quartic singular) and on four (quartic singular), as tests/test_fit.py."""
    rng = np.random.default_rng(0)
    ang = np.linspace(0.0, 2 * np.pi, 7)[:-1]
    healthy = np.concatenate([r * np.c_[np.cos(ang + a), np.sin(ang + a)]
                              for r, a in ((1.0, 0.0), (2.0, 0.3), (1.7, 0.6))]) + 0.05 * rng.normal(size=(18, 2))
    lines = [np.array([[x, y] for x in xs for y in np.linspace(-1.5, 1.5, 18 // len(xs) + 1)[: 18 // len(xs)]])
             for xs in ([-1.0, 0.0, 1.0], [-1.0, 0.0, 1.0, 2.0])]
    return _padded([healthy] + lines)


def _padded(stencils):
    width = 1 + max(len(s) for s in stencils)
    local = np.zeros((len(stencils), width, 2))
    mask = np.zeros((len(stencils), width), dtype=bool)
    for i, s in enumerate(stencils):
        local[i, 1 : len(s) + 1] = s
        mask[i, : len(s) + 1] = True
    return local, mask, np.abs(local).max(axis=(1, 2))


@pytest.mark.parametrize("fallback_degree", [2, 3])
@pytest.mark.parametrize("degree", [2, 3, 4])
def test_fit_weights_equals_the_numpy_path(degree, fallback_degree, monkeypatch):
    monkeypatch.setattr(fit, "FALLBACK_DEGREE", fallback_degree)
    local, mask, scale = _stencils()
    fast = fit_weights(local, mask, scale, degree=degree)
    slow = _numpy(monkeypatch, lambda: fit_weights(local, mask, scale, degree=degree))
    assert np.array_equal(fast[2], slow[2])
    assert fast[2].tolist() == {2: [2, 2, 2], 3: [3, 2, 3], 4: [4, 2, fallback_degree]}[degree]
    assert _relative(fast[0], slow[0]) <= 1e-12
    assert np.max(np.abs(fast[1] / slow[1] - 1.0)) <= 1e-11
    # without the check (degree 2): no condition numbers, the same weights
    if degree == 2:
        quick = fit_weights(local, mask, scale, degree=2, check=False)
        assert quick[1] is None and np.array_equal(quick[0], fast[0])


def test_condition_near_the_fallback_threshold_equals_numpy(monkeypatch):
    """A healthy stencil moved towards three lines ξ = −1, 0, 1 (where the cubic and the quartic
    are singular): quartic conditions from 4.6e2 to 8.6e9, across FALLBACK_CONDITION, the number
    the fallback decides on; the kernel's to round-off (eps × condition) of numpy's (measured
    |relative difference| / (eps condition): 0.02-0.5, e.g. 8e-11 at 1.9e6)."""
    local, mask, _ = _stencils()
    t = np.geomspace(1.0, 1e-4, 12)
    moved = local[1][None] + t[:, None, None] * (local[0] - local[1])[None]
    mask12 = np.repeat(mask[:1], 12, axis=0)
    scale12 = np.abs(moved).max(axis=(1, 2))
    kernel = fit_kernels._module()
    for degree in (3, 4):
        _, _, alpha = fit._normal_matrices(moved, mask12, scale12, degree)
        reference, _ = fit._equilibrated_condition(alpha)
        m = alpha.shape[1]
        conditions = np.array([kernel._condition(a.copy(), m, np.empty((m, m)), np.empty(m), np.empty(m),
                                                 np.empty(m))[0] for a in alpha])
        relative = np.abs(conditions / reference - 1.0)
        assert np.all(relative <= 10.0 * EPS * reference)
        # the first pass's shortcut: "certainly below the threshold" only where it is, and
        # decided wherever the condition is not within a factor ~10 of the threshold
        for threshold in (1e4, fit.FALLBACK_CONDITION):
            sure = np.array([kernel._surely_conditioned(a, m, threshold, np.empty((m, m)), np.empty(2 * m),
                                                        np.empty((m, m)), np.empty(m)) for a in alpha])
            assert np.all(reference[sure] < threshold) and np.all(sure[reference < threshold / 10])
    assert reference[0] < 1e3 and reference[-1] > 1e9
    fast = fit_weights(moved, mask12, scale12, degree=4)
    slow = _numpy(monkeypatch, lambda: fit_weights(moved, mask12, scale12, degree=4))
    assert np.array_equal(fast[2], slow[2]) and 0 < np.count_nonzero(fast[2] == 2) < 12
    assert np.all(np.abs(fast[1] / slow[1] - 1.0) <= 10.0 * EPS * slow[1])
    assert _relative(fast[0], slow[0]) <= _bound(slow[1])


def test_eigen_extremes_against_lapack():
    """The kernel's extreme eigenvalues of unit-diagonal symmetric matrices (5, 9, 14: the fits'
    sizes) against numpy's eigvalsh, by Laguerre's iteration and by the QL fallback: random
    positive definite ones, repeated eigenvalues (the identity, a block-diagonal one: split
    tridiagonal forms), a singular one, and extreme eigenvalues clustered to 1e-9 (no split:
    Laguerre's slow case)."""
    kernel = fit_kernels._module()
    rng = np.random.default_rng(7)
    cases = []
    for m in (5, 9, 14):
        for _ in range(20):
            b = rng.normal(size=(m + 3, m)) * rng.uniform(0.1, 3.0, size=m)
            cases.append(b.T @ b)
        cases.append(np.eye(m))
        cases.append(np.kron(np.eye(m // 2 + 1), [[1.0, 0.5], [0.5, 1.0]])[:m, :m])
        v = rng.normal(size=(m, m - 1))
        cases.append(v @ v.T)  # rank m − 1
        q, _ = np.linalg.qr(rng.normal(size=(m, m)))
        cases.append((q * np.r_[0.2, 0.2 + 1e-9, np.linspace(0.5, 2.0, m - 4), 3.0 - 1e-9, 3.0]) @ q.T)
    for a in cases:
        d = np.sqrt(np.diag(a))
        a = a / np.outer(d, d)
        m = a.shape[0]
        eig = np.linalg.eigvalsh(a)
        lo, hi, ok = kernel._eigen_extremes(a.copy(), m, np.empty(m), np.empty(m), np.empty(m))
        diag, off = np.empty(m), np.empty(m)
        kernel._tridiagonal(a.copy(), m, diag, off)
        ql = kernel._ql_extremes(diag, off, m)
        for low, high, converged in ((lo, hi, ok), ql):
            assert converged
            assert abs(high - eig[-1]) <= 2 * m * EPS * eig[-1] and abs(low - eig[0]) <= 2 * m * EPS * eig[-1]


def test_singular_stencil_raises_the_numpy_error(monkeypatch):
    """Nodes on one line: the quadratic is singular there. The kernel flags the node itself
    (status SINGULAR, not a numerical failure) and the error is numpy's, the same nodes."""
    ang = np.linspace(0.0, 2 * np.pi, 7)[:-1]
    healthy = np.c_[np.cos(ang), np.sin(ang)]
    on_a_line = np.c_[np.linspace(-1, 1, 7)[np.arange(7) != 3], np.zeros(6)]
    local, mask, scale = _padded([healthy, on_a_line, healthy * 0.5, on_a_line[::-1] * 2.0])
    for degree in (2, 4):
        with pytest.raises(ValueError) as fast:
            fit_weights(local, mask, scale, degree=degree)
        with pytest.raises(ValueError) as slow:
            _numpy(monkeypatch, lambda: fit_weights(local, mask, scale, degree=degree))
        assert str(fast.value) == str(slow.value)
        assert "degree-2 fit is singular at nodes [1, 3]" in str(fast.value)
    kernel = fit_kernels._module()
    n, width = mask.shape
    status = np.full(n, -1, dtype=np.int8)
    kernel.fit_weights(local, mask, scale, 2, 2, 1e6, fit.SINGULAR, True, *fit_kernels._exponents(),
                       np.empty((n, 6, width)), np.empty(n), np.empty(n, dtype=np.int64), status)
    assert status.tolist() == [kernel.OK, kernel.SINGULAR, kernel.OK, kernel.SINGULAR]


def test_cortex_numba_0_switches_the_kernels_off(monkeypatch):
    mesh = icosphere(162)
    fast = fit_surface(mesh)
    monkeypatch.setenv("CORTEX_NUMBA", "0")
    monkeypatch.setitem(fit_kernels._STATE, "checked", False)
    monkeypatch.setitem(fit_kernels._STATE, "kernel", None)
    assert not fit_kernels.available()
    assert fit_kernels.fit_surface(mesh.points, fast.stencil, fast.mask, mesh.vertex_normals,
                                   fit.reference_directions(mesh, 0), 2, True) is None
    slow = fit_surface(mesh)  # the numpy path
    assert _relative(fast.weights, slow.weights) <= 2e-14


GEOMETRY = ("tangents", "second", "normal", "metric", "inv_metric", "curvature", "mean_curvature", "dual_tangents",
            "curvature_tensor")


@pytest.mark.parametrize("name, degree, rings", [("furrow642", 2, 1), ("jittered642", 4, 2), ("ico2562", 2, 1)])
def test_chart_geometry_equals_the_numpy_path(name, degree, rings, monkeypatch):
    """Geometry's chart quantities (metric, curvature, H, the Cartesian curvature tensor …) from
    the same fit: to a few eps (measured ≤ 6e-16 relative; H on the furrow 3e-15)."""
    mesh = MESHES[name]()
    fast = Geometry(mesh, degree=degree, rings=rings)
    tangents, second, normal, metric, inv_metric, curvature, mean, dual, tensor = fit._chart_geometry(
        fast.fit.frame, fast.fit.shape)
    slow = dict(zip(GEOMETRY, (tangents, second, normal, metric, inv_metric, curvature, mean, dual, tensor)))
    for field in GEOMETRY:
        a, b = getattr(fast, field), slow[field]
        assert a.shape == b.shape and a.dtype == b.dtype, field
        assert _relative(a, b) <= 2e-14, field
    numpy = _numpy(monkeypatch, lambda: Geometry(mesh, degree=degree, rings=rings))
    assert _relative(fast.mean_curvature, numpy.mean_curvature) <= 100 * _bound(numpy.fit.condition)


def test_folded_faces_equal_the_numpy_path(monkeypatch):
    """A node moved along the sphere past a neighbour folds two faces: the same faces and error on
    both paths."""
    mesh = icosphere(162)
    points = mesh.points.copy()
    past = points[5] + 2.0 * (points[mesh.ring_idx[mesh.ring_ptr[5]]] - points[5])
    points[5] = past / np.linalg.norm(past)
    folded = mesh.moved(points)
    errors = []
    for run in (lambda f: f(), lambda f: _numpy(monkeypatch, f)):
        with pytest.raises(ValueError, match="mesh is folded at faces") as err:
            run(lambda: fit.check_not_folded(folded))
        errors.append(str(err.value))
    assert errors[0] == errors[1]
    faces = fit_kernels.folded_faces(folded)
    reference = np.flatnonzero(np.einsum("fi,fi->f", folded.vertex_normals[folded.faces].sum(axis=1),
                                         folded.face_normals) <= 0)
    assert faces.tolist() == [21, 40] and np.array_equal(faces, reference)
    assert fit_kernels.folded_faces(mesh).size == 0


def _term_scale(geo, field):
    """The scale of the terms of a chart quantity (its round-off unit over eps)."""
    gi2 = np.abs(geo.inv_metric).max() ** 2
    e = np.abs(geo.tangents).max()
    if field in ("christoffel", "log_area_gradient"):
        return np.abs(geo.second).max() * e * gi2
    if field == "mean_curvature_gradient":
        return np.abs(geo.fit.weights[:, 1:3]).sum(axis=2).max() * np.abs(geo.mean_curvature).max() * e * gi2
    return 1.0  # tangent_projectors, tangent_basis: unit vectors


@pytest.mark.parametrize("name, degree, rings", [("furrow642", 2, 1), ("jittered642", 4, 2), ("ico2562", 2, 1)])
def test_chart_calculus_equals_the_numpy_path(name, degree, rings, monkeypatch):
    """Geometry's Γ, Γ^β_βα, ∇H, P and tangent basis (the cached properties of the force balance
    besides the chart derivatives) from the same geometry, to a few eps of the
    scale of their terms: |∂∂X| |e| |g⁻¹|² for Γ; Σ|w_γ| |H| |e| |g⁻¹|² for ∇H (the stencil's
    gradient). Measured ≤ 0.71 eps of them, P and the basis bitwise (FMA on other CPUs: 4 eps
    allowed)."""
    import copy

    fast = Geometry(MESHES[name](), degree=degree, rings=rings)
    slow = copy.copy(fast)
    names = ("christoffel", "log_area_gradient", "mean_curvature_gradient", "tangent_projectors", "tangent_basis")
    for field in names + ("_tangent_frames",):
        slow.__dict__.pop(field, None)
    _numpy(monkeypatch, lambda: [getattr(slow, field) for field in names])
    for field in names:
        a, b = getattr(fast, field), getattr(slow, field)
        assert a.shape == b.shape and np.abs(a - b).max() <= 4 * EPS * _term_scale(fast, field), field


@pytest.mark.parametrize("name", ["jittered642", "furrow642"])
def test_chart_derivatives_equal_the_numpy_path(name, monkeypatch):
    """Geometry's ∂g, ∂g⁻¹, ∂C, C^αβ and ∂C^αβ (cortex.fit_kernels.chart_derivatives) against the
    numpy properties, to 1e-13 of the size of their summands (∂g is a difference of
    O(|∂∂X||e|) terms that nearly cancel in the node's own chart)."""
    mesh = MESHES[name]()
    fast = Geometry(mesh)
    assert fast._compiled_chart is not None
    slow = Geometry(mesh)
    assert _numpy(monkeypatch, lambda: slow._compiled_chart) is None  # cached: the properties below take numpy
    terms = np.abs(slow.second).max() * np.abs(slow.tangents).max() * max(1.0, np.abs(slow.inv_metric).max()) ** 2
    for field in ("metric_derivative", "inv_metric_derivative", "curvature_derivative"):
        a, b = getattr(fast, field), getattr(slow, field)
        assert np.abs(a - b).max() <= 1e-13 * max(np.abs(b).max(), terms), field
    for a, b in zip(fast.raised_curvature, slow.raised_curvature):
        assert np.abs(a - b).max() <= 1e-13 * np.abs(b).max()


@pytest.mark.filterwarnings("ignore:invalid value encountered in divide:RuntimeWarning")  # the numpy path's
def test_degenerate_stencil_takes_the_numpy_path(monkeypatch):
    """A node whose stencil has collapsed onto it (scale 0: divisions by zero in the kernel, inf
    and NaN under numpy's error model) is a failed fit for the kernel: the numpy path decides,
    with its own error."""
    local, mask, scale = _stencils()
    local[1] = 0.0
    scale[1] = 0.0
    with pytest.raises(ValueError) as fast:
        fit_weights(local, mask, scale, degree=2)
    with pytest.raises(ValueError) as slow:
        _numpy(monkeypatch, lambda: fit_weights(local, mask, scale, degree=2))
    assert str(fast.value) == str(slow.value)
