"""Shared, cached test cases for the 3D solver (meshes and solves are reused across tests)."""

from __future__ import annotations

import functools

import numpy as np

import cortex
from cortex import exact
from cortex.mesh import ellipsoid, icosphere, irregular_sphere

#: The l = 2…4 mixtures the accuracy targets are checked on: every (l, m), N(0, 1) coefficients.
MIXTURE_SEEDS = (1, 2, 3)
ZETA0 = 1.0


@functools.lru_cache(maxsize=None)
def mesh(kind: str, n_nodes: int):
    if kind == "ico":
        return icosphere(n_nodes)
    if kind == "irregular":
        return irregular_sphere(n_nodes, seed=0)
    if kind == "ellipsoid":
        return ellipsoid(n_nodes, axes=(1.0, 0.9, 1.15))
    raise KeyError(kind)


def mixture(seed: int):
    return exact.random_modes((2, 3, 4), seed=seed)


@functools.lru_cache(maxsize=None)
def sphere_case(kind, n_nodes, seed=1, fixed=False, eta_b=1.0, eta_cb=0.0, method="collocation", reference_neighbour=0):
    """Solve the sphere with ζ = ζ0 + mixture; returns (flow, exact velocity, (E2, Einf))."""
    m = mesh(kind, n_nodes)
    zeta, v_exact, _ = exact.sphere_test_case(m.points, fixed, 1.0, eta_b, eta_cb, seed, ZETA0)
    flow = cortex.solve_flow(
        m, zeta, eta_s=1.0, eta_b=eta_b, eta_cb=eta_cb, fixed_shape=fixed, method=method,
        reference_neighbour=reference_neighbour,
    )
    return flow, v_exact, exact.error_norms(flow.velocity, v_exact, m.node_areas)


def convergence_order(kind, sizes, **case) -> tuple[float, list[float]]:
    """Slope of log E2 against log mean edge length, fitted over ``sizes``."""
    errors = [sphere_case(kind, n, **case)[2][0] for n in sizes]
    h = [mesh(kind, n).mean_edge_length for n in sizes]
    slope = np.polyfit(np.log(h), np.log(errors), 1)[0]
    return float(slope), errors


def deterministic(ds):
    """The Dataset without the variables and attributes it lists as nondeterministic."""
    skip = ds.attrs["nondeterministic"].split()
    out = ds.drop_vars([v for v in skip if v in ds.variables])
    out.attrs = {k: v for k, v in ds.attrs.items() if k not in skip}
    return out


def interrupted_and_resumed(resolved: dict, folder, at: int):
    """(uninterrupted run, run interrupted after step ``at`` and resumed from its checkpoint) of a
    resolved config with ``output.checkpoint_every`` set; both written under ``folder``."""
    from cortex.simulation import run

    full = run(resolved, output=folder / "full.nc")

    def interrupt(info):
        if info["step"] == at:
            raise KeyboardInterrupt("test")

    out = folder / "part.nc"
    assert run(resolved, output=out, progress=interrupt).attrs["status"] == "interrupted"
    return full, run(resolved, output=out, resume=True, log=lambda line: None)


def furrowed_meridian(n_intervals: int = 64):
    """A furrowed, non-uniformly labelled meridian (R_f ~ 0.55) and a furrow tension ζ on its knots
    (the axisymmetric fast-path and compiled-kernel tests compare two codes on it)."""
    from cortex.axisym.shape import shape_from_samples

    theta = np.linspace(0.0, 0.5 * np.pi, 400)
    r = 1.0 - 0.45 * np.exp(-12.0 * (theta - 0.5 * np.pi) ** 2)
    shape = shape_from_samples(r * np.sin(theta), -1.3 * r * np.cos(theta), n_intervals=n_intervals)
    zeta = 1.0 + 9.0 * np.exp(-10.0 * (shape.s - shape.half_length) ** 2)
    return shape, zeta
