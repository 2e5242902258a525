"""ParaView export of a trajectory: a ``.pvd`` time series with one ``.vtp`` surface per saved frame.

``cortex export-vtk run.nc OUT/`` (and :func:`export_vtk`) writes ``OUT/<stem>.pvd`` and
``OUT/<stem>_<frame>.vtp``; open the ``.pvd`` in ParaView to play the trajectory.

* 3D run: the triangulated surface at each frame (``position`` and ``face_nodes``) with the point
  data ``zeta`` (η_s/t_a), ``velocity`` (3-vector, R/t_a), ``normal_velocity`` (v^n, R/t_a) and,
  when saved, ``mean_curvature`` (1/R).
* 1D (axisymmetric) run: the surface of revolution of each saved meridian (``x``, ``z`` on
  ``s_index``) about e_z, with ``zeta``, ``velocity`` = v_s t + v_n n (t the meridian tangent in
  the direction of increasing arc length, n the outward normal) and ``normal_velocity`` = v_n.

Lengths are in units of R, times (the ``.pvd`` ``timestep``) in t_a.

>>> import cortex, tempfile, pathlib
>>> ds = cortex.simulate({"scene": "sphere-harmonics", "mesh": {"n_nodes": 42}})  # doctest: +SKIP
>>> export_vtk(ds, tempfile.mkdtemp()).suffix  # doctest: +SKIP
'.pvd'
"""

from __future__ import annotations

import os
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from cortex.io import atomic_output


def _open(ds):
    if isinstance(ds, (str, os.PathLike)):
        import xarray as xr

        path = Path(ds)
        if not path.is_file():
            raise ValueError(f"export-vtk: no such trajectory file {str(path)!r}")
        try:
            with xr.open_dataset(path) as opened:
                return opened.load(), path.stem
        except (OSError, ValueError) as exc:
            reason = " ".join(str(exc).split())
            reason = reason if len(reason) <= 160 else reason[:157] + "..."
            raise ValueError(f"export-vtk: {str(path)!r} is not a readable NetCDF trajectory ({reason})") from None
    return ds, "trajectory"


def _frames(ds):
    """(frame dimension, times) of a trajectory: ``frame``/``frame_time`` or, for the older 1D
    layout, ``time``."""
    if "frame" in ds.dims:
        return "frame", np.asarray(ds["frame_time"].values, dtype=float)
    return "time", np.asarray(ds["time"].values, dtype=float)


def surface_polydata(points, faces, point_data: dict):
    """A ``pyvista.PolyData`` triangle surface with the given point data arrays."""
    import pyvista as pv

    poly = pv.PolyData.from_regular_faces(np.asarray(points, dtype=float), np.asarray(faces, dtype=np.int64))
    for name, values in point_data.items():
        poly.point_data[name] = np.asarray(values)
    return poly


def revolution_surface(x, z, n_phi: int = 64):
    """Triangulated surface of revolution about e_z of a meridian from the lower to the upper pole.

    ``x`` (S,) ≥ 0 the cylindrical radius (0 at both ends), ``z`` (S,) the height.  Returns
    ``(points, faces, ring, phi)``: the poles are single points; ``ring[k]``, ``phi[k]`` give the
    meridian sample and the azimuth of point k.  Faces are counter-clockwise seen from outside.

    >>> p, f, ring, phi = revolution_surface(np.sin(np.linspace(0, np.pi, 5)), -np.cos(np.linspace(0, np.pi, 5)), 8)
    >>> p.shape, f.shape
    ((26, 3), (48, 3))
    """
    x, z = np.asarray(x, dtype=float), np.asarray(z, dtype=float)
    if x.ndim != 1 or x.shape != z.shape or x.size < 3:
        raise ValueError(f"revolution_surface: x and z must be 1-D of the same length >= 3, got {x.shape}, {z.shape}")
    n_phi = int(n_phi)
    if n_phi < 3:
        raise ValueError(f"n_phi: must be >= 3, got {n_phi}")
    phi = 2.0 * np.pi * np.arange(n_phi) / n_phi
    inner = np.arange(1, x.size - 1)
    n_in = inner.size
    pts = [np.array([[0.0, 0.0, z[0]]])]
    pts.append(np.stack([np.outer(x[inner], np.cos(phi)).ravel(), np.outer(x[inner], np.sin(phi)).ravel(),
                         np.repeat(z[inner], n_phi)], axis=1))
    pts.append(np.array([[0.0, 0.0, z[-1]]]))
    points = np.concatenate(pts)
    ring = np.concatenate([[0], np.repeat(inner, n_phi), [x.size - 1]])
    azimuth = np.concatenate([[0.0], np.tile(phi, n_in), [0.0]])
    top = points.shape[0] - 1

    def idx(i, j):  # inner ring i (0-based), azimuth j
        return 1 + i * n_phi + (j % n_phi)

    j = np.arange(n_phi)
    faces = [np.stack([np.zeros(n_phi, int), idx(0, j + 1), idx(0, j)], axis=1)]
    for i in range(n_in - 1):
        a, b, c, d = idx(i, j), idx(i, j + 1), idx(i + 1, j + 1), idx(i + 1, j)
        faces += [np.stack([a, b, c], axis=1), np.stack([a, c, d], axis=1)]
    faces.append(np.stack([np.full(n_phi, top), idx(n_in - 1, j), idx(n_in - 1, j + 1)], axis=1))
    faces = np.concatenate(faces)
    p = points[faces]
    signed = np.einsum("fi,fi->f", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum()
    if signed < 0:
        faces = faces[:, ::-1]
    return points, faces, ring, azimuth


def _meridian_frame(x, z):
    """Unit tangent (increasing sample index) and outward normal of a meridian in the (x, z) plane."""
    chord = np.hypot(np.diff(x), np.diff(z))
    s = np.concatenate([[0.0], np.cumsum(chord)])
    tx, tz = np.gradient(x, s), np.gradient(z, s)
    norm = np.hypot(tx, tz)
    tx, tz = tx / norm, tz / norm
    return (tx, tz), (tz, -tx)


def _axisym_frame(ds, dim, k, n_phi):
    sel = {dim: k}
    x = np.asarray(ds["x"].isel(sel).values, dtype=float)
    z = np.asarray(ds["z"].isel(sel).values, dtype=float)
    points, faces, ring, phi = revolution_surface(x, z, n_phi)
    (tx, tz), (nx, nz) = _meridian_frame(x, z)
    c, s = np.cos(phi), np.sin(phi)
    data = {}
    if "zeta" in ds:
        data["zeta"] = np.asarray(ds["zeta"].isel(sel).values, dtype=float)[ring]
    vs = np.asarray(ds["v_s"].isel(sel).values, dtype=float)[ring] if "v_s" in ds else np.zeros(ring.size)
    vn = np.asarray(ds["v_n"].isel(sel).values, dtype=float)[ring] if "v_n" in ds else np.zeros(ring.size)
    vr = vs * tx[ring] + vn * nx[ring]
    vz = vs * tz[ring] + vn * nz[ring]
    data["velocity"] = np.stack([vr * c, vr * s, vz], axis=1)
    data["normal_velocity"] = vn
    return points, faces, data


def _surface_frame(ds, dim, k):
    sel = {dim: k}
    points = ds["position"].isel(sel).values
    data = {}
    for name in ("zeta", "velocity", "normal_velocity", "mean_curvature"):
        if name in ds and dim in ds[name].dims:
            data[name] = ds[name].isel(sel).values
    from cortex.trajectory import faces_at

    return points, faces_at(ds, k), data


def export_vtk(ds, out_dir, *, n_phi: int = 64, stem: str | None = None) -> Path:
    """Write a trajectory (Dataset or NetCDF path) as a ParaView time series; returns the ``.pvd``.

    ``out_dir`` is created if needed; ``n_phi``: azimuthal samples of a 1D run's surface of
    revolution.  One ``<stem>_<frame:05d>.vtp`` per saved frame, then ``<stem>.pvd`` (written
    last and atomically, so an interrupted export has no index file).
    """
    ds, default_stem = _open(ds)
    stem = stem or default_stem
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"export-vtk: output {str(out)!r} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    if "position" in ds and "face_nodes" in ds:
        kind = "3d"
    elif "x" in ds and "z" in ds:
        kind = "axisymmetric"
    else:
        raise ValueError("export-vtk: the dataset is neither a 3D trajectory (position, face_nodes) nor an "
                         "axisymmetric one (x, z)")
    dim, times = _frames(ds)
    entries = []
    for k, t in enumerate(times):
        if kind == "3d":
            points, faces, data = _surface_frame(ds, dim, k)
        else:
            points, faces, data = _axisym_frame(ds, dim, k, n_phi)
        poly = surface_polydata(points, faces, data)
        name = f"{stem}_{k:05d}.vtp"
        tmp = out / f".{name}.partial.vtp"
        poly.save(tmp)
        os.replace(tmp, out / name)
        entries.append((float(t), name))
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">', "  <Collection>"]
    lines += [f'    <DataSet timestep="{t!r}" group="" part="0" file={quoteattr(name)}/>' for t, name in entries]
    lines += ["  </Collection>", "</VTKFile>", ""]
    pvd = out / f"{stem}.pvd"
    with atomic_output(pvd) as tmp:
        Path(tmp).write_text("\n".join(lines), encoding="utf-8")
    return pvd


def read_pvd(path) -> list[tuple[float, Path]]:
    """The (time, .vtp path) entries of a ``.pvd`` collection."""
    import xml.etree.ElementTree as ET

    path = Path(path)
    root = ET.parse(path).getroot()
    return [(float(e.get("timestep")), path.parent / e.get("file")) for e in root.iter("DataSet")]
