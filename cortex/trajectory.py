"""The trajectory file: one self-describing xarray Dataset / NetCDF file per run.

Layout (both models; ``../shared/design/ROADMAP.md`` §1):

* dimension ``time`` — every computed step: the scalar diagnostics (:data:`VARIABLES`);
* dimension ``frame`` (coordinate ``frame_time``) — every ``time.save_every`` steps and the last
  one: node fields (3D: ``position(frame, node, xyz)``, ``velocity``, ``normal_velocity``,
  ``zeta``) or meridian profiles (1D, on ``s_index``);
* 3D: a UGRID-1.0 mesh topology variable ``mesh`` with ``node_x/node_y/node_z`` (positions at
  t = 0) and ``face_nodes(face, 3)``; a run whose connectivity changed (edge flips,
  ``mesh.regularisation.flips``) also has ``face_nodes_t(frame, face, three)``, the faces of
  each saved frame (UGRID has no time-dependent connectivity: ``face_nodes`` stays the initial
  one, the mesh variable's ``face_node_connectivity_per_frame`` names the per-frame variable).
  Readers get the faces of frame i from :func:`faces_at`;
* attributes: ``Conventions = "CF-1.11 UGRID-1.0"``, provenance, every parameter (flattened
  ``section_key``), the resolved config as YAML text and its sha256, the run status.

Every variable has ``units`` and ``long_name``; quantities are dimensionless in the units of
MODEL.md §1 (``units = "1"``, the scale in the long name).  Attributes are NetCDF-safe already
in the returned Dataset, so writing and reading back round-trips exactly.

:func:`write` writes atomically (engine netcdf4), optional zlib compression and float32 node
fields.  :func:`mesh_at` rebuilds the surface of a saved frame, :func:`faces_at` gives its faces.
"""

from __future__ import annotations

import sys

import numpy as np

from cortex.io import atomic_output, netcdf_safe_attrs

CONVENTIONS = "CF-1.11 UGRID-1.0"
T_UNIT = "t_a = eta_s/zeta_0"

#: name -> (long_name, units); the scale of a dimensionless quantity is in the long name.
VARIABLES: dict[str, tuple[str, str]] = {
    "time": (f"time in units of {T_UNIT}", "1"),
    "frame_time": (f"time of the saved frame in units of {T_UNIT}", "1"),
    "step": ("time step index", "1"),
    "volume": ("enclosed cell volume in units of R^3", "1"),
    "area": ("cortex surface area in units of R^2", "1"),
    "furrow_radius": ("mean distance from the division axis of the surface's section by the plane "
                      "through the centroid normal to the axis, in units of R", "1"),
    "furrow_asymmetry": ("largest relative azimuthal Fourier amplitude |c_m|/c_0, m = 1..4, of the radius of "
                         "the furrow section (cortex.dynamics.furrow_modes; 0 for a section circular about the "
                         "axis, m = 2 an elliptical neck)", "1"),
    "pole_distance": ("distance between the two poles along the division axis in units of R", "1"),
    "pressure": ("pressure difference inside minus outside in units of eta_s/(R t_a)", "1"),
    "max_speed": ("largest node speed |v| in units of R/t_a", "1"),
    "max_normal_speed": ("largest |v^n| (outward normal velocity) in units of R/t_a", "1"),
    "residual": ("relative 2-norm of the discrete force-balance residual", "1"),
    "fit_condition": ("worst condition number (normal matrix scaled to unit diagonal) of the local surface "
                      "fits the nodes use (after any fallback to a lower degree), on the shape the step's flow "
                      "was solved on (an implicit step's predicted shape)", "1"),
    "fit_fallbacks": ("number of nodes whose surface fit of degree > 2 fell back to a lower degree "
                      "(normal matrix singular or its condition above cortex.fit.FALLBACK_CONDITION), on the shape "
                      "the step's flow was solved on (an implicit step's predicted shape)", "1"),
    "triangle_quality": ("worst triangle quality 4 sqrt(3) area / sum of squared edge lengths "
                         "(1 equilateral, 0 degenerate)", "1"),
    "grid_mode": ("grid-scale normal-mode indicator max|v^n - its 1-ring mean| / max|v^n|", "1"),
    "volume_drift": ("relative volume change V/V(0) - 1", "1"),
    "dt": (f"time step taken from this state (time.adaptive) in units of {T_UNIT}", "1"),
    "error_estimate": ("local error estimate of the accepted step (time.adaptive) in units of R", "1"),
    "rejected_steps": ("steps rejected by the adaptive controller before this one was accepted", "1"),
    "solve_time": ("wall time of the flow solves of the step", "s"),
    "step_wall_time": ("wall time of the whole step (solve, diagnostics and update)", "s"),
    "geometry_time": ("wall time of the local fits of the step", "s"),
    "assembly_time": ("wall time of the assembly of the step's linear system", "s"),
    "linear_solve_time": ("wall time of the step's sparse linear solve", "s"),
    "update_time": ("wall time of the surface update that produced this state", "s"),
    # scene observables (cortex.dynamics)
    "division_axis": ("division axis: unit normal of the best-fit plane of the contractile-ring nodes "
                      "(weights node area x (zeta - zeta0)^2 on the ring core)", "1"),
    "long_axis": ("unit principal axis of the largest eigenvalue of the surface gyration tensor, "
                  "signed along the division axis", "1"),
    "axis_angle": ("angle between the lines of the division axis and the long axis", "degree"),
    "long_axis_inclination": ("signed angle of the long axis projected on the x-z shear plane, "
                              "from e_z toward e_x, in (-90, 90]", "degree"),
    "division_axis_inclination": ("signed angle of the division axis projected on the x-z shear plane, "
                                  "from e_z toward e_x, in (-90, 90]", "degree"),
    "folded_area": ("surface area where the mean curvature is negative (node areas) in units of R^2", "1"),
    "min_mean_curvature": ("smallest nodal mean curvature H (outward normal, sphere 2/R) in units of 1/R", "1"),
    "mean_curvature": ("mean curvature H = trace of the curvature tensor (outward normal, sphere 2/R) "
                       "in units of 1/R", "1"),
    # 3D node fields
    "position": ("node position in units of R", "1"),
    "velocity": ("node velocity in units of R/t_a", "1"),
    "normal_velocity": ("outward normal velocity v^n in units of R/t_a", "1"),
    "zeta": ("active tension in units of eta_s/t_a", "1"),
    # 1D (axisymmetric) extras
    "bvp_nodes": ("size of the final collocation mesh of the BVP solve", "1"),
    "half_length": ("meridian arc length from pole to equator in units of R", "1"),
    "arc_length": ("arc length along the meridian from the lower pole in units of R", "1"),
    "x": ("cylindrical radius of the meridian in units of R", "1"),
    "z": ("axial coordinate of the meridian (equator at z = 0) in units of R", "1"),
    "v_s": ("tangential velocity along the meridian (increasing arc_length) in units of R/t_a", "1"),
    "v_n": ("outward normal velocity in units of R/t_a", "1"),
    "s_index": ("index of the meridian sample, lower pole to upper pole", "1"),
    # UGRID
    "node": ("node index", "1"),
    "xyz": ("Cartesian component", "1"),
    "node_x": ("x of the node at t = 0 in units of R", "1"),
    "node_y": ("y of the node at t = 0 in units of R", "1"),
    "node_z": ("z of the node at t = 0 in units of R", "1"),
    "face_nodes": ("nodes of each triangle, counter-clockwise seen from outside", "1"),
    "face_nodes_t": ("nodes of each triangle at the saved frame (the connectivity after edge flips), "
                     "counter-clockwise seen from outside", "1"),
}

#: The per-frame faces of a run with edge flips (dimensions frame, face, three).
FRAME_FACES = "face_nodes_t"


#: Variables whose values depend on the machine's speed (excluded from identical-rerun checks).
NONDETERMINISTIC = ("solve_time", "step_wall_time", "geometry_time", "assembly_time", "linear_solve_time",
                    "update_time")


def describe(name: str, long_name: str, units: str) -> None:
    """Register the metadata of a variable of a model's own (``VARIABLES`` is the one table)."""
    VARIABLES[name] = (long_name, units)


def mesh_topology(points0: np.ndarray, faces: np.ndarray) -> dict:
    """UGRID-1.0 variables of a triangle mesh: ``mesh``, ``node_x/y/z`` and ``face_nodes``."""
    return {
        "mesh": ((), np.int32(0), {
            "cf_role": "mesh_topology", "long_name": "topology of the cortex surface", "topology_dimension": 2,
            "node_coordinates": "node_x node_y node_z", "face_node_connectivity": "face_nodes",
            "face_dimension": "face", "node_dimension": "node"}),
        "node_x": (("node",), points0[:, 0], {"standard_name": "projection_x_coordinate"}),
        "node_y": (("node",), points0[:, 1], {"standard_name": "projection_y_coordinate"}),
        "node_z": (("node",), points0[:, 2], {}),
        "face_nodes": (("face", "three"), np.asarray(faces, dtype=np.int32), {
            "cf_role": "face_node_connectivity", "start_index": np.int32(0)}),
    }


class Recorder:
    """Collects a trajectory: scalars every step (dimension ``time``), fields every saved frame."""

    def __init__(self):
        self.steps: dict[str, list] = {}
        self.frames: dict[str, list] = {}
        self.frame_dims: dict[str, tuple] = {}
        self.frame_steps: list[int] = []

    @classmethod
    def from_dataset(cls, ds, frame_steps) -> "Recorder":
        """A recorder holding the steps and frames of a (partial) trajectory Dataset."""
        rec = cls()
        for name, var in ds.variables.items():
            if name.startswith("ckpt_"):
                continue
            if var.dims in (("time",), ("time", "xyz")):  # scalars and vector diagnostics
                rec.steps[name] = list(var.values)
            elif var.dims and var.dims[0] == "frame":
                if name != "frame_time":
                    rec.frame_dims[name] = var.dims[1:]
                rec.frames[name] = list(var.values)
        rec.steps = {"time": rec.steps.pop("time"), **rec.steps}
        rec.frame_steps = list(frame_steps)
        return rec

    @property
    def n_steps(self) -> int:
        return len(self.steps.get("time", ()))

    def record_step(self, values: dict) -> None:
        """One computed step: a dict of scalars including ``time`` and ``step``; a value with
        shape (3,) (a vector diagnostic) is stored on ``(time, xyz)``."""
        for key, value in values.items():
            self.steps.setdefault(key, []).append(value)

    def record_frame(self, step: int, t: float, fields: dict) -> None:
        """A saved frame: ``fields`` maps name -> (dims without ``frame``, array)."""
        if self.frame_steps and self.frame_steps[-1] == step:
            return
        self.frame_steps.append(step)
        self.frames.setdefault("frame_time", []).append(t)
        for key, (dims, value) in fields.items():
            self.frame_dims[key] = tuple(dims)
            self.frames.setdefault(key, []).append(np.asarray(value))

    def dataset(self, static: dict, attrs: dict):
        """The Dataset of everything recorded; ``static`` maps name -> (dims, values, attrs)."""
        import xarray as xr

        data_vars, coords = {}, {}
        time = np.asarray(self.steps.get("time", []), dtype=float)
        coords["time"] = ("time", time)
        for key, values in self.steps.items():
            if key == "time":
                continue
            arr = np.asarray(values)
            if arr.dtype.kind == "b":
                arr = arr.astype(np.int8)
            if arr.ndim == 2 and arr.shape[1] == 3:
                data_vars[key] = (("time", "xyz"), arr)
            elif arr.ndim == 1:
                data_vars[key] = (("time",), arr)
            else:
                raise ValueError(f"Recorder: step value {key!r} must be a scalar or a 3-vector, got shape "
                                 f"{arr.shape[1:]}")
        coords["frame_time"] = ("frame", np.asarray(self.frames.get("frame_time", []), dtype=float))
        for key, dims in self.frame_dims.items():
            data_vars[key] = (("frame",) + dims, np.stack(self.frames[key]))
        for key, (dims, values, var_attrs) in static.items():
            data_vars[key] = (dims, values, dict(var_attrs))
        if FRAME_FACES in data_vars and "face_nodes" in static:
            if all(np.array_equal(f, static["face_nodes"][1]) for f in self.frames[FRAME_FACES]):
                del data_vars[FRAME_FACES]  # the connectivity never changed: the static faces say it all
            else:
                dims, values = data_vars[FRAME_FACES]
                data_vars[FRAME_FACES] = (dims, values, {"start_index": np.int32(0), "mesh": "mesh", "location": "face"})
                mesh_var = data_vars["mesh"]
                data_vars["mesh"] = (mesh_var[0], mesh_var[1], {**mesh_var[2], "face_node_connectivity_per_frame": FRAME_FACES})
        ds = xr.Dataset(data_vars, coords=coords, attrs=netcdf_safe_attrs(attrs))
        for name in ds.variables:
            long_name, units = VARIABLES.get(name, (name, "1"))
            ds[name].attrs.setdefault("long_name", long_name)
            ds[name].attrs.setdefault("units", units)
            if name in self.frame_dims and "node" in self.frame_dims[name]:
                ds[name].attrs.update(mesh="mesh", location="node")
            ds[name].attrs = netcdf_safe_attrs(ds[name].attrs)
        ds["time"].attrs["axis"] = "T"
        return ds


def flatten(config: dict, prefix: str = "") -> dict:
    """Flatten a nested config to attributes ``section_key`` (NetCDF-safe values).

    >>> flatten({"time": {"dt": 0.001, "limits": {"grid_mode": 0.5}}, "scene": "furrow"})
    {'time_dt': 0.001, 'time_limits_grid_mode': 0.5, 'scene': 'furrow'}
    """
    out = {}
    for key, value in config.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "_"))
        else:
            out[name] = value
    return out


def provenance(title: str, model: str) -> dict:
    """CF global attributes of a run; ``date_created`` honours ``SOURCE_DATE_EPOCH``."""
    import scipy

    from cortex import __version__

    from cortex.io import creation_date

    now = creation_date()
    return {
        "Conventions": CONVENTIONS,
        "title": title,
        "model": model,
        "institution": "cortex",
        "source": f"cortex {__version__} (numpy {np.__version__}, scipy {scipy.__version__}, "
                  f"python {sys.version.split()[0]})",
        "cortex_version": __version__,
        "date_created": now,
        "history": f"{now} created by cortex.simulate",
        "references": "Baecher, Khoromskaia, Salbreux, Gekle, Front. Phys. 9, 753230 (2021) and its supplement",
        "units_note": "lengths in R, times in t_a = eta_s/zeta_0, viscosities in eta_s",
        "nondeterministic": " ".join(NONDETERMINISTIC + ("date_created", "history", "wall_time")),
    }


def write(ds, path, *, compression: bool = False, float32: bool = False):
    """Write a trajectory atomically to NetCDF (engine netcdf4); returns the path.

    ``compression``: zlib level 4 on every data variable; ``float32``: node/profile fields
    (dimension ``frame``) stored as float32.
    """
    encoding = {}
    for name, var in ds.data_vars.items():
        enc = {}
        if compression and var.ndim > 0:
            enc.update(zlib=True, complevel=4)
        if float32 and "frame" in var.dims and var.dtype.kind == "f":
            enc["dtype"] = "float32"
        if enc:
            encoding[name] = enc
    with atomic_output(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=encoding)
    return path


def mesh_at(ds, t: float | None = None, frame: int | None = None):
    """The :class:`cortex.Mesh` of a 3D trajectory at the saved frame nearest to time ``t``
    (or at index ``frame``; default: the last frame)."""
    from cortex.mesh import Mesh

    if "face_nodes" not in ds or "position" not in ds:
        raise ValueError("mesh_at: the dataset is not a 3D trajectory (no face_nodes/position)")
    if frame is None:
        frame = int(np.argmin(np.abs(ds["frame_time"].values - t))) if t is not None else -1
    return Mesh(ds["position"].values[frame], faces_at(ds, frame))


def faces_at(ds, frame: int) -> np.ndarray:
    """The faces (F, 3) int64 of saved frame ``frame`` of a 3D trajectory: ``face_nodes_t[frame]``
    when the run changed its connectivity (edge flips), else the static ``face_nodes``."""
    if FRAME_FACES in ds:
        return np.asarray(ds[FRAME_FACES].values[frame], dtype=np.int64)
    if "face_nodes" not in ds:
        raise ValueError("faces_at: the dataset is not a 3D trajectory (no face_nodes)")
    return np.asarray(ds["face_nodes"].values, dtype=np.int64)
