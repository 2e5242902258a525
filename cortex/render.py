"""Off-screen renders of 3D trajectories (pyvista) and an animation (imageio GIF).

Works headless: pyvista renders off screen, and VTK (>= 9.4 wheels) picks an EGL or OSMesa
context when no X display is there (Debian: libegl1 / libosmesa6; or Xvfb with
``pyvista.start_xvfb()``). Node fields of a trajectory (:func:`cortex.simulate`, 3D model):
``position(frame, node, xyz)``, ``zeta``, ``normal_velocity`` on ``frame`` (``frame_time``) and
the UGRID connectivity ``face_nodes(face, 3)``.

* :func:`render_shapes` — shapes at key times, one row per field (ζ and v^n), one PNG;
* :func:`animate` — every saved frame coloured by a field, as a GIF.
"""

from __future__ import annotations

import os

import numpy as np

from cortex.io import atomic_output

__all__ = ["FIELDS", "render_shapes", "animate"]

#: Node fields that can colour a shape: name -> (colour-bar title, colour map).
FIELDS = {
    "zeta": ("zeta [zeta0]", "viridis"),
    "normal_velocity": ("v^n [R/t_a]", "coolwarm"),
}


def _pyvista():
    import pyvista as pv

    pv.OFF_SCREEN = True
    if not os.environ.get("DISPLAY"):  # no X server: let VTK pick EGL/OSMesa without trying X first
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    return pv


def _surface(ds, frame: int):
    pv = _pyvista()
    from cortex.trajectory import faces_at

    faces = faces_at(ds, frame)
    cells = np.hstack([np.full((faces.shape[0], 1), 3, dtype=np.int64), faces]).ravel()
    return pv.PolyData(np.asarray(ds["position"].values[frame], dtype=float), cells)


def _frames_at(ds, times):
    ft = ds["frame_time"].values
    out = []
    for t in times:
        if ft.size and t <= ft[-1] + 1e-9:
            k = int(np.argmin(np.abs(ft - t)))
            if k not in out:
                out.append(k)
    return out


def _check(ds, fields):
    if "position" not in ds or "face_nodes" not in ds:
        raise ValueError("render: need a 3D trajectory (variables position and face_nodes)")
    for name in fields:
        if name not in FIELDS or name not in ds:
            raise ValueError(f"render: field must be one of {sorted(FIELDS)} present in the Dataset, got {name!r}")


def _limits(ds, name):
    return _limits_of(name, np.asarray(ds[name].values, dtype=float))


def _limits_of(name, values):
    lo, hi = float(np.nanmin(values)), float(np.nanmax(values))
    if name == "normal_velocity":
        m = max(abs(lo), abs(hi), 1e-12)
        return -m, m
    return (lo, hi) if hi > lo else (lo - 0.5, hi + 0.5)


def render_shapes(ds, times, path, fields=("zeta", "normal_velocity"), window=(320, 320)):
    """Render the 3D shape at (the saved frames nearest to) ``times`` [t_a], one row per field.

    Parameters
    ----------
    ds : 3D trajectory Dataset.
    times : times [t_a]; those after the run's last frame are left out.
    path : PNG file written (atomically).
    fields : node fields of :data:`FIELDS` colouring the rows.
    window : pixel size of one panel.

    The division axis is vertical (camera in the x-z plane, side view). ζ has one colour range
    for every time; v^n, which decays by orders of magnitude after the first steps, has its
    own symmetric range in each panel. Returns ``path``.
    """
    pv = _pyvista()
    _check(ds, fields)
    frames = _frames_at(ds, times)
    if not frames:
        raise ValueError("render_shapes: no saved frame at the given times")
    shape = (len(fields), len(frames))
    plotter = pv.Plotter(off_screen=True, shape=shape, window_size=(window[0] * shape[1], window[1] * shape[0]),
                         border=False)
    plotter.set_background("white")
    for i, name in enumerate(fields):
        title, cmap = FIELDS[name]
        shared = name == "zeta"  # zeta is carried by the nodes: one colour range for every time
        for j, k in enumerate(frames):
            plotter.subplot(i, j)
            surf = _surface(ds, k)
            surf.point_data[name] = values = np.asarray(ds[name].values[k], dtype=float)
            clim = _limits(ds, name) if shared else _limits_of(name, values)
            show_bar = (not shared) or j == shape[1] - 1
            bar_title = title if shared else f"{title} (t = {float(ds['frame_time'].values[k]):.3g})"
            plotter.add_mesh(surf, scalars=name, cmap=cmap, clim=clim, smooth_shading=True,
                             show_scalar_bar=show_bar,
                             scalar_bar_args=dict(title=bar_title, color="black", vertical=False,
                                                  position_x=0.15, position_y=0.02, width=0.7, height=0.08,
                                                  title_font_size=11, label_font_size=10, n_labels=3,
                                                  fmt="%.2g"))
            plotter.add_text(f"t = {float(ds['frame_time'].values[k]):.3g} t_a", font_size=9, color="black")
            plotter.camera_position = "xz"
            plotter.camera.zoom(1.1)
    with atomic_output(path) as tmp:
        plotter.screenshot(str(tmp) + ".png")
        os.replace(str(tmp) + ".png", tmp)
    plotter.close()
    return str(path)


def animate(ds, path, field: str = "zeta", fps: int = 10, window=(480, 480)):
    """Every saved frame of a 3D trajectory coloured by ``field``, as a GIF (imageio).

    Parameters
    ----------
    ds : 3D trajectory Dataset.
    path : GIF file written (atomically).
    field : a node field of :data:`FIELDS`.
    fps : frames per second.

    Returns ``path``.
    """
    import imageio.v3 as iio

    pv = _pyvista()
    _check(ds, [field])
    title, cmap = FIELDS[field]
    clim = _limits(ds, field)
    images = []
    for k in range(ds.sizes["frame"]):
        plotter = pv.Plotter(off_screen=True, window_size=window)
        plotter.set_background("white")
        surf = _surface(ds, k)
        surf.point_data[field] = np.asarray(ds[field].values[k], dtype=float)
        plotter.add_mesh(surf, scalars=field, cmap=cmap, clim=clim, smooth_shading=True,
                         scalar_bar_args=dict(title=title, color="black"))
        plotter.add_text(f"t = {float(ds['frame_time'].values[k]):.3g} t_a", font_size=10, color="black")
        plotter.camera_position = "xz"
        plotter.camera.zoom(1.2)
        images.append(plotter.screenshot(return_img=True))
        plotter.close()
    with atomic_output(path) as tmp:
        iio.imwrite(tmp, np.stack(images), extension=".gif", duration=1000.0 / fps, loop=0)
    return str(path)
