"""The compiled force coefficients (cortex.force_kernels, numba) against the numpy code they replace."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from cortex import compiled, config, forces
from cortex.dynamics import SurfaceModel
from cortex.fit import Geometry
from cortex.mesh import Mesh, icosphere

pytestmark = pytest.mark.skipif(not compiled.enabled(), reason="numba not installed or CORTEX_NUMBA=0")


def _jittered(n_nodes, amount, seed):
    mesh = icosphere(n_nodes)
    rng = np.random.default_rng(seed)
    pts = mesh.points + amount * mesh.mean_edge_length * rng.normal(size=mesh.points.shape)
    return Mesh(pts / np.linalg.norm(pts, axis=1, keepdims=True) * (1 + 0.1 * pts[:, 2] ** 2)[:, None], mesh.faces)


@functools.lru_cache(maxsize=1)
def _furrowed():
    """The 642-node furrow after 40 explicit steps (a necked, non-spherical shape)."""
    model = SurfaceModel(config.resolve({"scene": "furrow", "mesh": {"n_nodes": 642}, "time": {"dt": 2e-3}}))
    state = model.initial_state()
    for _ in range(40):
        flow = model.solve(state, model.build(state))
        state = model.moved(state, flow.normal_velocity, flow.geometry.normal, 2e-3)
    return state.mesh


@pytest.mark.parametrize("mesh_of", [lambda: icosphere(642), lambda: _jittered(642, 0.15, 3), _furrowed],
                         ids=["icosphere", "jittered", "furrowed"])
@pytest.mark.parametrize("eta_b", [1.0, 3.7])
def test_compiled_force_coefficients_equal_the_numpy_ones(mesh_of, eta_b):
    geo = Geometry(mesh_of())
    fast = forces.force_coefficients(geo, 1.3, eta_b)
    slow = forces._force_coefficients(geo, 1.3, eta_b)
    for name in ("vt", "vn", "moment", "zeta"):
        a, b = getattr(fast, name), getattr(slow, name)
        assert a.shape == b.shape
        assert np.abs(a - b).max() <= 1e-13 * np.abs(b).max(), name


def test_cortex_numba_0_takes_the_numpy_path(monkeypatch):
    from cortex import force_kernels

    assert force_kernels.force_coefficients(Geometry(icosphere(162)), 1.0, 1.0) is None  # below MIN_NODES
    geo = Geometry(icosphere(642))
    assert force_kernels.force_coefficients(geo, 1.0, 1.0) is not None
    monkeypatch.setenv("CORTEX_NUMBA", "0")
    assert force_kernels.force_coefficients(geo, 1.0, 1.0) is None
    np.testing.assert_array_equal(forces.force_coefficients(geo, 1.0, 1.0).vt, forces._force_coefficients(geo, 1.0, 1.0).vt)


@pytest.mark.parametrize("rings,degree", [(1, 2), (2, 4)])
def test_compiled_velocity_block_equals_the_numpy_one(rings, degree, monkeypatch):
    from cortex import assembly

    geo = Geometry(_furrowed(), degree=degree, rings=rings)
    coeffs = forces.force_coefficients(geo, 1.0, 2.0)
    basis = assembly.velocity_bases(geo, False)
    maps = assembly._stencil_maps(geo, basis)
    fast = assembly.velocity_block(geo, coeffs, basis, maps, False)
    monkeypatch.setenv("CORTEX_NUMBA", "0")
    slow = assembly.velocity_block(geo, coeffs, basis, maps, False)
    assert fast.shape == slow.shape == geo.fit.weights.shape[:1] + geo.fit.weights.shape[2:] + (3, 3)
    assert np.abs(fast - slow).max() <= 1e-13 * np.abs(slow).max()
