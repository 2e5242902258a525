"""Figures of the pipeline (matplotlib, non-interactive Agg backend; files written atomically).

Every figure has axes with units (lengths in R, times in t_a = η_s/ζ0, wall times in s), a
legend and a title; the captions of the Snakemake report are in workflow/report/.
"""

from __future__ import annotations

import math

import numpy as np

from cortex.io import atomic_output

__all__ = ["plot_convergence", "plot_reference_neighbour", "plot_accuracy_speed",
           "plot_furrow_radius", "plot_meridians", "plot_stability_map", "plot_viscosity_ratio", "plot_scaling",
           "plot_reachable_depth"]


def _figure(**kwargs):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(**kwargs)


def _null_formatter():
    from matplotlib.ticker import NullFormatter

    return NullFormatter()


def _save(fig, path, dpi):
    import matplotlib.pyplot as plt

    path = str(path)
    fmt = path.rsplit(".", 1)[-1] if "." in path else "png"
    with atomic_output(path) as tmp:
        fig.savefig(tmp, format=fmt, dpi=dpi)
    plt.close(fig)
    return path


def _series_label(row, skip=()):
    parts = []
    for key, fmt in (("method", "{}"), ("fit", "fit {}"), ("mode", "{}"),
                     ("eta_b_ratio", "$\\eta_b/\\eta_s$={:g}"), ("reference_neighbour", "ref. {}")):
        if key in row and key not in skip:
            parts.append(fmt.format(row[key]))
    return ", ".join(parts)


def _varying(rows, keys):
    """The keys whose value differs between rows (the others go into the title)."""
    return [k for k in keys if len({r[k] for r in rows}) > 1]


def plot_convergence(ds, path, dpi: int = 150):
    """Log-log E_2 and E_∞ against mean edge length, one line per swept combination.

    Parameters
    ----------
    ds : aggregated validation Dataset (:func:`cortex.validation.aggregate_validation`).
    path : output image file (format from its suffix, e.g. ``.png``); parents are created.

    One column per mode (fixed, deformable), rows E_2 and E_∞; colours by method and fit,
    markers by η_b/η_s; the fitted orders (:func:`cortex.validation.convergence_table`) are in
    the legend and a slope-2 reference line is drawn. Returns ``path``.
    """
    from cortex.validation import convergence_table

    rows = convergence_table(ds)
    modes = list(dict.fromkeys(r["mode"] for r in rows))
    fig, axes = _figure(nrows=2, ncols=len(modes), figsize=(8.2 * len(modes), 8.0),
                        layout="constrained", squeeze=False, sharex=True)
    groups = list(dict.fromkeys((r["method"], r["fit"]) for r in rows))
    colours = {g: f"C{i % 10}" for i, g in enumerate(groups)}
    ratios = sorted({r["eta_b_ratio"] for r in rows})
    markers = {q: m for q, m in zip(ratios, "osD^v<>p*h")}
    label_keys = _varying(rows, ("method", "fit", "eta_b_ratio", "reference_neighbour"))
    for col, mode in enumerate(modes):
        for row in (r for r in rows if r["mode"] == mode):
            sel = {k: row[k] for k in ("method", "mode", "eta_b_ratio", "fit", "reference_neighbour")
                   if k in ds.dims}
            cell = ds.sel(sel)
            ok = np.isfinite(cell["E2"].values)
            h = cell["mean_edge_length"].values[ok]
            style = dict(color=colours[(row["method"], row["fit"])],
                         marker=markers[row["eta_b_ratio"]], ms=5, lw=1.2,
                         ls="--" if row["method"] == "least-squares" else "-")
            name = _series_label({k: row[k] for k in label_keys}) or "all cases"
            axes[0, col].loglog(h, cell["E2"].values[ok], label=f"{name}: order {row['order']:.2f}", **style)
            axes[1, col].loglog(h, cell["Einf"].values[ok], label=f"{name}: order {row['order_inf']:.2f}", **style)
        for r, quantity in enumerate(("$E_2$ (relative L2 velocity error)", "$E_\\infty$ (relative max. velocity error)")):
            ax = axes[r, col]
            _slope_reference(ax, ds.sel(mode=mode), "E2" if r == 0 else "Einf")
            ax.set_ylabel(quantity)
            ax.set_title(f"{mode} sphere: {'E_2' if r == 0 else 'E_inf'}")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize="x-small", ncol=1, loc="center left", bbox_to_anchor=(1.01, 0.5))
        axes[1, col].set_xlabel("mean edge length  [R]")
    fixed = [f"{k} {ds[k].values[0]}" for k in ("method", "fit", "reference_neighbour")
             if k in ds.dims and ds.sizes[k] == 1]
    fig.suptitle("sphere validation: convergence of the 3D solver against the exact flow"
                 + (f" ({', '.join(fixed)})" if fixed else ""))
    return _save(fig, path, dpi)


def _slope_reference(ax, ds, name="E2"):
    """A dotted h² line, half a factor below the lowest point at the smallest h, for the eye."""
    h, e2 = np.broadcast_arrays(ds["mean_edge_length"].values, ds[name].values)
    ok = np.isfinite(h) & np.isfinite(e2)
    if np.count_nonzero(ok) < 2:
        return
    h_all = np.unique(h[ok])
    if h_all.size < 2:
        return
    anchor = 0.5 * np.nanmin(np.where(h == h_all[0], e2, np.nan))
    ax.loglog(h_all, anchor * (h_all / h_all[0]) ** 2, "k:", lw=1, label="slope 2")


def plot_reference_neighbour(ds, path, dpi: int = 150):
    """E_2 against the reference-neighbour index (the seed's Figure S1 question).

    Parameters
    ----------
    ds : aggregated validation Dataset of a grid over ``reference_neighbour``.
    path : output image file.

    One line per (N, mode, method, fit, η_b/η_s): the error should not depend on which
    1-ring neighbour fixes the local frames. Returns ``path``.
    """
    import itertools

    fig, ax = _figure(figsize=(6.4, 4.6), layout="constrained")
    others = [k for k in ("n_nodes", "method", "mode", "eta_b_ratio", "fit") if k in ds.dims]
    varying = [k for k in others if ds.sizes[k] > 1] or ["n_nodes"]
    for values in itertools.product(*(ds[k].values for k in others)):
        key = dict(zip(others, values))
        cell = ds.sel(key)
        ok = np.isfinite(cell["E2"].values)
        if not ok.any():
            continue
        label = ", ".join(f"N={key[k]}" if k == "n_nodes" else _series_label({k: key[k]}) for k in varying)
        ax.semilogy(cell["reference_neighbour"].values[ok], cell["E2"].values[ok], "o-", label=label)
    lo, hi = ax.dataLim.y0, ax.dataLim.y1
    if np.isfinite(lo) and lo > 0 and hi / lo < 3:  # nearly equal errors: show a decade around them
        ax.set_ylim(lo / 3, hi * 3)
    ax.set_xlabel("reference-neighbour index (1-ring neighbour that fixes each local frame)")
    ax.set_ylabel("$E_2$ (relative L2 velocity error)")
    ax.set_title("error against the reference neighbour (seed Fig. S1)")
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="x-small")
    return _save(fig, path, dpi)


def _pareto_line(ax, cost, error, label="Pareto front", ls="-"):
    """Circle the points of the Pareto front and join them by the staircase they bound."""
    from cortex.summary import pareto_front

    cost, error = np.asarray(cost, dtype=float), np.asarray(error, dtype=float)
    front = pareto_front(cost, error)
    if front.any():
        order = np.argsort(cost[front])
        ax.plot(cost[front][order], error[front][order], color="k", ls=ls, lw=2.5, alpha=0.35, zorder=0,
                drawstyle="steps-post", label=label)
        ax.scatter(cost[front], error[front], s=140, facecolors="none", edgecolors="k", lw=1.2, zorder=3)
    return front


def plot_accuracy_speed(validation, accuracy, path, time: float | None = None, dpi: int = 150):
    """Error against wall time, one marker per run, the Pareto front highlighted.

    Parameters
    ----------
    validation : aggregated validation Dataset (sphere question: E_2 against the wall time of
        geometry + assembly + solve, every method, fit and resolution), or None.
    accuracy : :func:`cortex.summary.accuracy_table` (a DataFrame, or the path of its CSV):
        the furrow question, |R_f(t)/R_ref(t) − 1| against the run's wall time, 3D and
        axisymmetric runs at every resolution, time step and integrator.
    path : output image file.
    time : the comparison time of ``accuracy`` [t_a] (for the axis label).

    Returns ``path``.
    """
    import pandas as pd

    panels = int(validation is not None) + int(accuracy is not None)
    fig, axes = _figure(ncols=max(panels, 1), figsize=(6.2 * max(panels, 1), 4.8),
                        layout="constrained", squeeze=False)
    axes = list(axes[0])
    if validation is not None:
        ax = axes.pop(0)
        frame = validation[["E2", "geometry_time", "assembly_time", "solve_time"]].to_dataframe().dropna()
        frame = frame.reset_index()
        frame["wall"] = frame["geometry_time"] + frame["assembly_time"] + frame["solve_time"]
        groups = frame.groupby(["method", "fit", "mode"], sort=True)
        for i, ((method, fit, mode), part) in enumerate(groups):
            sizes = 12 + 40 * np.log10(part["n_nodes"] / part["n_nodes"].min() * 10) / 2
            ax.scatter(part["wall"], part["E2"], s=sizes, color=f"C{i % 10}",
                       marker="o" if mode == "fixed" else "s", alpha=0.8,
                       label=f"{method}, fit {fit}, {mode}")
        for mode, part in frame.groupby("mode"):  # the two modes are different questions
            _pareto_line(ax, part["wall"], part["E2"], label=f"Pareto front ({mode})",
                         ls="-" if mode == "fixed" else "--")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time of one solve (geometry + assembly + solve)  [s]")
        ax.set_ylabel("$E_2$ (relative L2 velocity error)")
        ax.set_title("sphere: error against wall time (marker size: N)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="xx-small")
    if accuracy is not None:
        ax = axes.pop(0)
        table = pd.read_csv(accuracy) if isinstance(accuracy, (str, bytes)) or hasattr(accuracy, "__fspath__") else accuracy
        table = table[np.isfinite(table["error"].astype(float)) & (table["error"].astype(float) > 0)]
        for i, ((model, integrator), part) in enumerate(table.groupby(["model", "integrator"], sort=True)):
            ax.scatter(part["wall_time"], part["error"], s=45, color=f"C{i % 10}",
                       marker="o" if model == "3d" else "^", label=f"{model}, {integrator}")
            for k, (_, row) in enumerate(part.iterrows()):
                res = f"N={int(row['n_nodes'])}" if model == "3d" else f"{int(row['n_intervals'])} int."
                ax.annotate(f"{res}, Δt={row['dt']:g}", (row["wall_time"], row["error"]),
                            fontsize=6, xytext=(4, 4 - 9 * (k % 3)), textcoords="offset points")
        _pareto_line(ax, table["wall_time"], table["error"])
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time of the run  [s]")
        when = f" at t = {time:g} $t_a$" if time is not None else ""
        ax.set_ylabel(f"relative furrow-radius error{when}")
        ax.set_title("furrow: error against the reference run")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="x-small")
    return _save(fig, path, dpi)


def _run_label(params):
    if params["model"] == "3d":
        res = f"3D N={params['n_nodes']}"
    else:
        res = f"1D {params['n_intervals']} intervals"
    return f"{res}, Δt={params['dt']:g}, {params['integrator']}"


def plot_furrow_radius(runs, path, dpi: int = 150):
    """Furrow radius over time, 3D against 1D, small multiples over η_b/η_s × ζ̂.

    Parameters
    ----------
    runs : iterable of trajectory Datasets (:func:`cortex.simulate`).
    path : output image file.

    Rows: η_b/η_s; columns: ζ̂; 3D runs solid, axisymmetric runs dashed; a run that ended
    unstable or failed is marked with a cross at its last time. Returns ``path``.
    """
    from cortex.summary import run_parameters

    runs = [(run_parameters(ds), ds) for ds in runs]
    if not runs:
        raise ValueError("plot_furrow_radius: no runs")
    ratios = sorted({p["eta_b_ratio"] for p, _ in runs})
    hats = sorted({p["zeta_hat"] for p, _ in runs})
    fig, axes = _figure(nrows=len(ratios), ncols=len(hats), figsize=(3.6 * len(hats) + 1.0, 2.8 * len(ratios) + 0.8),
                        layout="constrained", squeeze=False, sharex=True, sharey=True)
    labels = sorted({_run_label(p) for p, _ in runs})
    colours = {label: f"C{i % 10}" for i, label in enumerate(labels)}
    for params, ds in runs:
        ax = axes[ratios.index(params["eta_b_ratio"]), hats.index(params["zeta_hat"])]
        label = _run_label(params)
        style = "-" if params["model"] == "3d" else "--"
        t, r = ds["time"].values, ds["furrow_radius"].values
        ax.plot(t, r, style, color=colours[label], label=label, lw=1.4)
        if ds.attrs.get("status") in ("unstable", "failed") and t.size:
            ax.plot(t[-1], r[-1], "x", color=colours[label], ms=8, mew=2)
    for i, q in enumerate(ratios):
        for j, zh in enumerate(hats):
            ax = axes[i, j]
            ax.set_title(f"$\\eta_b/\\eta_s$ = {q:g},  $\\hat\\zeta$ = {zh:g}", fontsize="small")
            ax.grid(True, alpha=0.3)
            if i == len(ratios) - 1:
                ax.set_xlabel("time  [$t_a = \\eta_s/\\zeta_0$]")
            if j == 0:
                ax.set_ylabel("furrow radius  [R]")
    _figure_legend(fig, axes, max_columns=3)
    fig.suptitle("furrow radius over time: 3D (solid) against axisymmetric (dashed); x: unstable run")
    return _save(fig, path, dpi)


def _outline(ds, params, frame):
    """(r, z) of the shape at a frame: the 1D meridian, or every 3D node's distance from the
    division axis through the centroid and its coordinate along the axis."""
    if params["model"] != "3d":
        return ds["x"].values[frame], ds["z"].values[frame]
    from cortex.summary import run_config

    axis = np.asarray((run_config(ds).get("active") or {}).get("axis") or (0.0, 0.0, 1.0), dtype=float)
    axis = axis / np.linalg.norm(axis)
    x = ds["position"].values[frame]
    x = x - x.mean(axis=0)
    z = x @ axis
    r = np.linalg.norm(x - z[:, None] * axis, axis=1)
    return r, z


def plot_meridians(runs, times, path, dpi: int = 150):
    """Meridian outlines at chosen times: one panel per 3D run (its nodes as (r, z) points)
    with the axisymmetric outlines drawn over it; a panel of the 1D runs alone otherwise.

    Parameters
    ----------
    runs : iterable of trajectory Datasets with node fields on ``frame`` (``position`` for 3D,
        ``x``, ``z`` for 1D) at one (η_b/η_s, ζ̂).
    times : times [t_a]; each is drawn at the nearest saved frame, if the run got there.
    path : output image file.

    Returns ``path``.
    """
    from cortex.summary import run_parameters

    runs = [(run_parameters(ds), ds) for ds in runs]
    three = [(p, ds) for p, ds in runs if p["model"] == "3d"]
    one = [(p, ds) for p, ds in runs if p["model"] != "3d"]
    panels = three or [None]
    fig, axes = _figure(ncols=len(panels), figsize=(3.6 * len(panels) + 0.6, 5.4),
                        layout="constrained", squeeze=False, sharey=True)
    colours = {t: f"C{i % 10}" for i, t in enumerate(times)}

    def nearest(ds, t):
        ft = ds["frame_time"].values
        if not ft.size or t > ft[-1] + 1e-9:
            return None
        return int(np.argmin(np.abs(ft - t)))

    for ax, panel in zip(axes[0], panels):
        for t in times:
            if panel is not None:
                p, ds = panel
                k = nearest(ds, t)
                if k is not None:
                    r, z = _outline(ds, p, k)
                    ax.scatter(r, z, s=3, color=colours[t], alpha=0.6,
                               label=f"3D nodes, t = {float(ds['frame_time'][k]):.3g}")
            for p1, ds1 in one[:1]:
                k = nearest(ds1, t)
                if k is not None:
                    r, z = _outline(ds1, p1, k)
                    ax.plot(r, z, "-", color=colours[t], lw=1.2,
                            label=f"1D, t = {float(ds1['frame_time'][k]):.3g}")
        title = _run_label(panel[0]) if panel is not None else (_run_label(one[0][0]) if one else "")
        ax.set_title(title, fontsize="small")
        ax.set_aspect("equal")
        ax.set_xlabel("distance from the division axis  [R]")
        ax.grid(True, alpha=0.3)
    axes[0, 0].set_ylabel("position along the division axis  [R]")
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside lower center", ncol=2, fontsize="x-small", markerscale=3)
    p0 = runs[0][0] if runs else {"eta_b_ratio": math.nan, "zeta_hat": math.nan}
    fig.suptitle(f"meridian outlines ($\\eta_b/\\eta_s$ = {p0['eta_b_ratio']:g}, $\\hat\\zeta$ = {p0['zeta_hat']:g})")
    return _save(fig, path, dpi)


def plot_stability_map(cells, path, dpi: int = 150):
    """The stability map: every trial of every (integrator, η_cb, N) cell over Δt × N, with
    Δt_max, the reason of the failure above it and the linear estimate.

    Parameters
    ----------
    cells : :func:`cortex.stability.gather` Dataset (or the path of its NetCDF file): one panel
        per (η_cb row, integrator column); per N the stable trials (green dots), the unstable ones
        (red crosses; a failed solve: grey squares), Δt_max (green bar) and the reason of the
        failure at Δt_unstable (text); the linear estimate of the explicit-Euler limit on the
        initial shape (black diamond) and on the shape at t_end (open diamond); implicit panels
        show it for reference with the ideal scheme's amplification factor at Δt_unstable.
    path : output image file.

    Returns ``path``.
    """
    if not hasattr(cells, "data_vars"):
        from cortex.io import load_dataset

        cells = load_dataset(cells)
    integrators = sorted(set(cells["integrator"].values.tolist()),
                         key=lambda name: (name != "explicit-euler", name))
    etas = sorted(set(cells["eta_cb"].values.tolist()))
    sizes = sorted({(str(m), int(n)) for m, n in zip(cells["model"].values, cells["resolution"].values)},
                   key=lambda key: (key[0] != "3d", key))
    nrows, ncols = len(etas), len(integrators)
    fig, axes = _figure(nrows=nrows, ncols=ncols, figsize=(max(3.6 * ncols, 7.0), 2.9 * nrows + 1.4),
                        layout="constrained", squeeze=False, sharex=True, sharey=True)
    seen, used = set(), set()

    def mark(ax, x, y, label, **style):
        if len(y) == 0:
            return
        ax.scatter(x, y, label=None if label in seen else label, **style)
        seen.add(label)

    for k in range(cells.sizes["cell"]):
        cell = cells.isel(cell=k)
        where = (etas.index(float(cell["eta_cb"])), integrators.index(str(cell["integrator"].values)))
        used.add(where)
        ax = axes[where]
        x = sizes.index((str(cell["model"].values), int(cell["resolution"])))
        cap = float(cell["dt_cap"]) if "dt_cap" in cell else math.nan
        if math.isfinite(cap):
            ax.hlines(cap, x - 0.3, x + 0.14, color="0.5", lw=1.0, ls="--",
                      label=None if "cap" in seen else "largest trial Δt ($t_{end}$/min_steps)")
            seen.add("cap")
        dt, outcome, status = cell["trial_dt"].values, cell["trial_outcome"].values, cell["trial_status"].values
        ok = np.isfinite(dt)
        good, bad = ok & (outcome == "stable"), ok & (outcome == "unstable")
        failed = bad & (status == "failed")
        mark(ax, np.full(good.sum(), x - 0.08), dt[good], "stable trial", marker="o", color="tab:green", s=22)
        mark(ax, np.full((bad & ~failed).sum(), x - 0.08), dt[bad & ~failed], "unstable trial", marker="X",
             color="tab:red", s=30)
        mark(ax, np.full(failed.sum(), x - 0.08), dt[failed], "failed solve", marker="s", color="0.4", s=22)
        dt_max, dt_bad = float(cell["dt_max"]), float(cell["dt_unstable"])
        if math.isfinite(dt_max):
            ax.hlines(dt_max, x - 0.3, x + 0.14, color="tab:green", lw=2.2,
                      label=None if "dt_max" in seen else "$\\Delta t_{max}$ (largest stable)")
            seen.add("dt_max")
        for name, style, label in (("dt_linear", dict(marker="D", color="k", s=26), "linear estimate (initial shape)"),
                                   ("dt_linear_end", dict(marker="D", facecolor="none", edgecolor="k", s=26),
                                    "linear estimate (shape at $t_{end}$)")):
            value = float(cell[name]) if name in cell else math.nan
            if math.isfinite(value):
                mark(ax, [x + 0.14], [value], label, **style)
        reason = str(cell["cell_reason"].values)
        if math.isfinite(dt_bad):
            reason = reason.replace(" at t = ", "\nt=")
            amp = float(cell["amplification_dt_unstable"]) if "amplification_dt_unstable" in cell else math.nan
            if str(cell["integrator"].values) != "explicit-euler" and math.isfinite(amp):
                reason += f"\n|R|={amp:.2g}"
            ax.annotate(reason, (x + 0.24, dt_bad), fontsize=6, va="center")
        else:
            text = "stable at\nevery trial" + ("\n(to the cap)" if "cap" in reason else "")
            ax.annotate(text, (x + 0.24, np.nanmax(dt)), fontsize=6, va="center")
    for (i, eta), (j, name) in ((a, b) for a in enumerate(etas) for b in enumerate(integrators)):
        ax = axes[i, j]
        if (i, j) not in used:
            ax.text(0.5, 0.5, "no cell", transform=ax.transAxes, ha="center", va="center", color="0.5")
        ax.set_yscale("log")
        ax.set_xticks(range(len(sizes)), [f"N={n}" if m == "3d" else f"1D, {n} int." for m, n in sizes])
        ax.set_xlim(-0.6, len(sizes) - 0.1)
        ax.grid(True, which="both", alpha=0.25)
        ax.set_title(f"{name}, $\\eta_{{cb}}$ = {eta:g} $\\eta_s R^2$", fontsize="small")
        if j == 0:
            ax.set_ylabel("time step Δt  [$t_a$]")
    _figure_legend(fig, axes, max_columns=2 if ncols == 1 else 3)
    t_end = ", ".join(f"{t:g}" for t in sorted(set(cells["t_end"].values.tolist())))
    fig.suptitle(f"stability map of the furrow to t = {t_end} $t_a$: largest stable Δt per cell (bisection)\n"
                 "text: why the first unstable trial failed (reason, time in $t_a$)", fontsize="medium")
    return _save(fig, path, dpi)


def plot_viscosity_ratio(ds, path, dpi: int = 150):
    """E_2 of the sphere validation against η_b/η_s, one panel per mode, a line per N, with the
    measured usable range (:data:`cortex.flow.USABLE_RATIO_MIN` – :data:`cortex.flow.USABLE_RATIO`,
    shaded) and the switch to the mixed bulk formulation (:data:`cortex.assembly.MIXED_BULK_RATIO`).

    Parameters
    ----------
    ds : :func:`cortex.validation.aggregate_validation` or :func:`cortex.validation.viscosity_ratio_map`
        Dataset (or its NetCDF path); the first method, fit and reference neighbour (the "auto"
        bulk formulation) are drawn.
    path : output image file.

    Returns ``path``.
    """
    from cortex.assembly import MIXED_BULK_RATIO
    from cortex.flow import USABLE_RATIO, USABLE_RATIO_MIN

    if not hasattr(ds, "data_vars"):
        from cortex.io import load_dataset

        ds = load_dataset(ds)
    sel = {d: ds[d].values[0] for d in ("method", "fit", "reference_neighbour", "bulk") if d in ds.dims}
    if "bulk" in ds.dims and "auto" in ds["bulk"].values:
        sel["bulk"] = "auto"
    e2 = ds["E2"].sel(sel)
    sel.update({k: ds.attrs[k] for k in ("method",) if k not in sel and k in ds.attrs})
    from cortex.validation import MODES

    modes = sorted((str(m) for m in ds["mode"].values), key=lambda m: MODES.index(m) if m in MODES else len(MODES))
    fig, axes = _figure(ncols=len(modes), figsize=(4.6 * len(modes), 4.2), layout="constrained", squeeze=False,
                        sharey=True)
    ratios = ds["eta_b_ratio"].values
    for ax, mode in zip(axes[0], modes):
        lo = USABLE_RATIO_MIN if mode == "fixed" else ratios.min() / 2
        ax.axvspan(lo, USABLE_RATIO, color="tab:green", alpha=0.12,
                   label="usable range ($E_2 \\leq$ 1e-2 at ~2500 nodes)")
        ax.axvline(MIXED_BULK_RATIO, color="0.5", ls=":", label="mixed bulk formulation above")
        ax.axhline(1e-2, color="0.3", lw=0.8, ls="--")
        for n in e2["n_nodes"].values:
            values = e2.sel(n_nodes=n, mode=mode).values
            ok = np.isfinite(values)
            ax.plot(ratios[ok], values[ok], "o-", label=f"N = {int(n)}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(ratios.min() / 2, ratios.max() * 2)
        ax.set_xlabel("$\\eta_b/\\eta_s$")
        ax.set_title(f"{mode} sphere", fontsize="small")
        ax.grid(True, which="both", alpha=0.25)
    axes[0, 0].set_ylabel("$E_2$ (relative L2 error of the velocity)")
    _figure_legend(fig, axes, max_columns=3)
    label = ", ".join(f"{k} {v}" for k, v in sel.items())
    fig.suptitle(f"sphere validation against the viscosity ratio ({label})", fontsize="medium")
    return _save(fig, path, dpi)


def _figure_legend(fig, axes, max_columns=None) -> None:
    """One legend below the panels with every distinct label of ``axes`` (small multiples)."""
    handles, names = [], []
    for ax in axes.flat:
        for h, n in zip(*ax.get_legend_handles_labels()):
            if n not in names:
                handles.append(h)
                names.append(n)
    ncol = len(names) if max_columns is None else min(max_columns, len(names))
    fig.legend(handles, names, loc="outside lower center", ncol=max(ncol, 1), fontsize="small")


def _scaling_rows(rows):
    """Rows of :func:`cortex.bench.bench_scaling` from a list or its CSV file (numbers as floats)."""
    if isinstance(rows, (str, bytes)) or hasattr(rows, "__fspath__"):
        import csv

        with open(rows, newline="") as fh:
            rows = list(csv.DictReader(fh))
    out = []
    for r in rows:
        out.append({k: (v if k == "load" else float(v)) for k, v in r.items()})
    return sorted(out, key=lambda r: r["n_nodes"])


def plot_scaling(rows, path, dpi: int = 150):
    """Scaling study (:func:`cortex.bench.bench_scaling`): wall and CPU time of a cold deformable
    flow solve and of a warm furrow step against N (log-log, exponents fitted over the three
    largest sizes, :func:`cortex.bench.fit_exponent`), and the peak memory per size.

    ``rows``: the bench rows or the CSV of ``cortex bench scaling --csv``.  Returns ``path``.
    """
    from cortex.bench import fit_exponent

    rows = _scaling_rows(rows)
    if not rows:
        raise ValueError("plot_scaling: no rows")
    n = [r["n_nodes"] for r in rows]
    n_min = n[-3] if len(n) >= 3 else n[0]
    fig, (ax_t, ax_m) = _figure(ncols=2, figsize=(10, 4))
    for key, label, style, colour in (("flow_s", "cold flow solve", "o-", "C0"),
                                      ("flow_cpu_s", "cold flow solve, CPU (all threads)", "o--", "C0"),
                                      ("step_s", "warm furrow step", "s-", "C1"),
                                      ("step_cpu_s", "warm furrow step, CPU (all threads)", "s--", "C1")):
        exponent = fit_exponent(rows, key, n_min=n_min) if len(n) > 1 else float("nan")
        ax_t.loglog(n, [r[key] for r in rows], style, color=colour, label=f"{label}: $N^{{{exponent:.2f}}}$")
    ax_t.set_xlabel("nodes N")
    ax_t.set_ylabel("wall time [s]")
    ax_t.set_title(f"time per solve and per step (exponents from N ≥ {int(n_min)})", fontsize=9)
    ax_t.legend(fontsize=8)
    ax_t.grid(True, which="both", alpha=0.3)
    ax_m.loglog(n, [r["rss_peak_mib"] for r in rows], "o-", color="C2", label="peak resident memory")
    ax_m.axhline(2048, color="grey", ls=":", label="2 GiB")
    ax_m.set_xlabel("nodes N")
    ax_m.set_ylabel("memory [MiB]")
    ax_m.set_title("peak memory of one size's process", fontsize=9)
    ax_m.legend(fontsize=8)
    ax_m.grid(True, which="both", alpha=0.3)
    for ax in (ax_t, ax_m):
        ax.set_xticks(n)
        ax.set_xticklabels([str(int(v)) for v in n])
        ax.xaxis.set_minor_formatter(_null_formatter())
    loads = sorted({str(r.get("load", "?")) for r in rows})
    fig.suptitle(f"cortex bench scaling: furrow, ζ̂ = 9 (machine load {', '.join(loads)})", fontsize=10)
    fig.tight_layout()
    return _save(fig, path, dpi)


def plot_reachable_depth(runs, path, dpi: int = 150, reference=None):
    """Reachable furrow depth: the furrow radius against time of every depth run (one panel per
    N; colour: integrator; line style: regularisation, solid none; thick lines the fits of degree
    > 2 when the runs have several fits; a marker where each run
    ended, labelled by its reason unless t_end), the axisymmetric ``reference`` run in black.

    ``runs``: trajectory paths or Datasets; returns the table of :func:`cortex.depth.reachable_depth`.
    """
    from cortex.depth import furrow_curve, load_run, reachable_depth

    datasets = [load_run(r) for r in runs]
    ref = load_run(reference) if reference is not None else None
    table = reachable_depth(datasets, ref)
    sizes = sorted(set(int(n) for n in table.n_nodes.values))
    integrators = sorted(set(str(i) for i in table.integrator.values))
    colours = {name: f"C{i}" for i, name in enumerate(integrators)}
    several_fits = len(set(str(f) for f in table.fit.values)) > 1
    fig, axes = _figure(ncols=len(sizes), figsize=(5.2 * len(sizes), 4.2), squeeze=False, sharey=True)
    for ax, n in zip(axes[0], sizes):
        for i, ds in enumerate(datasets):
            row = table.isel(run=i)
            if int(row.n_nodes) != n:
                continue
            t, r = furrow_curve(ds)
            reg, integrator = str(row.regularisation.values), str(row.integrator.values)
            style = {"none": "-", "laplacian": "--", "isotropic": ":"}.get(reg, "-.")
            fit = f", {str(row.fit.values).removesuffix(' collocation')}" if several_fits else ""
            ax.plot(t, r, style, color=colours[integrator], lw=2.0 if fit and "quadratic" not in fit else 1.2,
                    label=f"{integrator} dt={float(row.dt):g}, {reg}{fit}")
            ax.plot(t[-1], r[-1], "x" if str(row.status.values) in ("unstable", "failed") else "o",
                    color=colours[integrator])
            if str(row.reason.values) != "t_end":
                ax.annotate(str(row.reason.values), (t[-1], r[-1]), fontsize=7, xytext=(3, 3), textcoords="offset points")
        if ref is not None:
            t1, r1 = furrow_curve(ref)
            ax.plot(t1, r1, "-", color="k", lw=1.2, label=f"axisymmetric reference ({ref.attrs.get('integrator', '1D')})")
        ax.axhline(0.1, color="0.6", lw=0.8, ls=":")
        ax.set_title(f"N = {n}")
        ax.set_xlabel("t [t_a]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel("furrow radius [R]")
    fig.suptitle("Reachable furrow depth (x: unstable/failed, o: completed or stopped)", fontsize=10)
    fig.tight_layout()
    _save(fig, path, dpi)
    return table
