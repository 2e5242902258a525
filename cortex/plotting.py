"""Figures of the pipeline (matplotlib, non-interactive Agg backend; files written atomically)."""

from __future__ import annotations

import numpy as np

from cortex.io import atomic_output

__all__ = ["plot_convergence"]


def _figure(**kwargs):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(**kwargs)


def plot_convergence(ds, path, dpi: int = 150):
    """Log-log E2 against mean edge length, one line per (method, mode, η_b/η_s).

    Parameters
    ----------
    ds : aggregated validation Dataset (:func:`cortex.validation.aggregate_validation`).
    path : output image file (format from its suffix, e.g. ``.png``); parents are created.

    The fitted order (:func:`cortex.validation.convergence_table`) is shown in the legend and a
    slope-2 reference line is drawn. Returns ``path``.
    """
    import matplotlib.pyplot as plt

    from cortex.validation import convergence_table

    fig, ax = _figure(figsize=(6.4, 4.8), layout="constrained")
    styles = {"fixed": "o-", "deformable": "s--"}
    for row in convergence_table(ds):
        cell = ds.sel({"method": row["method"], "mode": row["mode"], "eta_b_ratio": row["eta_b_ratio"]})
        ok = np.isfinite(cell["E2"].values)
        h, e2 = cell["mean_edge_length"].values[ok], cell["E2"].values[ok]
        label = (f"{row['method']}, {row['mode']}, $\\eta_b/\\eta_s$={row['eta_b_ratio']:g}: "
                 f"order {row['order']:.2f}")
        ax.loglog(h, e2, styles.get(row["mode"], "^-"), label=label)
    _slope_reference(ax, ds)
    ax.set_xlabel("mean edge length  [R]")
    ax.set_ylabel("$E_2$ (relative velocity error)")
    ax.set_title("sphere validation: convergence of the 3D solver")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="x-small")
    path = str(path)
    fmt = path.rsplit(".", 1)[-1] if "." in path else "png"
    with atomic_output(path) as tmp:
        fig.savefig(tmp, format=fmt, dpi=dpi)
    plt.close(fig)
    return path


def _slope_reference(ax, ds):
    """A dotted h² line, half a factor below the lowest point at the smallest h, for the eye."""
    h = ds["mean_edge_length"].values
    e2 = ds["E2"].values
    ok = np.isfinite(h) & np.isfinite(e2)
    if np.count_nonzero(ok) < 2:
        return
    h_all = np.unique(h[ok])
    if h_all.size < 2:
        return
    anchor = 0.5 * np.nanmin(np.where(h == h_all[0], e2, np.nan))
    ax.loglog(h_all, anchor * (h_all / h_all[0]) ** 2, "k:", lw=1, label="slope 2")
