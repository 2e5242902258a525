"""The 3D furrow against the axisymmetric reference (MODEL.md §6): furrow radius side by side.

:func:`furrow_vs_axisym` runs (or takes) a 3D furrow trajectory and the 1D one with the same
physics and returns both furrow-radius curves on the 3D model's time axis with their relative
difference; it is what the tests and the pipeline's furrow comparison use.

The 1D curve is interpolated onto the 3D step times with a cubic spline of the 1D steps (run
with every step saved, so the interpolation error is far below the 3D discretisation error).
"""

from __future__ import annotations

import warnings

import numpy as np

from cortex import trajectory

trajectory.describe("furrow_radius_3d", "furrow radius of the 3D (triangulated surface) model in units of R", "1")
trajectory.describe("furrow_radius_1d", "furrow radius of the axisymmetric reference model, interpolated onto "
                    "the 3D times, in units of R", "1")
trajectory.describe("relative_difference", "furrow_radius_3d / furrow_radius_1d - 1", "1")


def run_axisym(zeta_hat: float, eta_b: float, *, t_end: float, dt: float = 1e-3, zeta0: float = 1.0,
               sigma: float = 10.0, p: float = 2.0, eta_s: float = 1.0, eta_cb: float = 1e-6,
               integrator: str = "rosenbrock2"):
    """The axisymmetric furrow (``cortex.axisym.simulate``) with every step saved.

    ``integrator``: rosenbrock2 (default; second order, 1.4e-6 from the dt -> 0 limit at dt = 1e-3,
    3.5e-5 at 2.5e-3, stable to dt = 0.02) or explicit-euler (the paper's rule: 1.3e-3 at
    dt = 1e-3, unstable from dt ~ 2e-3).
    """
    from cortex import axisym

    return axisym.simulate(zeta_hat=zeta_hat, p=p, sigma=sigma, zeta0=zeta0, eta_s=eta_s, eta_b=eta_b,
                           eta_cb=eta_cb, dt=dt, t_end=t_end, furrow_stop=0.0, save_every=1, integrator=integrator)


def run_3d(zeta_hat: float, eta_b: float, *, n_nodes: int = 642, dt: float = 2e-3, t_end: float = 0.5,
           config: dict | None = None):
    """The 3D furrow through :func:`cortex.simulate` (``config`` adds/overrides keys)."""
    import cortex

    cfg = {"scene": "furrow", "mesh": {"n_nodes": int(n_nodes)},
           "physics": {"eta_b": float(eta_b)}, "active": {"zeta_hat": float(zeta_hat)},
           "time": {"dt": float(dt), "t_end": float(t_end), "furrow_stop": 0.0, "save_every": 10 ** 6}}
    for section, values in (config or {}).items():
        if isinstance(values, dict):
            cfg.setdefault(section, {}).update(values)
        else:
            cfg[section] = values
    return cortex.simulate(cfg)


def furrow_vs_axisym(zeta_hat: float = 9.0, eta_b: float = 1.0, *, n_nodes: int = 642, dt: float = 2e-3,
                     t_end: float = 0.5, dt_1d: float = 1e-3, ds3d=None, ds1d=None, config: dict | None = None):
    """3D and 1D furrow radius over time as one Dataset.

    Parameters
    ----------
    zeta_hat, eta_b : ring amplitude [ζ_0] and bulk viscosity [η_s] (η_s = 1, σ = 10, p = 2, ζ_0 = 1).
    n_nodes, dt, t_end : the 3D run (icosphere size, step [t_a], end [t_a]); ``config``: more keys.
    dt_1d : the 1D step [t_a] (its time error at 1e-3 is ~1e-4 relative; at η_b/η_s = 0.5 and
        ζ̂ = 9 the 1D solve fails with 2e-3).  A 1D run that ends before the 3D one gives a
        RuntimeWarning and the comparison up to its end (see ``status_1d``, ``final_time``).
    ds3d, ds1d : trajectories already computed (then not run); ds1d needs ``furrow_radius(time)``.

    Returns
    -------
    xarray.Dataset on ``time`` (the 3D steps within the 1D run): ``furrow_radius_3d``,
    ``furrow_radius_1d``, ``relative_difference``; attributes ``zeta_hat``, ``eta_b``, ``n_nodes``,
    ``dt``, ``dt_1d``, ``status_3d``, ``status_1d``, ``max_abs_relative_difference`` and
    ``final_relative_difference`` (at the last common time ``final_time``).
    """
    import xarray as xr
    from scipy.interpolate import CubicSpline

    if ds3d is None:
        ds3d = run_3d(zeta_hat, eta_b, n_nodes=n_nodes, dt=dt, t_end=t_end, config=config)
    if ds1d is None:
        ds1d = run_axisym(zeta_hat, eta_b, t_end=float(ds3d["time"].values[-1]), dt=dt_1d)
    t3, r3 = ds3d["time"].values, ds3d["furrow_radius"].values
    t1, r1 = ds1d["time"].values, ds1d["furrow_radius"].values
    if t1.size < 2:
        raise ValueError("furrow_vs_axisym: the 1D trajectory has fewer than 2 steps")
    if t1[-1] < t3[-1] - 1e-9:
        warnings.warn(f"furrow_vs_axisym: the 1D run ended at t = {t1[-1]:.6g} before the 3D run "
                      f"(t = {t3[-1]:.6g}; 1D status: {ds1d.attrs.get('status', '?')}); compared up to there",
                      RuntimeWarning, stacklevel=2)
    keep = (t3 >= t1[0] - 1e-12) & (t3 <= t1[-1] + 1e-12) & np.isfinite(r3)
    t3, r3 = t3[keep], r3[keep]
    r1i = CubicSpline(t1, r1)(t3) if t1.size >= 4 else np.interp(t3, t1, r1)
    rel = r3 / r1i - 1.0
    attrs = dict(zeta_hat=float(zeta_hat), eta_b=float(eta_b),
                 n_nodes=int(ds3d.attrs.get("n_nodes", n_nodes)), dt=float(ds3d.attrs.get("time_dt", dt)),
                 dt_1d=float(np.median(np.diff(t1))), status_3d=str(ds3d.attrs.get("status", "?")),
                 status_1d=str(ds1d.attrs.get("status", "?")).split(":")[0],
                 max_abs_relative_difference=float(np.max(np.abs(rel))) if rel.size else float("nan"),
                 final_relative_difference=float(rel[-1]) if rel.size else float("nan"),
                 final_time=float(t3[-1]) if t3.size else float("nan"),
                 Conventions=trajectory.CONVENTIONS.split()[0],
                 title="3D furrow radius against the axisymmetric reference")
    ds = xr.Dataset({"furrow_radius_3d": ("time", r3), "furrow_radius_1d": ("time", r1i),
                     "relative_difference": ("time", rel)}, coords={"time": ("time", t3)}, attrs=attrs)
    for name in ds.variables:
        long_name, units = trajectory.VARIABLES.get(name, (name, "1"))
        ds[name].attrs.update(long_name=long_name, units=units)
    return ds


def error_table(zeta_hats=(3.0, 9.0), eta_bs=(0.5, 1.0, 2.0), n_nodes=(642,), *, dt=None, t_end: float = 0.5,
                times=(0.1, 0.2, 0.3, 0.4, 0.5), dt_1d: float = 1e-3):
    """Relative 3D−1D furrow-radius differences at ``times`` for every (ζ̂, η_b, N): a list of
    rows (dicts).  ``dt``: {N: Δt}, default 2e-3 at 642, 5e-4 at 2562 (explicit Euler limit)."""
    steps = {162: 4e-3, 642: 2e-3, 2562: 5e-4, 10242: 1.25e-4}
    steps.update(dt or {})
    rows = []
    cache_1d = {}
    for n in n_nodes:
        for zh in zeta_hats:
            for eb in eta_bs:
                if (zh, eb) not in cache_1d:
                    cache_1d[(zh, eb)] = run_axisym(zh, eb, t_end=t_end, dt=dt_1d)
                cmp = furrow_vs_axisym(zh, eb, n_nodes=n, dt=steps[n], t_end=t_end, ds1d=cache_1d[(zh, eb)])
                row = dict(n_nodes=n, zeta_hat=zh, eta_b=eb, dt=steps[n], status=cmp.attrs["status_3d"])
                for t in times:
                    row[f"t={t:g}"] = float(cmp.relative_difference.sel(time=t, method="nearest"))
                rows.append(row)
    return rows


def flow_on_axisym_shape(ds1d, n_nodes: int = 642, *, frame: int = -1, fit_degree: int = 2, fit_rings: int = 1):
    """The 3D flow solver on a shape of an axisymmetric trajectory, against that trajectory's flow.

    The icosphere of ``n_nodes`` is mapped onto the saved meridian of ``frame`` (a node at polar
    angle θ goes to arc length s = 2 L_h θ/π from the lower pole, its azimuth kept), ζ is taken
    from the same meridian, and :func:`cortex.flow.solve_flow` (the physics of the 1D run) is
    compared with the 1D v^n at the nodes.  This isolates the flow solve from the time stepping:
    on a furrowed shape the ingression speed is a small residual of the active and pressure forces.

    Returns a dict: ``vn_3d``, ``vn_1d`` (N,) [R/t_a], ``s`` (N,) [R], ``equator_3d``,
    ``equator_1d`` (the mean v^n of the nodes within 0.05 R of the furrow plane),
    ``relative_l2`` = ‖vn_3d − vn_1d‖ / ‖vn_1d‖, ``time``, ``furrow_radius``.
    """
    from scipy.interpolate import CubicSpline

    from cortex.fit import Geometry
    from cortex.flow import solve_flow
    from cortex.mesh import Mesh, icosphere

    s = ds1d["arc_length"].values[frame]
    spline = {name: CubicSpline(s, ds1d[name].values[frame]) for name in ("x", "z", "zeta", "v_n")}
    sphere = icosphere(int(n_nodes))
    p = sphere.points
    theta = np.arccos(np.clip(-p[:, 2], -1.0, 1.0))  # from the lower pole, as the meridian's arc length
    s_node = s[-1] * theta / np.pi
    phi = np.arctan2(p[:, 1], p[:, 0])
    radius, height = spline["x"](s_node), spline["z"](s_node)
    mesh = Mesh(np.column_stack([radius * np.cos(phi), radius * np.sin(phi), height]), sphere.faces)
    attrs = ds1d.attrs
    flow = solve_flow(mesh, spline["zeta"](s_node), float(attrs.get("physics_eta_s", 1.0)),
                      float(attrs.get("physics_eta_b", 1.0)), float(attrs.get("physics_eta_cb", 1e-6)),
                      geometry=Geometry(mesh, degree=fit_degree, rings=fit_rings))
    vn1 = spline["v_n"](s_node)
    band = np.abs(height) < 0.05
    return dict(vn_3d=flow.normal_velocity, vn_1d=vn1, s=s_node, equator_3d=float(flow.normal_velocity[band].mean()),
                equator_1d=float(vn1[band].mean()),
                relative_l2=float(np.linalg.norm(flow.normal_velocity - vn1) / np.linalg.norm(vn1)),
                time=float(ds1d["frame_time"].values[frame]), furrow_radius=float(radius[band].mean()))
