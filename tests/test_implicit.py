"""The shape linearisation of the normal force (cortex.implicit) against independent checks."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from cortex import implicit
from cortex.fit import Geometry
from cortex.flow import internal_force, solve_flow
from cortex.forces import force_coefficients
from cortex.mesh import ellipsoid, icosphere

ETA_S, ETA_B = 1.0, 1.5


def _area_error(mesh, a, b):
    w = mesh.node_areas
    return float(np.sqrt(np.sum(w * (a - b) ** 2) / np.sum(w * b**2)))


def test_sphere_at_rest_is_the_laplace_pressure_operator():
    """Uniform ζ, v = 0 on the unit sphere: n·δF = ζ(Δ_s + C:C) w = ζ(2 − l(l+1)) w for w = Y_lm.

    Measured relative L2 errors (l = 2, 3): 8.9e-3, 1.6e-2 at 642 nodes; 3.0e-3, 4.8e-3 at 2562."""
    errors = []
    for n_nodes in (642, 2562):
        m = icosphere(n_nodes)
        geo = Geometry(m)
        zeta = np.full(m.n_nodes, 3.0)
        c = implicit.normal_force_coefficients(geo, np.zeros((m.n_nodes, 3)), zeta, None, ETA_S, ETA_B)
        x, y, z = (m.points / np.linalg.norm(m.points, axis=1, keepdims=True)).T
        errors.append([_area_error(m, implicit.normal_force_change(geo, c, w), 3.0 * (2 - l * (l + 1)) * w)
                       for w, l in ((3 * z**2 - 1, 2), (x * y * z, 3))])
    errors = np.array(errors)
    assert np.all(errors[1] < 6e-3)
    assert np.all(errors[0] / errors[1] > 2.5)


@functools.lru_cache(maxsize=None)
def _fd_case(n_nodes, flowing=True, eps=1e-6):
    """Operator vs the finite difference of the assembled tension force, ellipsoid, smooth w."""
    m = ellipsoid(n_nodes, axes=(1.0, 0.9, 1.15))
    x = m.points
    zeta = 1.0 + 0.5 * x[:, 2] ** 2 + 0.3 * x[:, 0] * x[:, 1]
    geo = Geometry(m)
    v = solve_flow(m, zeta, ETA_S, ETA_B, 0.0, geometry=geo).velocity if flowing else np.zeros_like(x)
    moment = np.zeros(m.n_nodes)
    f0 = internal_force(geo, force_coefficients(geo, ETA_S, ETA_B), v, moment, zeta)
    w = 0.3 * x[:, 0] * x[:, 2] + 0.2 * x[:, 1] + 0.1
    geo1 = Geometry(m.moved(x + eps * w[:, None] * geo.normal))
    f1 = internal_force(geo1, force_coefficients(geo1, ETA_S, ETA_B), v, moment, zeta)
    fd = np.einsum("ni,ni->n", f1 - f0, geo.normal) / eps
    c = implicit.normal_force_coefficients(geo, v, zeta, None, ETA_S, ETA_B, tangential_force=f0)
    op = implicit.normal_force_change(geo, c, w)
    # the sparse operator applied to the Cartesian velocity w n gives n (n·δF)
    sparse = (implicit.shape_operator(geo, c) @ (w[:, None] * geo.normal).ravel()).reshape(-1, 3)
    assert np.allclose(sparse, op[:, None] * geo.normal, rtol=0, atol=1e-10 * np.abs(op).max())
    stiff_only = c.copy()
    stiff_only[:, 0] = 0.0
    return (_area_error(m, op, fd), _area_error(m, implicit.normal_force_change(geo, stiff_only, w), fd))


@pytest.mark.parametrize("flowing", [False, True])
def test_operator_is_the_finite_difference_of_the_force(flowing):
    """Measured (ellipsoid 1 : 0.9 : 1.15): relative L2 difference 0.094, 0.025, 0.0063 at rest and
    0.25, 0.082, 0.022 with the flow, at 162, 642, 2562 nodes — second order in h."""
    e642, stiff642 = _fd_case(642, flowing)
    e2562, _ = _fd_case(2562, flowing)
    assert e2562 < (0.01 if not flowing else 0.03)
    assert e642 / e2562 > 3.3  # h² → ratio 4
    assert stiff642 > 0.5  # the O(w) terms matter: without them the operator is wrong by O(1)


def test_volume_gradient_and_the_volume_row():
    m = ellipsoid(642, axes=(1.0, 0.9, 1.15))
    grad = implicit.volume_gradient(m.points, m.faces)
    d = np.random.default_rng(0).standard_normal(m.points.shape)
    eps = 1e-6
    fd = (implicit.polyhedron_volume(m.points + eps * d, m.faces)
          - implicit.polyhedron_volume(m.points - eps * d, m.faces)) / (2 * eps)
    assert np.sum(grad * d) == pytest.approx(fd, rel=1e-7)
    assert implicit.polyhedron_volume(m.points, m.faces) == pytest.approx(m.volume, rel=1e-13)
    # a flow solved with the volume row keeps the volume of the move (to O(step³)); the plain
    # ∮v^n dS = 0 does not (O(step²) from the area change along the move, plus the O(h²) weights)
    geo = Geometry(m)
    zeta = 1.0 + 0.5 * m.points[:, 2] ** 2
    from cortex.assembly import assemble
    from cortex.flow import solve_assembled

    plain_vn = solve_assembled(geo, assemble(geo, zeta, ETA_S, ETA_B, 0.0, False), zeta).normal_velocity
    errors = []
    for step in (0.08, 0.04):
        system = assemble(geo, zeta, ETA_S, ETA_B, 0.0, False)
        mid = m.points + 0.5 * step * plain_vn[:, None] * geo.normal
        implicit.set_volume_constraint(system, geo.normal, mid, m.faces, m.volume, m.volume, step)
        vn = solve_assembled(geo, system, zeta).normal_velocity
        drift = [abs(implicit.polyhedron_volume(m.points + step * v[:, None] * geo.normal, m.faces) / m.volume - 1)
                 for v in (vn, plain_vn)]
        errors.append(drift)
    errors = np.array(errors)
    assert np.all(errors[:, 0] < errors[:, 1] / 10)
    assert errors[0, 0] / errors[1, 0] > 6
