"""The sphere validation sweep: one solve per (N, method, mode, η_b/η_s, fit, reference neighbour),
aggregated and fitted.

The test case is the one of :mod:`cortex.bench` and ``cortex validate`` (MODEL.md §3): an
icosphere of radius R = 1, ζ = ζ0 + the l = 2..4 mode mixture
``exact.random_modes((2, 3, 4), seed)`` with ζ0 = 1, η_s = 1, η_b = ``eta_b_ratio`` · η_s, on a
fixed (v^n = 0) or a deformable (volume-conserving) sphere, compared with the exact
spherical-harmonic flow.

* :func:`validate_case` solves one case and returns a small labelled ``xarray.Dataset``
  (node fields, error norms, pressures, timings; CF-style ``units`` / ``long_name``);
* :func:`aggregate_validation` combines many saved cases into one Dataset whose coordinates
  are the swept parameters :data:`PARAMETERS`;
* :func:`convergence_table` fits the order of convergence (slope of log E2 against log mean
  edge length) per combination of the other parameters; :func:`write_convergence_csv` writes it;
* :func:`viscosity_ratio_map` maps E2 and E∞ over (N, mode, bulk formulation, η_b/η_s) with
  the usable-range warning or the failure of every cell (issue 11, large viscosity ratios).

Units: lengths in R, viscosities in η_s, times in t_a = η_s/ζ0 (so tensions in ζ0 = η_s/t_a,
velocities in R/t_a, pressures in ζ0/R).
"""

from __future__ import annotations

import csv
import math

import numpy as np

from cortex import checks
from cortex.io import atomic_output, creation_date

#: Attributes and variables that differ between reruns (dates, wall times).
NONDETERMINISTIC = "created geometry_time assembly_time solve_time"

__all__ = [
    "MODES", "PARAMETERS", "SCALARS", "validate_case", "aggregate_validation",
    "convergence_table", "write_convergence_csv", "viscosity_ratio_map", "VISCOSITY_RATIOS",
]

MODES = ("fixed", "deformable")
#: The η_b/η_s of the viscosity-ratio map (issue 11).
VISCOSITY_RATIOS = (0.01, 0.1, 1.0, 10.0, 30.0, 100.0, 300.0, 1000.0)
L_VALUES = (2, 3, 4)
ZETA0 = 1.0
ETA_S = 1.0

#: The swept parameters: the coordinates of the aggregated Dataset, in this order.
PARAMETERS = ("n_nodes", "method", "mode", "eta_b_ratio", "fit", "reference_neighbour")

#: Scalar results of one case: name -> (units, long_name).
SCALARS = {
    "E2": ("1", "relative node-area-weighted L2 error of the velocity"),
    "Einf": ("1", "relative maximum-norm error of the velocity"),
    "pressure": ("zeta0/R", "pressure difference inside - outside (fixed shape: mean normal reaction)"),
    "pressure_exact": ("zeta0/R", "exact pressure difference 2 zeta_mean / R"),
    "residual": ("1", "relative 2-norm of the discrete force-balance residual"),
    "mean_edge_length": ("R", "mean edge length of the mesh"),
    "geometry_time": ("s", "wall time of the geometry (local fits, derivative operators)"),
    "assembly_time": ("s", "wall time of the sparse assembly"),
    "solve_time": ("s", "wall time of the constrained sparse solve"),
    "n_unknowns": ("1", "number of unknowns of the sparse system"),
}

_NODE_FIELDS = {
    "position": ("R", "node position"),
    "velocity": ("R/t_a", "computed cortex velocity"),
    "velocity_exact": ("R/t_a", "exact spherical-harmonic velocity"),
    "zeta": ("zeta0", "active tension"),
    "node_area": ("R^2", "node (barycentric dual) area"),
}


def fit_label(degree: int, rings: int) -> str:
    """The label of a local fit, e.g. ``"d2r1"`` (quadratic 1-ring, the seed's method).

    >>> fit_label(4, 2)
    'd4r2'
    """
    return f"d{int(degree)}r{int(rings)}"


def _check_case(n_nodes, method, mode, eta_b_ratio, seed, eta_cb, fit_degree=2, fit_rings=1,
                reference_neighbour=0):
    """Normalised arguments of :func:`validate_case`, or ValueError naming the bad one."""
    from cortex.solve import METHODS

    n_nodes = checks.integer("n_nodes", n_nodes, 4)
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    eta_b_ratio = checks.positive("eta_b_ratio", eta_b_ratio)
    seed = checks.integer("seed", seed, 0)
    eta_cb = checks.nonnegative("eta_cb", eta_cb)
    fit_degree = checks.integer("fit_degree", fit_degree, 2)
    fit_rings = checks.integer("fit_rings", fit_rings, 1)
    reference_neighbour = checks.integer("reference_neighbour", reference_neighbour, 0)
    return n_nodes, method, mode, eta_b_ratio, seed, eta_cb, fit_degree, fit_rings, reference_neighbour


def _labelled(data, dims, name, table):
    import xarray as xr

    units, long_name = table[name]
    return xr.Variable(dims, data, attrs={"units": units, "long_name": long_name})


def validate_case(n_nodes: int, method: str, mode: str, eta_b_ratio: float, seed: int = 1,
                  eta_cb: float = 0.0, fit_degree: int = 2, fit_rings: int = 1,
                  reference_neighbour: int = 0):
    """Solve the icosphere validation case and compare it with the exact flow.

    Parameters
    ----------
    n_nodes : icosphere size 10·4^k + 2 (42, 162, 642, 2562, ...).
    method : "collocation" or "least-squares" (:data:`cortex.solve.METHODS`).
    mode : "fixed" (v^n ≡ 0) or "deformable" (volume-conserving sphere).
    eta_b_ratio : η_b/η_s > 0 (η_s = 1).
    seed : seed of the l = 2..4 mode mixture (``exact.random_modes``).
    eta_cb : bending viscosity ≥ 0 [η_s R²].
    fit_degree, fit_rings : the local surface fit (:class:`cortex.fit.Geometry`): degree 2, 3
        or 4 on the 1- or 2-ring (degree > 2 needs 2 rings).
    reference_neighbour : which 1-ring neighbour fixes each local frame (seed Figure S1).

    Returns
    -------
    xarray.Dataset with node fields ``position``, ``velocity``, ``velocity_exact`` (node, xyz),
    ``zeta``, ``node_area`` (node); the 0-d results of :data:`SCALARS`; every variable with
    ``units`` and ``long_name``; the parameters (``fit`` = :func:`fit_label`), cortex version
    and creation time as attributes.
    """
    import time

    import xarray as xr

    from cortex import __version__, exact
    from cortex.fit import Geometry
    from cortex.flow import solve_flow
    from cortex.mesh import icosphere

    (n_nodes, method, mode, eta_b_ratio, seed, eta_cb, fit_degree, fit_rings,
     reference_neighbour) = _check_case(n_nodes, method, mode, eta_b_ratio, seed, eta_cb,
                                        fit_degree, fit_rings, reference_neighbour)
    mesh = icosphere(n_nodes)
    t0 = time.perf_counter()
    geometry = Geometry(mesh, reference_neighbour, degree=fit_degree, rings=fit_rings)
    geometry_time = time.perf_counter() - t0
    eta_b = eta_b_ratio * ETA_S
    zeta, v_exact, p_exact = exact.sphere_test_case(
        mesh.points, mode == "fixed", ETA_S, eta_b, eta_cb, seed, ZETA0, L_VALUES)
    flow = solve_flow(mesh, zeta, eta_s=ETA_S, eta_b=eta_b, eta_cb=eta_cb,
                      fixed_shape=(mode == "fixed"), method=method, geometry=geometry)
    e2, einf = exact.error_norms(flow.velocity, v_exact, mesh.node_areas)
    scalars = dict(E2=e2, Einf=einf, pressure=flow.pressure, pressure_exact=p_exact,
                   residual=flow.residual, mean_edge_length=mesh.mean_edge_length,
                   geometry_time=geometry_time, assembly_time=flow.timings["assembly"],
                   solve_time=flow.timings["solve"])
    data = {name: _labelled(float(value), (), name, SCALARS) for name, value in scalars.items()}
    data["n_unknowns"] = _labelled(int(flow.info["size"]), (), "n_unknowns", SCALARS)
    nodal = dict(position=mesh.points, velocity=flow.velocity, velocity_exact=v_exact, zeta=zeta,
                 node_area=mesh.node_areas)
    for name, value in nodal.items():
        dims = ("node", "xyz") if np.ndim(value) == 2 else ("node",)
        data[name] = _labelled(np.array(value, dtype=float), dims, name, _NODE_FIELDS)
    coords = {"node": np.arange(n_nodes), "xyz": ["x", "y", "z"]}
    attrs = dict(
        Conventions="CF-1.11",
        title=(f"cortex sphere validation: N={n_nodes} {method} {mode} eta_b/eta_s={eta_b_ratio:g} "
               f"fit {fit_label(fit_degree, fit_rings)} reference neighbour {reference_neighbour}"),
        n_nodes=n_nodes, method=method, mode=mode, eta_b_ratio=eta_b_ratio,
        fit=fit_label(fit_degree, fit_rings), fit_degree=fit_degree, fit_rings=fit_rings,
        reference_neighbour=reference_neighbour, seed=seed,
        eta_s=ETA_S, eta_b=eta_b, eta_cb=eta_cb, zeta0=ZETA0, l_values=list(L_VALUES), radius=1.0,
        cortex_version=__version__, created=creation_date(), nondeterministic=NONDETERMINISTIC,
    )
    return xr.Dataset(data, coords=coords, attrs=attrs)



# --------------------------------------------------------------------------- aggregation


def _case_row(ds) -> dict:
    """The parameters (attrs) and scalar results of one :func:`validate_case` Dataset."""
    row = {name: ds.attrs[name] for name in PARAMETERS}
    row["n_nodes"] = int(row["n_nodes"])
    row["eta_b_ratio"] = float(row["eta_b_ratio"])
    row["reference_neighbour"] = int(row["reference_neighbour"])
    row.update({name: ds[name].item() for name in SCALARS})
    return row


def _common_attrs(datasets, paths) -> dict:
    """Attributes shared by all runs (seed, eta_cb, ...); ValueError if they differ."""
    keys = ("seed", "eta_s", "eta_cb", "zeta0", "cortex_version")
    first = {k: datasets[0].attrs.get(k) for k in keys}
    for ds, path in zip(datasets[1:], paths[1:]):
        for k in keys:
            if np.any(ds.attrs.get(k) != first[k]):
                raise ValueError(f"aggregate_validation: {path} has {k}={ds.attrs.get(k)!r}, "
                                 f"but {paths[0]} has {k}={first[k]!r}")
    return first


def aggregate_validation(paths):
    """Combine saved :func:`validate_case` files into one Dataset over the swept parameters.

    Parameters
    ----------
    paths : iterable of NetCDF paths, one case each (any order; no duplicated parameter set).

    Returns
    -------
    xarray.Dataset with coordinates ``n_nodes``, ``method``, ``mode``, ``eta_b_ratio`` (sorted)
    and the scalar results of :data:`SCALARS` as 4-d variables (NaN for cases not run), with
    their ``units`` / ``long_name``; the shared parameters (seed, eta_cb, ...) as attributes.
    """
    import pandas as pd

    from cortex.io import load_dataset

    paths = [str(p) for p in paths]
    if not paths:
        raise ValueError("aggregate_validation: paths must not be empty")
    datasets = [load_dataset(p) for p in paths]
    frame = pd.DataFrame([_case_row(ds) for ds in datasets]).set_index(list(PARAMETERS))
    dup = frame.index[frame.index.duplicated()]
    if len(dup):
        raise ValueError(f"aggregate_validation: parameter set {tuple(dup[0])} occurs more than once")
    out = frame.sort_index().to_xarray()
    for name, (units, long_name) in SCALARS.items():
        out[name].attrs = {"units": units, "long_name": long_name}
    out["n_nodes"].attrs = {"units": "1", "long_name": "number of icosphere nodes"}
    out["eta_b_ratio"].attrs = {"units": "1", "long_name": "bulk to shear viscosity ratio eta_b/eta_s"}
    out["method"].attrs = {"long_name": "discretisation method"}
    out["mode"].attrs = {"long_name": "fixed (v^n = 0) or deformable sphere"}
    out["fit"].attrs = {"long_name": "local surface fit: d<degree>r<rings> (d2r1 = quadratic 1-ring)"}
    out["reference_neighbour"].attrs = {"units": "1", "long_name": "index of the 1-ring neighbour fixing the local frames"}
    out.attrs = dict(Conventions="CF-1.11", title="cortex sphere validation sweep",
                     **_common_attrs(datasets, paths), n_runs=len(paths), created=creation_date(), nondeterministic=NONDETERMINISTIC)
    return out


# --------------------------------------------------------------------------- convergence


def _fitted_order(h, e2) -> float:
    """Slope of log E2 against log h over the finite, positive points (NaN if fewer than 2)."""
    h, e2 = np.asarray(h, dtype=float), np.asarray(e2, dtype=float)
    ok = np.isfinite(h) & np.isfinite(e2) & (h > 0) & (e2 > 0)
    if np.count_nonzero(ok) < 2:
        return math.nan
    return float(np.polyfit(np.log(h[ok]), np.log(e2[ok]), 1)[0])


def convergence_table(ds) -> list[dict]:
    """Fitted orders of convergence per combination of the swept parameters other than N.

    Parameters
    ----------
    ds : an aggregated Dataset (:func:`aggregate_validation`).

    Returns one dict per (method, mode, eta_b_ratio, fit, reference_neighbour) that has results,
    with those keys, ``order`` (slope of log E2 vs log mean edge length over the sizes run; NaN
    with fewer than 2 sizes), ``order_inf`` (the same for E_inf), ``n_sizes``, ``sizes``
    (space-separated N), ``E2_coarsest`` and ``E2_finest``.
    """
    import itertools

    others = [name for name in PARAMETERS if name != "n_nodes" and name in ds.dims]
    rows = []
    for values in itertools.product(*(ds[name].values for name in others)):
        key = dict(zip(others, values))
        cell = ds.sel(key)
        ok = np.isfinite(cell["E2"].values)
        sizes = cell["n_nodes"].values[ok]
        if sizes.size == 0:
            continue
        e2, h = cell["E2"].values[ok], cell["mean_edge_length"].values[ok]
        row = {name: _plain(value) for name, value in key.items()}
        row.update(order=_fitted_order(h, e2), order_inf=_fitted_order(h, cell["Einf"].values[ok]),
                   n_sizes=int(sizes.size), sizes=" ".join(str(int(n)) for n in sizes),
                   E2_coarsest=float(e2[0]), E2_finest=float(e2[-1]))
        rows.append(row)
    return rows


def _plain(value):
    """A numpy scalar as a plain Python str / int / float."""
    return np.asarray(value).item()


def write_convergence_csv(rows: list[dict], path) -> None:
    """Write :func:`convergence_table` rows as CSV, atomically."""
    fields = ["method", "mode", "eta_b_ratio", "fit", "reference_neighbour", "order", "order_inf",
              "n_sizes", "sizes", "E2_coarsest", "E2_finest"]
    with atomic_output(path) as tmp, open(tmp, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})


# --------------------------------------------------------------------------- viscosity-ratio map

#: Variables of :func:`viscosity_ratio_map`: name -> (units, long_name).
RATIO_MAP_VARIABLES = {
    **{name: SCALARS[name] for name in ("E2", "Einf", "residual")},
    "constraint_residual": ("R^3/t_a", "largest constraint residual"),
    "solve_time": ("s", "wall time of the constrained sparse solve"),
    "formulation": ("", "bulk formulation used (direct | mixed)"),
    "status": ("", "ok | warned (outside the measured usable range) | failed (no solution)"),
    "reason": ("", "the solve_flow warning or the failure message ('' when ok)"),
}


def viscosity_ratio_map(sizes=(642, 2562), ratios=VISCOSITY_RATIOS, modes=MODES, bulks=("auto",),
                        method: str = "collocation", seed: int = 1, eta_cb: float = 0.0,
                        kind: str = "icosphere"):
    """E2 and E∞ of the sphere validation case against η_b/η_s, N, mode and bulk formulation.

    One :func:`cortex.solve_flow` per cell on the sphere of the validation sweep (ζ = 1 + the
    l = 2..4 mixture ``seed``, η_s = 1, exact flow of :func:`cortex.exact.sphere_test_case`).

    Parameters
    ----------
    sizes : node counts (icosphere: 10·4^k + 2).
    ratios : η_b/η_s > 0.
    modes : subset of :data:`MODES`.
    bulks : subset of :data:`cortex.assembly.BULK_FORMULATIONS` ("auto", "direct", "mixed").
    method, seed, eta_cb : as in :func:`validate_case`.
    kind : "icosphere" or "irregular" (:func:`cortex.mesh.irregular_sphere` with seed 0).

    Returns
    -------
    xarray.Dataset with coordinates ``n_nodes``, ``mode``, ``bulk``, ``eta_b_ratio`` and the
    variables of :data:`RATIO_MAP_VARIABLES` (``formulation``, ``status``, ``reason`` strings:
    a cell outside the measured usable range has status "warned" and the warning of
    :func:`cortex.flow.bulk_accuracy_warning` as reason; a failed solve has status "failed",
    NaN errors and the error message), plus ``mean_edge_length`` (n_nodes).

    >>> ds = viscosity_ratio_map(sizes=(42,), ratios=(1.0, 1e3), modes=("deformable",))
    >>> [str(s) for s in ds["status"].sel(mode="deformable", bulk="auto").values[0]]
    ['ok', 'warned']
    """
    import warnings

    import xarray as xr

    from cortex import __version__, exact
    from cortex.assembly import BULK_FORMULATIONS, MIXED_BULK_RATIO, bulk_formulation
    from cortex.fit import Geometry
    from cortex.flow import USABLE_RATIO, solve_flow
    from cortex.mesh import icosphere, irregular_sphere
    from cortex.solve import METHODS

    meshes = {"icosphere": icosphere, "irregular": lambda n: irregular_sphere(n, seed=0)}
    if kind not in meshes:
        raise ValueError(f"kind must be one of {tuple(meshes)}, got {kind!r}")
    sizes = [checks.integer("sizes", n, 4) for n in np.atleast_1d(sizes).tolist()]
    ratios = [checks.positive("ratios", r) for r in np.atleast_1d(ratios).tolist()]
    modes, bulks = list(modes), list(bulks)
    for name, values, allowed in (("modes", modes, MODES), ("bulks", bulks, BULK_FORMULATIONS)):
        bad = [v for v in values if v not in allowed]
        if bad or not values:
            raise ValueError(f"{name} must be a non-empty subset of {allowed}, got {values!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    seed = checks.integer("seed", seed, 0)
    eta_cb = checks.nonnegative("eta_cb", eta_cb)

    shape = (len(sizes), len(modes), len(bulks), len(ratios))
    num = {k: np.full(shape, np.nan) for k in ("E2", "Einf", "residual", "constraint_residual", "solve_time")}
    text = {k: np.full(shape, "", dtype=object) for k in ("formulation", "status", "reason")}
    edge = np.zeros(len(sizes))
    for i, n in enumerate(sizes):
        mesh = meshes[kind](n)
        geo = Geometry(mesh)
        edge[i] = mesh.mean_edge_length
        for j, mode in enumerate(modes):
            fixed = mode == "fixed"
            for k, bulk in enumerate(bulks):
                for m, ratio in enumerate(ratios):
                    cell = (i, j, k, m)
                    eta_b = ratio * ETA_S
                    text["formulation"][cell] = bulk_formulation(ETA_S, eta_b, bulk)
                    zeta, v_exact, _ = exact.sphere_test_case(
                        mesh.points, fixed, ETA_S, eta_b, eta_cb, seed, ZETA0, L_VALUES)
                    with warnings.catch_warnings(record=True) as caught:
                        warnings.simplefilter("always")
                        try:
                            flow = solve_flow(mesh, zeta, eta_s=ETA_S, eta_b=eta_b, eta_cb=eta_cb,
                                              fixed_shape=fixed, method=method, geometry=geo, bulk=bulk)
                        except np.linalg.LinAlgError as exc:  # includes cortex.solve.SingularSystem
                            text["status"][cell], text["reason"][cell] = "failed", str(exc)
                            continue
                    num["E2"][cell], num["Einf"][cell] = exact.error_norms(
                        flow.velocity, v_exact, mesh.node_areas)
                    num["residual"][cell] = flow.residual
                    num["constraint_residual"][cell] = flow.info["constraint_residual"]
                    num["solve_time"][cell] = flow.timings["solve"]
                    messages = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
                    text["status"][cell] = "warned" if messages else "ok"
                    text["reason"][cell] = "; ".join(messages)
    dims = ("n_nodes", "mode", "bulk", "eta_b_ratio")
    data = {}
    for name, (units, long_name) in RATIO_MAP_VARIABLES.items():
        values = num[name] if name in num else text[name].astype(str)
        attrs = {"long_name": long_name} | ({"units": units} if units else {})
        data[name] = xr.Variable(dims, values, attrs=attrs)
    data["mean_edge_length"] = xr.Variable(("n_nodes",), edge, attrs={"units": "R", "long_name": "mean edge length"})
    coords = {"n_nodes": sizes, "mode": modes, "bulk": bulks, "eta_b_ratio": ratios}
    attrs = dict(
        Conventions="CF-1.11", title=f"cortex sphere validation ({kind}): E2 against eta_b/eta_s",
        method=method, seed=seed, eta_s=ETA_S, eta_cb=eta_cb, zeta0=ZETA0, l_values=list(L_VALUES),
        radius=1.0, mixed_bulk_ratio=MIXED_BULK_RATIO, usable_ratio=USABLE_RATIO, mesh_kind=kind,
        cortex_version=__version__, created=creation_date(), nondeterministic=NONDETERMINISTIC,
    )
    return xr.Dataset(data, coords=coords, attrs=attrs)
