"""Large bulk-to-shear viscosity ratios (issue 11, item 3): locking of the direct bulk term,
the mixed formulation (bulk tension σ as a nodal unknown) and the usable-range warning.

Measured (ζ = 1 + the l = 2..4 mixture of seed 1, collocation), E2 direct / mixed:

    icosphere, fixed, η_b/η_s = 1e3:  642: 0.227 / 3.40e-2   2562: 0.415 / 8.34e-3   10242: 0.142 / 2.08e-3
    icosphere, fixed, σ error at 1e3: 642: 1.9e-4,  2562: 3.3e-5 (mixed)
    icosphere 2562, deformable, η_cb = 0.01, η_b/η_s = 10: 4.52e-2 / 1.05e-2 (moment error 8.2e-2 / 1.7e-2)
    icosphere 2562, deformable, η_b/η_s = 30: 2.14e-3 / 4.33e-3
    irregular 2500, fixed, η_b/η_s = 20: 0.71 / 9.1e-3
    icosphere 642, deformable, η_b/η_s = 1e3 (above the usable range, warns): 6.1e-3 / 0.32

The reproducible map: ``cortex.validation.viscosity_ratio_map``.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import cortex
from cortex import exact
from cortex.assembly import MIXED_BULK_RATIO, assemble
from cortex.fit import Geometry
from cortex.flow import USABLE_RATIO
from conftest import mesh

SEED = 1


def _solve(kind, n, fixed, ratio, **kw):
    """(flow, E2, exact velocity) of the validation case; warnings propagate to the caller."""
    m = mesh(kind, n)
    eta_cb = kw.get("eta_cb", 0.0)
    zeta, v_exact, p_exact = exact.sphere_test_case(m.points, fixed, 1.0, ratio, eta_cb, SEED, 1.0)
    flow = cortex.solve_flow(m, zeta, eta_s=1.0, eta_b=ratio, fixed_shape=fixed, **kw)
    return flow, exact.error_norms(flow.velocity, v_exact, m.node_areas)[0], p_exact


def _quiet(*args, **kw):
    """:func:`_solve` that fails on any warning (a solve inside the usable range)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return _solve(*args, **kw)


def test_direct_bulk_locks_and_warns():
    with pytest.warns(UserWarning, match="eta_b/eta_s = 1000 with the direct bulk formulation locks"):
        _, e2, _ = _solve("ico", 642, True, 1e3, bulk="direct")
    assert e2 > 0.15  # the locking the warning names (measured 0.227)


def test_mixed_bulk_fixed_sphere_second_order_at_1e3():
    errors, h = [], []
    for n in (642, 2562):
        with pytest.warns(UserWarning, match="above the usable range"):
            flow, e2, p_exact = _solve("ico", n, True, 1e3)
        assert flow.info["bulk"] == "mixed"
        errors.append(e2)
        h.append(mesh("ico", n).mean_edge_length)
    order = np.log(errors[0] / errors[1]) / np.log(h[0] / h[1])
    assert errors[1] <= 9e-3, errors
    assert order >= 1.9, (order, errors)
    assert abs(flow.pressure - p_exact) <= 3.5e-3  # as at η_b = η_s (measured 2.9e-3 both)


def test_bulk_tension_matches_exact_dilatation():
    """σ = (η_b − η_s) u_γ^γ against the exact fixed-sphere flow: u_γ^γ = −l(l+1) v1 Y per mode."""
    m = mesh("ico", 642)
    ratio = 1e3
    with pytest.warns(UserWarning):
        flow, _, _ = _solve("ico", 642, True, ratio)
    sigma = np.zeros(m.n_nodes)
    for (l, mm), c in exact.random_modes((2, 3, 4), seed=SEED).items():
        v1, _ = exact.sphere_mode_response(l, 1.0, ratio, fixed=True)
        sigma += (ratio - 1.0) * c * (-l * (l + 1)) * v1 * exact.real_sph_harm(l, mm, m.points)
    err = np.sqrt(np.average((flow.bulk_tension - sigma) ** 2, weights=m.node_areas)
                  / np.average(sigma**2, weights=m.node_areas))
    assert err <= 5e-4, err  # measured 1.9e-4


def test_auto_switch_and_unknowns():
    m = mesh("ico", 162)
    geo = Geometry(m)
    zeta = np.ones(m.n_nodes)
    below = assemble(geo, zeta, 1.0, MIXED_BULK_RATIO, 0.0, True)
    above = assemble(geo, zeta, 1.0, 1.5 * MIXED_BULK_RATIO, 0.01, True)
    equal = assemble(geo, zeta, 1.0, 1.0, 0.0, True, bulk="mixed")  # λ = 0: nothing to add
    direct = assemble(geo, zeta, 1.0, 1.0, 0.0, True, bulk="direct")
    assert not below.has_bulk_tension and not equal.has_bulk_tension
    assert above.has_bulk_tension and above.has_moment
    assert above.matrix.shape[0] == below.matrix.shape[0] + 2 * m.n_nodes
    assert abs(equal.matrix - direct.matrix).max() == 0.0


def test_mixed_with_bending_moment_deformable():
    """Tangential flow on the deformable sphere (η_cb > 0): both extra fields, inside the usable range."""
    ratio, eta_cb = 10.0, 0.01
    m = mesh("ico", 2562)
    flow, e2, _ = _quiet("ico", 2562, False, ratio, eta_cb=eta_cb)
    moment = np.zeros(m.n_nodes)
    for (l, mm), c in exact.random_modes((2, 3, 4), seed=SEED).items():
        _, vn = exact.sphere_mode_response(l, 1.0, ratio, eta_cb)
        moment += eta_cb * c * (l * (l + 1) - 2) * vn * exact.real_sph_harm(l, mm, m.points)  # η_cb DH/Dt
    err_m = np.sqrt(np.average((flow.moment - moment) ** 2, weights=m.node_areas)
                    / np.average(moment**2, weights=m.node_areas))
    assert flow.info["bulk"] == "mixed"
    assert e2 <= 1.2e-2, e2  # measured 1.05e-2
    assert err_m <= 2e-2, err_m  # measured 1.7e-2
    with pytest.warns(UserWarning, match="locks"):
        _, e2_direct, _ = _solve("ico", 2562, False, ratio, eta_cb=eta_cb, bulk="direct")
    assert e2_direct >= 4e-2  # measured 4.5e-2: the direct form locks already at η_b/η_s = 10


def test_irregular_mesh_needs_the_mixed_form():
    with pytest.warns(UserWarning, match="locks"):
        _, e2_direct, _ = _solve("irregular", 2500, True, 20.0, bulk="direct")
    _, e2, _ = _quiet("irregular", 2500, True, 20.0)
    assert e2 <= 1.0e-2, e2  # measured 9.1e-3
    assert e2_direct >= 0.5, e2_direct  # measured 0.71


def test_deformable_inside_usable_range_has_no_warning():
    _, e2, _ = _quiet("ico", 2562, False, USABLE_RATIO)
    assert e2 <= 5e-3, e2  # measured 4.33e-3


def test_deformable_above_usable_range_warns():
    with pytest.warns(UserWarning, match=r"eta_b/eta_s = 1000 is above the usable range eta_b/eta_s <= 30"):
        _, e2, _ = _solve("ico", 642, False, 1e3)
    assert e2 > 0.1  # the documented miss the warning names (measured 0.32)


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_deformable_error_above_the_range_grows_with_the_ratio_and_falls_with_h():
    """Above the usable range the deformable shell's error is ∝ η_b/η_s (a spurious flow
    ∝ ζ̄/η_s against a true flow ∝ 1/η_b) and second-order-ish in h: the usable limit moves
    with N.  Measured E2 (icosphere, mixed): 642: 0.0974 (300), 0.322 (1e3); 2562: 0.131 (1e3);
    10242: 0.0403 (1e3); E2 <= 1e-2 up to η_b/η_s ≈ 22 (642), 73 (2562), 247 (10242)."""
    e300 = _solve("ico", 642, False, 300.0)[1]
    e1000 = _solve("ico", 642, False, 1e3)[1]
    assert 3.0 < e1000 / e300 < 10 / 3 + 0.05  # linear in the ratio (3.30 measured for 3.33)
    fine = _solve("ico", 2562, False, 1e3)[1]
    assert 2.2 < e1000 / fine < 2.8  # measured 2.46 (h^1.3 between 642 and 2562)


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_least_squares_agrees_with_collocation_mixed():
    a, _, _ = _solve("ico", 642, True, 1e3)
    b, _, _ = _solve("ico", 642, True, 1e3, method="least-squares")
    assert np.abs(a.velocity - b.velocity).max() <= 1e-8 * np.abs(a.velocity).max()


def test_mixed_reference_neighbour_independence():
    a, _, _ = _solve("ico", 642, False, 10.0)
    b, _, _ = _solve("ico", 642, False, 10.0, reference_neighbour=2)
    assert np.abs(a.velocity - b.velocity).max() <= 1e-10 * np.abs(a.velocity).max()


def test_bad_bulk_argument():
    m = mesh("ico", 162)
    with pytest.raises(ValueError, match="bulk"):
        cortex.solve_flow(m, np.ones(m.n_nodes), bulk="implicit")
    with pytest.raises(ValueError, match="bulk"):
        assemble(Geometry(m), np.ones(m.n_nodes), 1.0, 1.0, 0.0, False, bulk=None)


def test_viscosity_ratio_map(tmp_path):
    from cortex.io import load_dataset, save_dataset
    from cortex.validation import viscosity_ratio_map

    ratios = (1.0, 10.0, 1e3)
    ds = viscosity_ratio_map(sizes=(162,), ratios=ratios, bulks=("direct", "mixed", "auto"))
    assert dict(ds.sizes) == {"n_nodes": 1, "mode": 2, "bulk": 3, "eta_b_ratio": 3}
    cell = ds.sel(n_nodes=162)
    assert list(cell["formulation"].sel(mode="fixed", bulk="auto").values) == ["direct", "mixed", "mixed"]
    assert cell["status"].sel(mode="fixed", bulk="direct", eta_b_ratio=1e3).item() == "warned"
    assert "locks" in cell["reason"].sel(mode="fixed", bulk="direct", eta_b_ratio=1e3).item()
    assert cell["status"].sel(mode="fixed", bulk="mixed", eta_b_ratio=10.0).item() == "ok"
    assert cell["reason"].sel(mode="fixed", bulk="mixed", eta_b_ratio=10.0).item() == ""
    assert cell["status"].sel(mode="deformable", bulk="auto", eta_b_ratio=1e3).item() == "warned"
    assert np.all(np.isfinite(ds["E2"].values)) and np.all(ds["residual"].values < 1e-9)
    # one cell against an independent solve
    with pytest.warns(UserWarning):
        _, e2, _ = _solve("ico", 162, True, 1e3, bulk="mixed")
    assert cell["E2"].sel(mode="fixed", bulk="mixed", eta_b_ratio=1e3).item() == pytest.approx(e2, rel=1e-12)
    back = load_dataset(save_dataset(ds, tmp_path / "map.nc"))
    assert back["reason"].sel(n_nodes=162, mode="fixed", bulk="direct", eta_b_ratio=1e3).item() == \
        cell["reason"].sel(mode="fixed", bulk="direct", eta_b_ratio=1e3).item()
    with pytest.raises(ValueError, match="modes"):
        viscosity_ratio_map(sizes=(42,), ratios=(1.0,), modes=("rigid",))
    with pytest.raises(ValueError, match="kind"):
        viscosity_ratio_map(sizes=(42,), ratios=(1.0,), kind="torus")


def test_small_ratio_on_fixed_irregular_mesh_warns():
    with pytest.warns(UserWarning, match="below the usable range eta_b/eta_s >= 0.1 of a fixed shape"):
        _, e2, _ = _solve("irregular", 2500, True, 0.01)
    assert e2 > 0.04  # the documented miss (measured 6.1e-2; icosphere 2562: 6.3e-3)
    _, e2_deformable, _ = _quiet("irregular", 2500, False, 0.01)
    assert e2_deformable <= 2e-3  # the deformable shell is unaffected (measured 1.6e-3)
