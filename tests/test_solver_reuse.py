"""Factorisation reuse across the steps of a trajectory (cortex.solve, ``reuse`` dict; issue 10).

The reuse path solves each new system by GMRES preconditioned with an earlier factorisation;
it must give the fresh factorisation's answer (the same residual criterion) and fall back to a
new factorisation when the old one no longer preconditions well.
"""

from __future__ import annotations

import numpy as np
import pytest

from cortex import config, solve
from cortex.assembly import assemble
from cortex.dynamics import SurfaceModel
from cortex.fit import Geometry
from cortex.solve import solve_system


def furrow_systems(n_nodes=642, steps=4, dt=1e-3, eta_cb=1e-6):
    """The assembled systems of the first ``steps`` explicit-Euler steps of the furrow (ζ̂ = 9),
    each advanced with the fresh solve's velocity."""
    model = SurfaceModel(config.resolve({"scene": "furrow", "mesh": {"n_nodes": n_nodes},
                                         "physics": {"eta_cb": eta_cb}, "time": {"dt": dt}}))
    state = model.initial_state()
    systems, fresh = [], []
    for _ in range(steps):
        built = model.build(state)
        x, p, _ = solve_system(built.system, model.method)
        systems.append(built.system)
        fresh.append((x, p))
        n = built.system.n_nodes
        vn = np.einsum("ni,ni->n", x[: 3 * n].reshape(n, 3), built.geometry.normal)
        state = model.moved(state, vn, built.geometry.normal, dt)
    return systems, fresh


@pytest.fixture(scope="module")
def trajectory():
    return furrow_systems()


@pytest.mark.parametrize("method", ["collocation", "least-squares"])
def test_reuse_gives_the_fresh_velocities_over_a_trajectory(trajectory, method):
    systems, fresh = trajectory
    reuse = {"krylov": True, "backend": "superlu"}
    for k, system in enumerate(systems):
        x, p, info = solve_system(system, method, reuse=reuse)
        x_ref, p_ref, _ = solve_system(system, method) if method != "collocation" else (*fresh[k], None)
        scale = np.abs(x_ref).max()
        assert np.abs(x - x_ref).max() <= 1e-9 * scale
        assert np.abs(p - p_ref).max() <= 1e-9 * max(np.abs(p_ref).max(), 1.0)
        assert info["residual"] <= solve.KRYLOV_CONVERGED
        assert info["reuse"] == ("factorised" if k == 0 else "krylov")
    stats = reuse["stats"]
    assert stats["factorisations"] == 1 and stats["krylov_solves"] == len(systems) - 1
    assert stats["krylov_fallbacks"] == 0
    # a slowly changing matrix: few iterations per step (measured 6-9 at 642 nodes, Δt = 1e-3)
    assert len(stats["iterations"]) == len(systems) - 1 and max(stats["iterations"]) <= 15


def test_a_very_different_matrix_is_factorised_afresh(trajectory):
    """Same connectivity, strongly deformed shape (an ellipsoid of aspect 2): the old
    factorisation is no preconditioner any more, GMRES gives up and the system is refactorised
    (float64 factors here: the same fresh solve; the float32 ones in the next test)."""
    systems, _ = trajectory
    reuse = {"krylov": True, "backend": "superlu", "single": False}
    solve_system(systems[0], reuse=reuse)
    mesh0 = systems[0].mesh
    stretched = mesh0.moved(mesh0.points * np.array([1.0, 1.0, 2.0]))
    assert stretched.topology_cache is mesh0.topology_cache
    zeta = np.ones(mesh0.n_nodes) + mesh0.points[:, 2] ** 2
    system = assemble(Geometry(stretched), zeta, 1.0, 1.0, 1e-6, False)
    x, _, info = solve_system(system, reuse=reuse)
    stats = reuse["stats"]
    assert stats["krylov_fallbacks"] == 1 and stats["factorisations"] == 2 and stats["krylov_solves"] == 0
    assert info["reuse"] == "factorised"
    x_ref, _, _ = solve_system(system)
    assert np.abs(x - x_ref).max() <= 1e-12 * np.abs(x_ref).max()  # the same fresh solve
    # and the new factorisation is the preconditioner from now on: the same system in 0–1 iterations
    _, _, info = solve_system(system, reuse=reuse)
    assert info["reuse"] == "krylov" and info["krylov_iterations"] <= 1


def test_single_precision_factors_precondition_to_the_float64_answer(trajectory):
    """The default factorisation of a trajectory: float32 SuperLU factors of K precondition GMRES
    on the float64 system.  Each solve reaches KRYLOV_CONVERGED and the velocities of a fresh
    float64 solve to 1e-9 relative (measured 642 nodes: ≤ 1.9e-9 over 30 steps, 1e-9 in the first
    four), the factorisation step SINGLE_CONVERGED and the fresh velocities to 1e-11 (measured
    below 5e-12) in 1–3 GMRES iterations; the factors are float32 (one triangular solve alone
    leaves a residual of float32 size, not float64's)."""
    systems, fresh = trajectory
    reuse = {"krylov": True, "backend": "superlu"}
    infos = []
    for k, system in enumerate(systems):
        x, p, info = solve_system(system, reuse=reuse)
        x_ref, p_ref = fresh[k]
        assert np.abs(x - x_ref).max() <= 1e-9 * np.abs(x_ref).max()
        assert np.abs(p - p_ref).max() <= 1e-9 * max(np.abs(p_ref).max(), 1.0)
        assert info["residual"] <= solve.KRYLOV_CONVERGED
        if k == 0:
            assert info["residual"] <= solve.SINGLE_CONVERGED
            assert np.abs(x - x_ref).max() <= 1e-11 * np.abs(x_ref).max()
        infos.append(info)
    assert [i["precision"] for i in infos] == ["single"] * len(systems)
    assert [i["reuse"] for i in infos] == ["factorised"] + ["krylov"] * (len(systems) - 1)
    stats = reuse["stats"]
    assert stats["factorisations"] == 1 and stats["single_fallbacks"] == 0
    assert len(stats["single_iterations"]) == 1 and 1 <= stats["single_iterations"][0] <= 3
    lu = reuse["preconditioner"][1].lu
    assert lu.dtype == np.float32 and not lu.pivoting
    k = systems[0].matrix
    rhs = k @ np.random.default_rng(1).standard_normal(k.shape[0])  # a consistent right-hand side
    lu64 = solve.Factorisation(k, lu.perm)
    for factors, low, high in ((lu, 1e-9, 1e-3), (lu64, 0.0, 1e-9)):
        y = factors.solve(rhs)
        assert y.dtype == np.float64
        rel = np.linalg.norm(k @ y - rhs) / np.linalg.norm(rhs)
        assert low < rel < high, (factors.dtype, rel)


def test_float32_is_given_up_where_it_cannot_precondition(trajectory):
    """Matrix entries beyond float32's range (1e40 × K): the float32 factors overflow, the step
    is factorised in float64 (the same answer as a fresh solve) and the trajectory stays float64."""
    systems, _ = trajectory
    import dataclasses

    big = dataclasses.replace(systems[0], matrix=systems[0].matrix * 1e40, rhs=systems[0].rhs * 1e40)
    reuse = {"krylov": True, "backend": "superlu"}
    x, _, info = solve_system(big, reuse=reuse)
    assert info["precision"] == "double" and reuse["single"] is False
    assert reuse["stats"]["single_fallbacks"] == 1 and reuse["stats"]["factorisations"] == 1
    x_ref, _, _ = solve_system(big)
    assert np.abs(x - x_ref).max() <= 1e-12 * np.abs(x_ref).max()
    _, _, info = solve_system(big, reuse=reuse)
    assert info["reuse"] == "krylov" and info["krylov_iterations"] <= 1


def test_an_aged_preconditioner_is_refreshed(trajectory):
    """A converged Krylov solve that needed more than ``refresh_iterations`` makes the next solve
    refactorise (counted as a refresh)."""
    systems, _ = trajectory
    reuse = {"refresh_iterations": 0, "krylov": True, "backend": "superlu"}
    solve_system(systems[0], reuse=reuse)
    _, _, info1 = solve_system(systems[1], reuse=reuse)
    _, _, info2 = solve_system(systems[2], reuse=reuse)
    assert info1["reuse"] == "krylov" and info1["krylov_iterations"] > 0
    assert info2["reuse"] == "factorised"
    assert reuse["stats"]["refreshes"] == 1 and reuse["stats"]["factorisations"] == 2


def test_a_different_mesh_is_never_preconditioned_by_another_ones_factorisation(trajectory):
    systems, _ = trajectory
    reuse = {"krylov": True, "backend": "superlu"}
    solve_system(systems[0], reuse=reuse)
    small = furrow_systems(162, steps=1)[0][0]
    _, _, info = solve_system(small, reuse=reuse)
    assert info["reuse"] == "factorised" and reuse["stats"]["krylov_fallbacks"] == 0


def test_default_reuse_follows_the_measured_size_rule(trajectory):
    """Krylov reuse is on by default from REUSE_MIN_UNKNOWNS[backend] unknowns (measured rule)."""
    small, _ = furrow_systems(162, steps=2, dt=5e-3)
    for systems in (small, trajectory[0][:2]):
        reuse = {}
        infos = [solve_system(system, reuse=reuse)[2] for system in systems]
        backend = infos[0]["backend"]
        assert backend == solve.default_backend(systems[0].matrix.shape[0], trajectory=True)
        on = systems[0].matrix.shape[0] >= solve.REUSE_MIN_UNKNOWNS[backend]
        assert [i["reuse"] for i in infos] == ["factorised", "krylov" if on else "factorised"]


def test_a_single_cold_solve_uses_superlu(trajectory):
    _, _, info = solve_system(trajectory[0][0])
    assert info["backend"] == "superlu" and info["lu_fill"] > trajectory[0][0].matrix.nnz


def test_backend_from_the_environment(monkeypatch):
    monkeypatch.setenv("CORTEX_LU", "superlu")
    assert solve.default_backend(10**6) == "superlu"
    monkeypatch.setenv("CORTEX_LU", "umfpack")
    with pytest.raises(ValueError, match="CORTEX_LU must be one of"):
        solve.default_backend(10)


def test_reuse_can_be_switched_off(trajectory):
    systems, fresh = trajectory
    reuse = {"krylov": False}
    for system in systems[:2]:
        _, _, info = solve_system(system, reuse=reuse)
        assert info["reuse"] == "factorised"
    assert reuse["stats"]["factorisations"] == 2


def test_bad_backend_is_refused(trajectory):
    with pytest.raises(ValueError, match="backend must be one of"):
        solve_system(trajectory[0][0], backend="mumps")


PARDISO_CHECK = """
import numpy as np
from tests.test_solver_reuse import furrow_systems
from cortex.solve import solve_system
systems, fresh = furrow_systems()
for krylov in (False, True):
    reuse = {"krylov": krylov, "backend": "pardiso"}
    for k, (system, (x_ref, _)) in enumerate(zip(systems[:3], fresh)):
        x, _, info = solve_system(system, reuse=reuse)
        assert info["backend"] == "pardiso", info
        assert info["reuse"] == ("krylov" if krylov and k else "factorised"), info
        assert info["lu_fill"] > system.matrix.nnz, info  # the factors' non-zeros, reported
        assert np.abs(x - x_ref).max() <= 1e-9 * np.abs(x_ref).max()
# one symbolic analysis for the whole trajectory (on the shared topology cache)
cache = systems[0].mesh.topology_cache
entries = [key for key in cache if isinstance(key, tuple) and key[0] == "pardiso"]
assert len(entries) == 1, entries
print("ok")
"""


@pytest.mark.skipif(not solve.pardiso_available(), reason="optional pypardiso not installed")
def test_pardiso_backend_gives_the_superlu_answer_and_reuses_its_analysis():
    """In a child process: a crash inside MKL fails this test instead of ending the test run."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, "-c", PARDISO_CHECK], cwd=root, env=env, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0 and out.stdout.strip().endswith("ok"), out.stderr[-2000:]


def test_orderings_give_the_same_solution_and_metis_fills_less(trajectory, monkeypatch):
    """METIS (the default where pymetis is installed) and the geometric nested dissection order
    the same matrix: the velocities agree to round-off; METIS fills less (measured 642 nodes:
    L+U 424k against 484k non-zeros)."""
    system = trajectory[0][0]
    out = {}
    for ordering in solve.ORDERINGS:
        monkeypatch.setenv("CORTEX_ORDERING", ordering)
        x, p, info = solve_system(system)
        out[ordering] = (x, info["lu_fill"])
    (x_m, fill_m), (x_g, fill_g) = out["metis"], out["geometric"]
    assert np.abs(x_m - x_g).max() <= 1e-9 * np.abs(x_g).max()
    assert fill_m < 0.95 * fill_g


def test_ordering_from_the_environment(monkeypatch):
    monkeypatch.setenv("CORTEX_ORDERING", "geometric")
    assert solve.default_ordering() == "geometric"
    monkeypatch.setenv("CORTEX_ORDERING", "amd")
    with pytest.raises(ValueError, match=r"CORTEX_ORDERING must be one of \('metis', 'geometric'\), got 'amd'"):
        solve.default_ordering()
    monkeypatch.delenv("CORTEX_ORDERING")
    assert solve.default_ordering() == ("metis" if solve.metis_available() else "geometric")


@pytest.mark.skipif(not solve.metis_available(), reason="pymetis not installed")
def test_metis_ordering_is_the_same_in_another_process():
    """Identical reruns and resumed runs need the same ordering in every process (METIS's fixed
    default seed)."""
    import subprocess
    import sys

    from cortex.mesh import icosphere

    here = solve.node_order(icosphere(642), 2, "metis")
    code = ("import numpy as np; from cortex import solve; from cortex.mesh import icosphere; "
            "print(','.join(map(str, solve.node_order(icosphere(642), 2, 'metis'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert np.array_equal(np.array(out.strip().split(","), dtype=np.int64), here)


def test_gmres_cycle_solves_a_preconditioned_system_and_survives_a_breakdown():
    """The own GMRES cycle (solve._gmres_cycle) against a dense solve: a perturbed-inverse
    preconditioner, the constraint rows weighted; an exact start takes no step; a preconditioner
    that returns zeros (a breakdown) gives a zero update instead of an error."""
    import scipy.sparse as sp

    rng = np.random.default_rng(5)
    n, m = 40, 2
    k = np.eye(n) * 4 + rng.normal(scale=0.3, size=(n, n))
    g = rng.normal(size=(n, m))
    b = rng.normal(size=(m, n))
    full = np.block([[k, g], [b, np.zeros((m, m))]])
    approx = np.linalg.inv(full + rng.normal(scale=0.05, size=full.shape))

    def precondition(rf, rc):
        z = approx @ np.concatenate([rf, rc])
        return z[:n], z[n:]

    weight = 3.0
    rhs = rng.normal(size=n + m)
    r0 = np.concatenate([rhs[:n], weight * rhs[n:]])
    dx, dp, steps = solve._gmres_cycle(sp.csc_matrix(k), g, b, weight, precondition, r0, n, 30, 1e-12)
    exact = np.linalg.solve(full, rhs)
    assert 1 <= steps < 30
    assert np.abs(np.concatenate([dx, dp]) - exact).max() <= 1e-10 * np.abs(exact).max()
    assert solve._gmres_cycle(sp.csc_matrix(k), g, b, weight, precondition, np.zeros(n + m), n, 30, 1e-12)[2] == 0
    zx, zp, _ = solve._gmres_cycle(sp.csc_matrix(k), g, b, weight, lambda a, c: (0 * a, 0 * c), r0, n, 30, 1e-12)
    assert not zx.any() and not zp.any()
