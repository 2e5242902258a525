"""Reading and writing trajectories (xarray Datasets) as NetCDF, atomically.

Generic helpers shared by the 3D and the axisymmetric code:

* :func:`save_dataset` writes to a temporary file in the target directory and
  renames it over the target with ``os.replace`` (atomic on POSIX), so a reader
  never sees a half-written file and an interrupted write leaves the old file;
* :func:`load_dataset` reads a file fully into memory and closes it.

Attribute values that NetCDF cannot store (bool, None, dict, nested lists) are
converted on writing: bool -> int (0/1), None -> "none", dict / list of str ->
JSON text.
"""

from __future__ import annotations

import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

__all__ = ["save_dataset", "load_dataset", "netcdf_safe_attrs", "atomic_output", "creation_date"]


def creation_date() -> str:
    """ISO date of now (UTC, seconds), or of ``SOURCE_DATE_EPOCH`` when set (reproducible builds)."""
    import datetime

    epoch = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    when = (datetime.datetime.fromtimestamp(int(epoch), datetime.timezone.utc) if epoch.isdigit()
            else datetime.datetime.now(datetime.timezone.utc))
    return when.isoformat(timespec="seconds")


@contextmanager
def atomic_output(path):
    """Context manager yielding a temporary path beside ``path``; on success the file is
    given ordinary permissions (0666 & ~umask) and renamed over ``path`` with ``os.replace``,
    on any error it is removed and ``path`` is left untouched.  Parents are created."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _safe_value(value):
    if isinstance(value, (bool, np.bool_)):
        return np.int64(value)
    if value is None:
        return "none"
    if isinstance(value, (str, bytes, np.integer, np.floating)):
        return value
    if isinstance(value, int):
        return np.int64(value)  # what NetCDF gives back, so a written Dataset round-trips exactly
    if isinstance(value, float):
        return np.float64(value)
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf":
        return value
    if isinstance(value, (list, tuple)) and value and all(
            isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) for v in value):
        return np.asarray(value)
    return json.dumps(value, default=str)


def netcdf_safe_attrs(attrs: dict) -> dict:
    """A copy of ``attrs`` with every value converted to a NetCDF-storable type."""
    return {str(k): _safe_value(v) for k, v in attrs.items()}


def save_dataset(ds, path, *, engine: str | None = None) -> Path:
    """Write the Dataset ``ds`` to NetCDF at ``path`` atomically; returns the path.

    The parent directory is created if needed. The dataset itself is not modified
    (attributes are sanitised on a shallow copy).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    out = ds.copy(deep=False)
    out.attrs = netcdf_safe_attrs(ds.attrs)
    for name in out.variables:
        out[name].attrs = netcdf_safe_attrs(ds[name].attrs)
    with atomic_output(path) as tmp:
        out.to_netcdf(tmp, engine=engine)
    return path


def load_dataset(path, *, engine: str | None = None):
    """Read a NetCDF file into an in-memory xarray Dataset (the file is closed)."""
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"path: no such file {str(path)!r}")
    return xr.load_dataset(path, engine=engine)
