"""The fast paths of the hot loop (issue 10) against the plain formulas they replace."""

import numpy as np
import pytest

from cortex import solve
from cortex.assembly import _stencil_maps, assemble, velocity_bases, velocity_block
from cortex.fit import Geometry, _fit_in_frame, _fitted_slope, chart_normals, fit_surface, local_frames
from cortex.fit import reference_directions, select_stencils
from cortex.forces import force_coefficients
from cortex.mesh import icosphere, irregular_sphere


def _bumpy(n=642):
    m = icosphere(n)
    p = m.points
    return m.moved(p * (1 + 0.1 * p[:, [2]] ** 2 + 0.05 * p[:, [0]] * p[:, [1]]))


@pytest.mark.parametrize("degree, rings", [(2, 1), (4, 2)])
def test_first_pass_slope_is_the_full_fits_slope(degree, rings):
    mesh = irregular_sphere(300, seed=2)
    stencil, mask = select_stencils(mesh, rings)
    dist = np.linalg.norm(mesh.points[stencil] - mesh.points[:, None, :], axis=2)
    scale = np.where(mask, dist, 0.0).max(axis=1)
    frame = local_frames(mesh.vertex_normals, reference_directions(mesh, 0))
    full = _fit_in_frame(mesh.points, stencil, mask, frame, scale, degree, check=True).shape
    slope = _fitted_slope(mesh.points, stencil, mask, frame, scale, degree)
    assert np.abs(slope[:, 1:3] - full[:, 1:3]).max() <= 1e-12 * np.abs(full[:, 1:3]).max()
    assert np.abs(chart_normals(frame, slope) - chart_normals(frame, full)).max() < 1e-13


def test_velocity_block_of_the_deformable_shell_is_the_projected_product():
    """The shortcut Σ_l cw P = cw − (cw·ν)ν equals the plain contraction with P_s = I − ν⊗ν."""
    geo = Geometry(_bumpy(162))
    coeffs = force_coefficients(geo, 1.0, 1.5)
    basis = velocity_bases(geo, False)
    maps = _stencil_maps(geo, basis)
    block = velocity_block(geo, coeffs, basis, maps, False)
    w, s = geo.fit.weights, geo.fit.stencil
    proj = geo.tangent_projectors[s]  # (N, S, 3, 3)
    ref = np.einsum("nikl,nka,nald->naid", coeffs.vt, w, proj)
    ref += np.einsum("nik,nka,nad->naid", coeffs.vn, w, geo.normal[s])
    assert np.abs(block - ref).max() <= 1e-12 * np.abs(ref).max()


def test_ordering_follows_the_reach_of_a_two_ring_fit():
    """A quartic 2-ring fit couples nodes two rings apart: its matrix is dissected on the 2-ring
    graph (measured 1.2M against 2.0M non-zeros of L+U at 642 nodes with the 1-ring ordering)."""
    mesh = icosphere(642)
    geo = Geometry(mesh, degree=4, rings=2)
    system = assemble(geo, 1.0 + mesh.points[:, 2] ** 2, 1.0, 1.0, 1e-6, False)
    assert system.stencil_rings == 2 and solve.matrix_reach("collocation", 2) == 2
    fills = {}
    for reach in (1, 2):
        perm = solve.dof_permutation(solve.node_order(mesh, reach), 3, True)
        fills[reach] = solve.Factorisation(system.matrix, perm).fill
    assert fills[2] < 0.75 * fills[1]
    solve_system = solve.solve_system(system)
    assert solve_system[2]["lu_fill"] == fills[2]


def test_orderings_are_permutations_and_reach_four_suits_the_normal_equations_of_a_two_ring_fit():
    """Least squares with a 2-ring fit: KᵀWK couples nodes four rings apart (measured at 642
    nodes: 2.9M non-zeros of L+U with the reach-4 ordering, 3.7M with the reach-2 one)."""
    mesh = icosphere(642)
    for reach in (1, 2, 4):
        assert sorted(solve.node_order(mesh, reach).tolist()) == list(range(642))
    assert solve.matrix_reach("least-squares", 2) == 4
    system = assemble(Geometry(mesh, degree=4, rings=2), 1.0 + mesh.points[:, 2] ** 2, 1.0, 1.0, 1e-6, False)
    k = system.matrix
    normal = (k.T.multiply(system.row_weights) @ k).tocsc()
    fills = {reach: solve.Factorisation(normal, solve.dof_permutation(solve.node_order(mesh, reach), 3, True)).fill
             for reach in (2, 4)}
    assert fills[4] < 0.85 * fills[2]


def test_centroid_from_node_areas_is_the_face_weighted_centroid():
    m = _bumpy(642).moved(_bumpy(642).points + np.array([0.1, -0.2, 0.3]))
    p = m.points[m.faces].mean(axis=1)
    assert np.abs(m.centroid - m.face_areas @ p / m.area).max() < 1e-14


def test_fit_surface_without_realignment_is_checked():
    """realign=False returns the checked fit of the vertex-normal frame (condition numbers)."""
    fit = fit_surface(icosphere(162), realign=False)
    assert fit.condition is not None and np.all(fit.condition >= 1.0)
