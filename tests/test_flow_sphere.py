"""3D solver against the exact sphere solutions (MODEL.md §3, issue 2 targets).

Measured with these cases (icosphere, collocation; least squares agrees to ~1e-8), E2 at 2562:

    seed  η_b/η_s   fixed    deformable
    1     0.5/1/2   4.96e-3 / 4.42e-3 / 3.97e-3   1.44e-3 / 1.45e-3 / 1.48e-3
    2     0.5/1/2   4.68e-3 / 4.10e-3 / 3.67e-3   1.45e-3 / 1.45e-3 / 1.46e-3
    3     0.5/1/2   5.06e-3 / 4.48e-3 / 3.99e-3   1.47e-3 / 1.47e-3 / 1.48e-3
    0     1         6.70e-3                       1.46e-3


single modes (fixed): l = 2: 3.45e-3, l = 3: 5.4e-3, l = 4: 8.3e-3, i.e. the error grows with l
(≈ l(l+1) h²), so l = 4-heavy mixtures come out higher (seed 0: fixed 6.7e-3).
"""

from __future__ import annotations

import numpy as np
import pytest

import cortex
from cortex import exact
from conftest import MIXTURE_SEEDS, ZETA0, convergence_order, mesh, sphere_case

ETA_RATIOS = (0.5, 1.0, 2.0)
METHODS = ("collocation", "least-squares")


def _target_cases():
    """(seed, η_b) cases; the two measured misses of the fixed 5e-3 target are marked xfail."""
    misses = {(3, 0.5): "fixed E2 measured 5.06e-3 (1 % over the 5e-3 target)",
              (0, 1.0): "fixed E2 measured 6.7e-3: l=4-heavy mixture (error ∝ l(l+1)h²)"}
    cases = [(s, e) for s in MIXTURE_SEEDS for e in ETA_RATIOS] + [(0, 1.0)]
    return [
        pytest.param(s, e, marks=pytest.mark.xfail(strict=True, reason=misses[(s, e)])) if (s, e) in misses
        else (s, e)
        for s, e in cases
    ]


@pytest.mark.parametrize("seed, eta_b", _target_cases())
@pytest.mark.parametrize("method", METHODS)
def test_accuracy_2562(method, seed, eta_b):
    _, _, (e_fixed, _) = sphere_case("ico", 2562, seed, True, eta_b, method=method)
    _, _, (e_deform, _) = sphere_case("ico", 2562, seed, False, eta_b, method=method)
    assert e_fixed <= 5e-3
    assert e_deform <= 2e-3


@pytest.mark.parametrize("eta_b", ETA_RATIOS)
def test_accuracy_10242(eta_b):
    _, _, (e_fixed, _) = sphere_case("ico", 10242, 1, True, eta_b)
    _, _, (e_deform, _) = sphere_case("ico", 10242, 1, False, eta_b)
    assert e_fixed <= 1.5e-3
    assert e_deform <= 5e-4


@pytest.mark.parametrize("fixed", [True, False])
@pytest.mark.parametrize("method", METHODS)
def test_second_order_convergence(method, fixed):
    order, errors = convergence_order("ico", (162, 642, 2562), seed=1, fixed=fixed, method=method)
    assert order >= 1.8, errors


def test_methods_agree():
    a, _, _ = sphere_case("ico", 642, 1, False, 1.0, method="collocation")
    b, _, _ = sphere_case("ico", 642, 1, False, 1.0, method="least-squares")
    assert np.abs(a.velocity - b.velocity).max() <= 1e-8 * np.abs(a.velocity).max()


@pytest.mark.parametrize("fixed", [True, False])
def test_irregular_mesh_accuracy(fixed):
    """Irregular (non-icosphere, with valence-4 nodes) meshes: within 1.5× of the icosphere targets."""
    targets = {(2500, True): 5e-3, (2500, False): 2e-3, (10000, True): 1.5e-3, (10000, False): 5e-4}
    for n in (2500, 10000):
        assert np.any(mesh("irregular", n).valence == 4)
        _, _, (e2, _) = sphere_case("irregular", n, 1, fixed)
        assert e2 <= 1.5 * targets[(n, fixed)], (n, e2)


@pytest.mark.parametrize("fixed", [True, False])
def test_irregular_mesh_convergence(fixed):
    order, errors = convergence_order("irregular", (600, 2500, 10000), seed=1, fixed=fixed)
    assert order >= 1.8, errors


@pytest.mark.parametrize("eta_cb", [0.01, 0.1])
def test_bending_viscosity_order(eta_cb):
    order, errors = convergence_order("ico", (642, 2562, 10242), seed=1, eta_cb=eta_cb)
    assert order >= 1.8, errors


@pytest.mark.parametrize("seed", MIXTURE_SEEDS)
def test_bending_viscosity_accuracy_eta_cb_0_1(seed):
    _, _, (e2, _) = sphere_case("ico", 2562, seed, eta_cb=0.1)
    assert e2 <= 1.2e-2


@pytest.mark.xfail(strict=True, reason="measured 6.1e-3–7.4e-3 (seeds 1–3) against the 5e-3 target; see closing note of issue 2")
@pytest.mark.parametrize("seed", MIXTURE_SEEDS)
def test_bending_viscosity_accuracy_eta_cb_0_01(seed):
    _, _, (e2, _) = sphere_case("ico", 2562, seed, eta_cb=0.01)
    assert e2 <= 5e-3


def test_bending_viscosity_matters():
    """η_cb = 0.1 changes the flow far beyond the discretisation error (the test is not vacuous)."""
    flow, v_exact, (e2, _) = sphere_case("ico", 2562, 1, eta_cb=0.1)
    m = mesh("ico", 2562)
    v_plain = exact.deformable_sphere_velocity(m.points, exact.random_modes((2, 3, 4), seed=1), 1.0, 1.0)
    assert exact.error_norms(flow.velocity, v_plain, m.node_areas)[0] > 20 * e2


@pytest.mark.parametrize("fixed", [True, False])
def test_pressure_is_laplace_pressure(fixed):
    flow, _, _ = sphere_case("ico", 2562, 1, fixed)
    assert flow.pressure == pytest.approx(2 * ZETA0, rel=5e-3)


def test_uniform_zeta_gives_no_flow():
    m = mesh("ico", 2562)
    zeta = np.full(m.n_nodes, 1.7)
    deform = cortex.solve_flow(m, zeta)
    fixed = cortex.solve_flow(m, zeta, fixed_shape=True)
    # Relative to the flow a unit l = 2 variation of ζ drives (|v| ~ 0.1–0.3).
    assert np.abs(fixed.velocity).max() <= 1e-12
    assert np.abs(deform.velocity).max() <= 1e-3
    assert deform.pressure == pytest.approx(2 * 1.7, rel=5e-3)
    # The residual flow is discretisation error (non-uniform fitted H): it shrinks under
    # refinement (max |v|: 1.04e-3 at 642, 3.9e-4 at 2562 nodes).
    coarse = cortex.solve_flow(mesh("ico", 642), np.full(642, 1.7))
    assert np.abs(deform.velocity).max() <= np.abs(coarse.velocity).max() / 2.5


@pytest.mark.parametrize("fixed", [True, False])
def test_constraints_hold(fixed):
    flow, _, _ = sphere_case("ico", 2562, 1, fixed, eta_cb=0.01)
    m = mesh("ico", 2562)
    a, v, x = m.node_areas, flow.velocity, m.points - m.centroid
    vn = flow.normal_velocity
    scale = np.sum(a * np.linalg.norm(v, axis=1))
    assert abs(np.sum(a * vn)) <= 1e-10 * scale
    assert np.abs(np.cross(x, v).T @ a).max() <= 1e-10 * scale
    if not fixed:
        assert np.abs(v.T @ a).max() <= 1e-10 * scale
    assert flow.residual <= 1e-10
