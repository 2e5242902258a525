"""3D solver beyond the exact sphere: frame independence, non-spherical shapes, friction,
the assembled coefficients against a plain tensor-calculus reference, and bad input."""

from __future__ import annotations

import numpy as np
import pytest

import cortex
from cortex import exact
from cortex.fit import Geometry
from cortex.forces import curvature_rate_coefficients, force_coefficients
from conftest import mesh, mixture
import reference_forces as ref


def _zeta(m, seed=1):
    return exact.zeta_from_modes(mixture(seed), m.points, zeta0=1.0)


@pytest.mark.parametrize("kind, n", [("ico", 642), ("irregular", 600)])
@pytest.mark.parametrize("fixed", [True, False])
def test_reference_neighbour_independence(kind, n, fixed):
    """Seed S3: every choice of reference neighbour gives the same velocities (to round-off)."""
    m = mesh(kind, n)
    zeta = _zeta(m)
    flows = [
        cortex.solve_flow(m, zeta, eta_cb=0.01, fixed_shape=fixed, reference_neighbour=r)
        for r in range(int(m.valence.max()))
    ]
    base = flows[0].velocity
    for f in flows[1:]:
        assert np.abs(f.velocity - base).max() <= 1e-10
        assert f.pressure == pytest.approx(flows[0].pressure, abs=1e-10)


@pytest.mark.parametrize("fixed", [False, True])
def test_ellipsoid_converges_at_second_order(fixed):
    """No exact solution: successive differences at the shared (nested) nodes shrink ~4× per level.

    Measured (deformable, axes 1 : 0.9 : 1.15): max differences 5.2e-2, 2.0e-2, 5.5e-3 from
    162→642→2562→10242, i.e. ratios 2.6 (pre-asymptotic) and 3.6 (order 1.84).
    """
    sizes = (642, 2562, 10242)
    meshes = [mesh("ellipsoid", n) for n in sizes]
    coarse_points = mesh("ellipsoid", 162).points
    # ζ as a smooth function of position (the nested icosphere nodes keep their positions).
    flows = [
        cortex.solve_flow(m, 1.0 + 0.6 * m.points[:, 0] * m.points[:, 2] + 0.4 * m.points[:, 1] ** 2, fixed_shape=fixed)
        for m in meshes
    ]
    for m in meshes[1:]:
        np.testing.assert_array_equal(m.points[:162], coarse_points)
    diffs = [np.abs(b.velocity[:162] - a.velocity[:162]).max() for a, b in zip(flows, flows[1:])]
    ratios = [diffs[i] / diffs[i + 1] for i in range(len(diffs) - 1)]
    assert min(ratios) >= 3.0, (diffs, ratios)
    assert np.abs(flows[-1].velocity).max() > 50 * diffs[-1]  # a real flow, resolved


def test_fixed_shape_rigid_rotations_detected():
    """Tangential rigid motions: 3 on a sphere, 1 on a body of revolution, 0 on a triaxial ellipsoid."""
    from cortex.assembly import killing_rotations

    assert len(killing_rotations(Geometry(mesh("ico", 642)))) == 3
    spheroid = killing_rotations(Geometry(cortex.mesh.ellipsoid(642, axes=(1.0, 1.0, 1.3))))
    assert len(spheroid) == 1
    assert abs(abs(spheroid[0][2]) - 1.0) < 1e-6
    assert len(killing_rotations(Geometry(mesh("ellipsoid", 642)))) == 0
    # coarse irregular meshes: all three rotations found (their strain is discretisation error)
    assert len(killing_rotations(Geometry(cortex.mesh.irregular_sphere(100)))) == 3


def test_fixed_shape_on_coarse_irregular_sphere():
    m = cortex.mesh.irregular_sphere(100)
    flow = cortex.solve_flow(m, _zeta(m), fixed_shape=True)
    v_exact = exact.fixed_sphere_velocity(m.points, mixture(1))
    assert exact.error_norms(flow.velocity, v_exact, m.node_areas)[0] < 0.3


@pytest.mark.parametrize("fixed", [True, False])
@pytest.mark.parametrize("gamma", [0.5, 5.0])
def test_friction_against_exact_sphere(fixed, gamma):
    """Drag −γv on the sphere, rigid constraints dropped: exact per-mode response, l = 1 included.

    Measured E2 at 2562 nodes: 3.0e-3 / 3.8e-3 (fixed), 4.6e-3 / 7.0e-3 (deformable) for γ = 0.5 / 5.
    """
    modes = {(1, 0): 0.5, (2, 1): 1.0, (3, -2): 0.7, (4, 0): 0.4}
    errors = []
    for n in (642, 2562):
        m = mesh("ico", n)
        zeta = exact.zeta_from_modes(modes, m.points, zeta0=1.0)
        flow = cortex.solve_flow(m, zeta, friction=gamma, fixed_shape=fixed)
        assert not any(k.startswith(("force", "torque", "rotation")) for k in flow.multipliers)
        velocity = exact.fixed_sphere_velocity if fixed else exact.deformable_sphere_velocity
        errors.append(exact.error_norms(flow.velocity, velocity(m.points, modes, friction=gamma), m.node_areas)[0])
    assert errors[1] <= 1e-2 and errors[0] / errors[1] >= 3.0, errors


def test_friction_with_external_flow():
    """Uniform ζ in a rigidly rotating outer fluid: the cell co-rotates (to discretisation error)."""
    omega = np.array([0.0, 0.0, 0.3])
    errors = []
    for n in (642, 2562):
        m = mesh("ico", n)
        u_ext = np.cross(omega, m.points)
        flow = cortex.solve_flow(m, np.ones(m.n_nodes), friction=5.0, external_flow=u_ext)
        assert "force_x" not in flow.multipliers and "pressure" in flow.multipliers
        errors.append(np.abs(flow.velocity - u_ext).max() / np.abs(u_ext).max())
    assert errors[0] <= 1e-2 and errors[1] <= errors[0] / 3, errors  # discretisation error, 2nd order


@pytest.mark.parametrize("kind, n", [("ico", 162), ("irregular", 300), ("ellipsoid", 162)])
def test_force_coefficients_match_tensor_reference(kind, n):
    """The analytic coefficients equal a probe of the plain tensor-calculus force balance."""
    geo = Geometry(mesh(kind, n))
    eta_s, eta_b = 1.3, 0.7
    coeffs = force_coefficients(geo, eta_s, eta_b)
    cg = ref.ChartGeometry.from_geometry(geo)
    rng = np.random.default_rng(0)
    vt, vn, mm, zz = (rng.normal(size=s) for s in [(n, 1, 6, 3), (n, 1, 6), (n, 1, 6), (n, 1, 6)])
    vt = vt if n == geo.n_nodes else None
    expected = ref.tension_divergence(cg, vt, vn, mm, zz, eta_s, eta_b)[:, 0]
    got = (
        np.einsum("nikl,nkl->ni", coeffs.vt, vt[:, 0])
        + np.einsum("nik,nk->ni", coeffs.vn, vn[:, 0])
        + np.einsum("nik,nk->ni", coeffs.moment, mm[:, 0])
        + np.einsum("nik,nk->ni", coeffs.zeta, zz[:, 0])
    )
    np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-10 * np.abs(expected).max())
    qt, qn = curvature_rate_coefficients(geo)
    rate = np.einsum("ni,ni->n", qt, vt[:, 0, 0]) + np.einsum("nk,nk->n", qn, vn[:, 0])
    np.testing.assert_allclose(rate, ref.mean_curvature_rate(cg, vt, vn)[:, 0], rtol=1e-10, atol=1e-10)


def test_bending_rate_on_growing_sphere():
    """DH/Dt of a uniformly growing sphere (v^n = 1) is −2/R² (MODEL.md §2 check)."""
    geo = Geometry(mesh("ico", 2562))
    _, qn = curvature_rate_coefficients(geo)
    rate = np.einsum("nk,nk->n", qn, geo.derivatives(np.ones(geo.n_nodes)))
    np.testing.assert_allclose(rate, -2.0, rtol=2e-2)


# ---- bad input -----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def small():
    return mesh("ico", 42)


@pytest.mark.parametrize(
    "kwargs, word",
    [
        (dict(eta_s=-1.0), "eta_s"),
        (dict(eta_b=0.0), "eta_b"),
        (dict(eta_cb=-1e-3), "eta_cb"),
        (dict(eta_s=float("nan")), "eta_s"),
        (dict(friction=-1.0), "friction"),
        (dict(method="newton"), "method"),
        (dict(reference_neighbour=1.5), "reference_neighbour"),
        (dict(friction=1.0, external_flow=np.zeros((3, 3))), "external_flow"),
        (dict(external_flow=np.zeros((42, 3))), "friction"),
    ],
)
def test_bad_arguments(small, kwargs, word):
    with pytest.raises(ValueError, match=word):
        cortex.solve_flow(small, np.ones(42), **kwargs)


def test_bad_flags_and_geometry(small):
    with pytest.raises(ValueError, match="fixed_shape"):
        cortex.solve_flow(small, np.ones(42), fixed_shape="no")
    with pytest.raises(ValueError, match="geometry"):
        cortex.solve_flow(small, np.ones(42), geometry="abc")
    with pytest.raises(ValueError, match="zeta.*complex"):
        cortex.solve_flow(small, np.ones(42) + 0j)


def test_folded_mesh_refused():
    m = mesh("ico", 642)
    rng = np.random.default_rng(0)
    folded = cortex.Mesh(m.points + 0.3 * m.mean_edge_length * rng.normal(size=m.points.shape), m.faces)
    with pytest.raises(ValueError, match="folded at faces"):
        cortex.solve_flow(folded, np.ones(642))


def test_bad_zeta(small):
    with pytest.raises(ValueError, match="zeta"):
        cortex.solve_flow(small, np.ones(41))
    bad = np.ones(42)
    bad[7] = np.nan
    with pytest.raises(ValueError, match=r"zeta.*\[7\]"):
        cortex.solve_flow(small, bad)
    with pytest.raises(ValueError, match="mesh"):
        cortex.solve_flow(np.zeros((42, 3)), np.ones(42))


def test_quartic_two_ring_fit_is_fourth_order():
    """The fit degree and stencil are options: a quartic 2-ring fit converges at ~4th order.

    Measured E2 (fixed / deformable): 1.2e-3 / 5.1e-4 at 642, 8.5e-5 / 3.3e-5 at 2562 nodes.
    """
    modes = mixture(1)
    errors = {}
    for n in (642, 2562):
        m = mesh("ico", n)
        geo = Geometry(m, degree=4, rings=2)
        zeta = exact.zeta_from_modes(modes, m.points, zeta0=1.0)
        for fixed in (True, False):
            flow = cortex.solve_flow(m, zeta, fixed_shape=fixed, geometry=geo)
            v_exact = (exact.fixed_sphere_velocity if fixed else exact.deformable_sphere_velocity)(m.points, modes)
            errors[n, fixed] = exact.error_norms(flow.velocity, v_exact, m.node_areas)[0]
    for fixed in (True, False):
        assert errors[642, fixed] / errors[2562, fixed] >= 2**3.5, errors
    assert errors[2562, True] <= 2e-4 and errors[2562, False] <= 1e-4


def test_quartic_fit_reference_neighbour_independence():
    m = mesh("irregular", 600)
    zeta = _zeta(m)
    a = cortex.solve_flow(m, zeta, geometry=Geometry(m, reference_neighbour=0, degree=4, rings=2))
    b = cortex.solve_flow(m, zeta, geometry=Geometry(m, reference_neighbour=3, degree=4, rings=2))
    assert np.abs(a.velocity - b.velocity).max() <= 1e-10


@pytest.mark.parametrize("kwargs, word", [(dict(degree=5), "degree"), (dict(rings=3), "rings"), (dict(degree=4), "rings")])
def test_bad_fit_options(kwargs, word):
    with pytest.raises(ValueError, match=word):
        Geometry(mesh("ico", 42), **kwargs)


def test_geometry_of_another_mesh_is_refused(small):
    with pytest.raises(ValueError, match="geometry"):
        cortex.solve_flow(small, np.ones(42), geometry=Geometry(mesh("ico", 42).__class__(small.points, small.faces)))


@pytest.mark.parametrize("method", ["collocation", "least-squares"])
def test_exact_rigid_null_modes_on_coarse_symmetric_mesh(method):
    """On the 42-node icosphere the rotations are exact null modes of K (singular block, Schur
    complement cond ~1e17): refinement on the bordered system still meets the constraints."""
    m = mesh("ico", 42)
    flow = cortex.solve_flow(m, _zeta(m), method=method)
    assert flow.residual <= 1e-12
    a, v = m.node_areas, flow.velocity
    assert np.abs(np.cross(m.points - m.centroid, v).T @ a).max() <= 1e-12
    assert np.abs(v.T @ a).max() <= 1e-12
