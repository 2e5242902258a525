"""The 3D surface model of the simulation layer: a triangulated cortex that moves in time.

Pieces (:class:`cortex.simulation.Model`):

* :meth:`SurfaceModel.build` — the local fits (:class:`cortex.fit.Geometry`) and the assembled
  force balance (:func:`cortex.assembly.assemble`) of a state; an integrator may add terms to
  the system before it is solved;
* :meth:`SurfaceModel.solve` — the constrained sparse solve (:func:`cortex.flow.solve_assembled`);
* :meth:`SurfaceModel.advance` — nodes move along their fitted normals,
  X_ν ← X_ν + Δt v^n_ν n_ν, and the active tension stays attached to the node (MODEL.md §4);
* :meth:`SurfaceModel.regularise` — with ``mesh.regularisation.method`` other than ``none``, the
  integrators call it after a step: the nodes slide within the surface (:mod:`cortex.regularise`)
  and ζ (and the integrator's history) is carried to the new points by the local fits.

Work that depends only on the connectivity (fit stencils, nested-dissection ordering, the
sparsity pattern) is computed on the first step and shared by every moved mesh
(:meth:`cortex.Mesh.moved`, ``Mesh.topology_cache``).

Diagnostics of every step: ``volume``, ``area``, ``furrow_radius``, ``furrow_asymmetry``
(:func:`furrow_modes`), ``pole_distance``,
``pressure``, ``max_speed``, ``max_normal_speed``, ``residual``, ``fit_condition``,
``fit_fallbacks`` (the nodes whose fit of degree > 2 fell back to a lower degree,
:data:`cortex.fit.FALLBACK_CONDITION`), ``triangle_quality``, ``grid_mode``, ``solve_time`` (see :data:`cortex.trajectory.VARIABLES`),
plus the scene's observables (:data:`cortex.scenes.OBSERVABLES`): ``orientation`` —
``division_axis(time, xyz)``, ``long_axis(time, xyz)``, ``axis_angle``,
``long_axis_inclination``, ``division_axis_inclination`` (and the furrow radius and pole
distance about the current division axis); ``folds`` — ``folded_area``, ``min_mean_curvature``.

Outer fluid (MODEL.md §2): with ``physics.friction`` γ > 0 the force density −γ(v − u_ext) acts
on the cortex, u_ext = γ̇ (X·e_z) e_x the simple shear of ``physics.shear_rate`` γ̇
(:meth:`SurfaceModel.external_flow`).

Initial mesh: the icosphere of ``mesh.n_nodes`` or ``mesh.file`` (relative to the config's
``base_dir``) centred on its centroid and scaled to the volume-equivalent radius
R = (3V/4π)^(1/3) (:func:`load_mesh`; attributes ``mesh_file_radius`` and ``mesh_file_centroid``).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import numpy as np

from cortex import scenes
from cortex.assembly import assemble
from cortex.fit import Geometry
from cortex.flow import Flow, solve_assembled
from cortex.mesh import Mesh, icosphere, read_mesh, triangle_qualities
from cortex.simulation import Model
from cortex.solve import default_ordering, matrix_reach, node_order


@dataclass
class SurfaceState:
    """The cortex at one time: its mesh and the active tension at the nodes."""

    mesh: Mesh
    zeta: np.ndarray
    t: float = 0.0
    step: int = 0
    extra: dict = field(default_factory=dict)
    #: with mesh regularisation: the initial position (material label) of the point at each node,
    #: (N, 3); ζ is the initial tension of these labels.  None: the nodes are the material points.
    labels: np.ndarray | None = None


@dataclass
class Built:
    """What a solve needs: the geometry and the assembled (possibly modified) linear system."""

    geometry: Geometry
    system: object
    timings: dict


# ---------------------------------------------------------------------------- observables
def unit(axis) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    return a / np.linalg.norm(a)


def _section(mesh: Mesh, axis, center=None):
    """(a, radial): the unit ``axis`` and the segments (M, 2, 3) [R] of the surface's section by the
    plane through ``center`` (default: the centroid) normal to it, as vectors from the axis
    (their components along the axis removed); ``radial`` is empty when the plane misses the surface."""
    a = unit(axis)
    c = mesh.centroid if center is None else np.asarray(center, dtype=float)
    x = mesh.points - c
    height = x @ a
    f = mesh.faces
    h = height[f]  # (F, 3)
    # the edges of each face that cross the plane: k -> k+1
    h0, h1 = h, h[:, [1, 2, 0]]
    cross = (h0 > 0) != (h1 > 0)
    faces = np.flatnonzero(cross.sum(axis=1) == 2)
    k = np.argsort(~cross[faces], axis=1, kind="stable")[:, :2]  # the two crossing edges
    i0 = f[faces[:, None], k]
    i1 = f[faces[:, None], (k + 1) % 3]
    w = height[i0] / (height[i0] - height[i1])
    p = x[i0] + w[..., None] * (x[i1] - x[i0])  # (M, 2, 3) section points
    return a, p - (p @ a)[..., None] * a


def furrow_radius(mesh: Mesh, axis, center=None) -> float:
    """Mean distance from the axis of the surface's section by the plane through ``center``
    (default: the surface centroid) normal to ``axis``, weighted by the section's length.

    >>> round(furrow_radius(icosphere(2562), [0, 0, 1]), 3)
    0.999
    """
    return _section_radius(_section(mesh, axis, center)[1])


def _section_radius(radial) -> float:
    if radial.size == 0:
        return float("nan")
    seg = np.linalg.norm(radial[:, 1] - radial[:, 0], axis=1)
    return float(np.sum(_segment_distance_integral(radial[:, 0], radial[:, 1])) / np.sum(seg))


def furrow_modes(mesh: Mesh, axis, center=None, modes: int = 4) -> np.ndarray:
    """|c_m| / c_0 (``modes``,) for m = 1 … ``modes``: the azimuthal Fourier amplitudes of the
    section radius r(φ) (the section of :func:`furrow_radius`; c_m = (1/π) ∮ r e^{−imφ} dφ,
    c_0 = (1/2π) ∮ r dφ, the midpoint rule on each section segment); all 0 for a circle about the
    axis (NaN where the plane misses the surface).  m = 1 is an off-axis section, m = 2 an
    elliptical one: a 3D furrow on the icosphere whose equator is a row of nodes (the default
    orientation, ``active.tilt`` = 0) grows an elliptical neck, c_2/c_0 from 2e-4 to 3e-2 by
    t = 1.5 (2562 nodes; 10242 the same, whatever the initial shape's m = 2: a mode the mesh
    forces, not an instability of the seed), which the same icosphere turned by a generic rotation
    does not (3.5e-4 at t = 1.2; 3.3e-3 at t = 1.5 with ``active.tilt`` = 37°).

    An ellipsoid with semi-axes 1.1, 1, 1 (the icosphere turned off its symmetry axes first):
    the exact amplitudes are c_2/c_0 = 0.04763 and c_4/c_0 = 0.00170, the odd ones 0:

    >>> from scipy.spatial.transform import Rotation
    >>> m = icosphere(2562)
    >>> p = m.points @ Rotation.from_euler("zyx", [0.3, 0.7, 1.1]).as_matrix().T
    >>> p[:, 0] *= 1.1
    >>> np.round(furrow_modes(Mesh(p, m.faces), [0, 0, 1], center=np.zeros(3)), 4)
    array([0.    , 0.0475, 0.    , 0.0018])
    """
    return _section_modes(*_section(mesh, axis, center), modes)


def _section_modes(a, radial, modes: int = 4) -> np.ndarray:
    if radial.size == 0:
        return np.full(int(modes), np.nan)
    e1 = unit(np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0]))
    e2 = np.cross(a, e1)
    u, v = radial @ e1, radial @ e2  # (M, 2)
    phi = np.arctan2(v, u)
    span = np.abs(np.angle(np.exp(1j * (phi[:, 1] - phi[:, 0]))))
    mid = phi[:, 0] + 0.5 * np.angle(np.exp(1j * (phi[:, 1] - phi[:, 0])))
    r = 0.5 * (np.hypot(u[:, 0], v[:, 0]) + np.hypot(u[:, 1], v[:, 1]))
    c0 = np.sum(r * span) / (2.0 * np.pi)
    m = np.arange(1, int(modes) + 1)
    cm = np.exp(-1j * np.outer(m, mid)) @ (r * span) / np.pi
    return np.abs(cm) / c0


def waist(mesh: Mesh, axis, samples: int = 61) -> tuple[float, float]:
    """(radius, offset) of the neck: the interior local minimum of the section radius
    :func:`furrow_radius` along ``axis`` nearest the centroid's plane, and its offset from that
    plane [R]; (NaN, NaN) when the section radius has no interior minimum (no neck, e.g. a sphere).

    The furrow radius is the section through the centroid: the same for a mirror-symmetric
    furrow, but a neck that slides along the axis (an antisymmetric mode every 3D furrow carries,
    growing at 2-3 per t_a from round-off) would read there as a reopening furrow.  Sections at
    ``samples`` planes over the middle 80 % of the body's extent bracket the minimum; a bounded
    scalar minimisation refines it.

    A neck off the centre: r(z) = √(1 − z²) (1 − ½ exp(−((z − 0.2)/0.3)²)), whose exact minimum
    is r = 0.4894 at z = 0.2099:

    >>> import numpy as np
    >>> m = icosphere(2562)
    >>> p = m.points.copy()
    >>> p[:, :2] *= (1 - 0.5 * np.exp(-((p[:, 2] - 0.2) / 0.3) ** 2))[:, None]
    >>> necked = Mesh(p, m.faces)
    >>> r, s = waist(necked, [0, 0, 1])
    >>> round(r, 3), round(float(necked.centroid[2]) + s, 3), round(furrow_radius(necked, [0, 0, 1]), 3)
    (0.492, 0.201, 0.728)
    >>> waist(m, [0, 0, 1])
    (nan, nan)
    """
    from scipy.optimize import minimize_scalar

    a = unit(axis)
    c = mesh.centroid
    height = (mesh.points - c) @ a
    offsets = np.linspace(0.8 * height.min(), 0.8 * height.max(), samples)
    radius = np.array([furrow_radius(mesh, a, c + s * a) for s in offsets])
    inner = np.arange(1, samples - 1)
    minima = inner[(radius[inner] < radius[inner - 1]) & (radius[inner] <= radius[inner + 1])]
    if minima.size == 0:
        return float("nan"), float("nan")
    k = int(minima[np.argmin(np.abs(offsets[minima]))])
    best = minimize_scalar(lambda s: furrow_radius(mesh, a, c + s * a), bounds=(offsets[k - 1], offsets[k + 1]),
                           method="bounded", options={"xatol": 1e-6})
    s = float(best.x) if best.fun <= radius[k] else float(offsets[k])
    return float(min(best.fun, radius[k])), s


def _segment_distance_integral(r0: np.ndarray, r1: np.ndarray) -> np.ndarray:
    """∫ |r(s)| dl along the straight segments r0 → r1 (M, 3), exactly.

    (Exact, so that splitting a segment — a node lying on the section plane — does not change
    the furrow radius; the trapezoidal rule would, by ~1e-3 on coarse meshes.)
    With r(s) = r0 + s d: |r|² = A s² + B s + C, and in u = s + B/2A, k = C/A − (B/2A)²: √A ∫ √(u² + k) du = √A [u√(u²+k) + k asinh(u/√k)]/2.
    """
    d = r1 - r0
    a_ = np.einsum("mi,mi->m", d, d)
    b_ = 2.0 * np.einsum("mi,mi->m", r0, d)
    c_ = np.einsum("mi,mi->m", r0, r0)
    ok = a_ > 0
    a_, b_, c_ = np.where(ok, a_, 1.0), np.where(ok, b_, 0.0), np.where(ok, c_, 0.0)
    shift = b_ / (2.0 * a_)
    k = np.maximum(c_ / a_ - shift**2, 0.0)
    root_k = np.sqrt(k)

    def primitive(u):
        with np.errstate(divide="ignore", invalid="ignore"):
            tail = np.where(root_k > 0, k * np.arcsinh(u / np.where(root_k > 0, root_k, 1.0)), 0.0)
        return 0.5 * (u * np.sqrt(u * u + k) + tail)

    # ∫ |r| dl = |d| ∫₀¹ |r(s)| ds = √A · √A ∫ √(u²+k) du
    return np.where(ok, a_ * (primitive(1.0 + shift) - primitive(shift)), 0.0)


def pole_distance(mesh: Mesh, axis) -> float:
    """Extent of the surface along the axis (pole to pole), R."""
    h = mesh.points @ unit(axis)
    return float(h.max() - h.min())


def triangle_quality(mesh: Mesh) -> float:
    """Worst triangle quality 4√3 A / (l₁² + l₂² + l₃²) (1 for an equilateral triangle)."""
    return float(np.min(triangle_qualities(mesh.points, mesh.faces)))


def ring_mean(mesh: Mesh, values: np.ndarray) -> np.ndarray:
    """Mean of a nodal field over each node's 1-ring, (N,)."""
    sums = np.add.reduceat(values[mesh.ring_idx], mesh.ring_ptr[:-1])
    return sums / mesh.valence


def grid_mode(mesh: Mesh, vn: np.ndarray) -> float:
    """Grid-scale normal-mode indicator max|v^n − its 1-ring mean| / max|v^n| (0 for a smooth field
    on a fine mesh, O(1) for a checkerboard)."""
    scale = float(np.max(np.abs(vn)))
    if scale == 0.0:
        return 0.0
    return float(np.max(np.abs(vn - ring_mean(mesh, vn))) / scale)


def ring_plane_normal(mesh: Mesh, zeta: np.ndarray, zeta0: float, reference) -> np.ndarray:
    """The division axis: the normal of the best-fit plane through the contractile-ring nodes.

    Weights w_ν = A_ν (ζ_ν − ζ_0)² on the nodes whose ring excess ζ_ν − ζ_0 is at least half the
    largest (the ring's core; ζ stays attached to the nodes, so the ring moves with the surface);
    the normal is the eigenvector of the smallest eigenvalue of Σ w (X − X̄)(X − X̄)ᵀ, signed so that
    its dot product with ``reference`` is ≥ 0.  NaN if there is no ring (ζ uniform).

    >>> m = icosphere(642)
    >>> a = scenes.tilted_axis([0, 0, 1], 30.0)
    >>> z = scenes.initial_tension({"zeta0": 1.0, "zeta_hat": 9.0, "sigma": 10.0, "p": 2.0},
    ...                            scenes.polar_angle(m.points, a))
    >>> bool(np.degrees(np.arccos(ring_plane_normal(m, z, 1.0, [0, 0, 1]) @ a)) < 0.5)
    True
    """
    excess = np.asarray(zeta, dtype=float) - float(zeta0)
    top = float(np.max(excess)) if excess.size else 0.0
    if not top > 0:
        return np.full(3, np.nan)
    core = excess >= 0.5 * top
    w = mesh.node_areas[core] * excess[core] ** 2
    x = mesh.points[core]
    c = w @ x / w.sum()
    d = x - c
    cov = np.einsum("n,ni,nj->ij", w, d, d)
    normal = np.linalg.eigh(cov)[1][:, 0]
    return normal if normal @ np.asarray(reference, dtype=float) >= 0 else -normal


def gyration_tensor(mesh: Mesh) -> np.ndarray:
    """Surface gyration tensor Σ A_ν (X_ν − X̄)(X_ν − X̄)ᵀ / Σ A_ν (node areas, X̄ their centroid), R²."""
    a = mesh.node_areas
    c = a @ mesh.points / a.sum()
    d = mesh.points - c
    return np.einsum("n,ni,nj->ij", a, d, d) / a.sum()


def long_axis(mesh: Mesh, reference) -> np.ndarray:
    """The principal axis of the largest eigenvalue of :func:`gyration_tensor`, signed so that its
    dot product with ``reference`` is ≥ 0 (ties: the largest |component| positive).

    >>> from cortex.mesh import ellipsoid
    >>> (long_axis(ellipsoid(642, axes=(1.0, 1.2, 0.9)), [0, 0, 1]).round(6) + 0.0).tolist()
    [0.0, 1.0, 0.0]
    """
    axis = np.linalg.eigh(gyration_tensor(mesh))[1][:, -1]
    side = axis @ np.asarray(reference, dtype=float)
    if abs(side) < 1e-12:
        side = axis[np.argmax(np.abs(axis))]
    return axis if side >= 0 else -axis


def inclination(vector) -> float:
    """Signed angle (degrees, in (−90°, 90°]) of the line along ``vector`` projected on the x–z
    plane, measured from e_z toward e_x (the shear plane of u_ext = γ̇ z e_x).

    >>> inclination([1.0, 0.0, 1.0]), inclination([-1.0, 5.0, 1.0]), inclination([1.0, 0.0, -1.0])
    (45.0, -45.0, -45.0)
    """
    v = np.asarray(vector, dtype=float)
    angle = float(np.degrees(np.arctan2(v[0], v[2])))
    if angle > 90.0:
        angle -= 180.0
    elif angle <= -90.0:
        angle += 180.0
    return angle


def line_angle(a, b) -> float:
    """Angle between the lines along ``a`` and ``b`` (degrees, 0..90)."""
    a, b = unit(a), unit(b)
    return float(np.degrees(np.arccos(np.clip(abs(a @ b), 0.0, 1.0))))


def folded_area(mesh: Mesh, mean_curvature: np.ndarray) -> float:
    """Node area where the mean curvature H (outward normal; sphere 2/R) is negative, R²."""
    return float(mesh.node_areas[np.asarray(mean_curvature) < 0].sum())


# ---------------------------------------------------------------------------- the model
def load_mesh(config: dict) -> tuple[Mesh, dict]:
    """The initial mesh of ``config['mesh']`` and the attributes describing it.

    ``mesh.file`` (a relative path is relative to ``config['base_dir']``, the config file's
    folder; :func:`cortex.mesh.read_mesh`, which flips an inside-out file with a warning) is
    translated to its centroid and scaled by its volume-equivalent radius R = (3V/4π)^(1/3):
    lengths are in units of R.  Otherwise the unit icosphere of ``mesh.n_nodes``.
    """
    mcfg = config["mesh"]
    name = mcfg.get("file")
    if not name:
        return icosphere(int(mcfg["n_nodes"])), {}
    path = name if os.path.isabs(name) else os.path.join(config.get("base_dir") or os.getcwd(), name)
    try:
        raw = read_mesh(path)
    except (OSError, ValueError) as exc:
        raise ValueError(f"mesh.file: cannot use {name!r}: {exc}") from None
    radius = float((3.0 * raw.volume / (4.0 * np.pi)) ** (1.0 / 3.0))
    center = np.array(raw.centroid, dtype=float)
    mesh = Mesh((raw.points - center) / radius, raw.faces)
    return mesh, dict(mesh_file=str(name), mesh_file_radius=radius, mesh_file_centroid=center)


class SurfaceModel(Model):
    """The 3D cortex on a triangulated surface (``model: 3d``)."""

    name = "3d"
    title = "Active viscous cortex trajectory (3D, triangulated surface)"

    def __init__(self, config: dict):
        super().__init__(config)
        phys, solver, active = config["physics"], config["solver"], config["active"]
        self.eta_s, self.eta_b, self.eta_cb = float(phys["eta_s"]), float(phys["eta_b"]), float(phys["eta_cb"])
        self.friction = float(phys.get("friction") or 0.0)
        self.fixed_shape = bool(phys.get("fixed_shape", False))
        self.method = solver["method"]
        self.fit = dict(reference_neighbour=int(solver.get("reference_neighbour", 0)),
                        degree=int(solver.get("fit_degree", 2)), rings=int(solver.get("fit_rings", 1)))
        self.shear_rate = float(phys.get("shear_rate") or 0.0)
        if self.shear_rate != 0.0 and self.friction <= 0.0:
            raise ValueError(f"physics.shear_rate: the outer shear flow acts only through friction; "
                             f"needs physics.friction > 0, got friction {self.friction:g} with shear_rate "
                             f"{self.shear_rate:g}")
        self.axis = scenes.tilted_axis(active.get("axis") or (0.0, 0.0, 1.0), float(active.get("tilt") or 0.0))
        self.zeta0 = float(active.get("zeta0", 1.0))
        self.observables = tuple(scenes.SCENES.get(config.get("scene"), {}).get("observables", ()))
        self.mesh0, self.mesh_info = load_mesh(config)
        self.solver_reuse: dict = {}  # factorisations/preconditioners kept across the steps (cortex.solve)
        self._last_geometry: Geometry | None = None
        reg = (config["mesh"].get("regularisation") or {})
        self.regularise_every = int(reg.get("every", 1))
        self.regulariser = None
        if reg.get("flips") and reg.get("method", "none") == "none":
            raise ValueError("mesh.regularisation.flips: true needs a mesh.regularisation.method other than none "
                             "(the flips come with the sweeps), got method none")
        if reg.get("remesh") and reg.get("method", "none") == "none":
            raise ValueError("mesh.regularisation.remesh: true needs a mesh.regularisation.method other than none "
                             "(the remeshing comes with the sweeps), got method none")
        if reg.get("tangential_flow", 0.0) and reg.get("method", "none") == "none":
            raise ValueError(f"mesh.regularisation.tangential_flow: {reg['tangential_flow']!r} needs a "
                             "mesh.regularisation.method other than none (the nodes slide with the sweeps), got method none")
        if reg.get("method", "none") != "none" and not self.fixed_shape:
            from cortex.regularise import Regulariser

            self.regulariser = Regulariser(self.mesh0, reg["method"], float(reg.get("strength", 0.5)),
                                           geometry_of=self.geometry, flips=reg.get("flips", False),
                                           remesh=reg.get("remesh", False), remesh_ratio=reg.get("remesh_ratio"),
                                           remesh_target=reg.get("remesh_target", "curvature"),
                                           tangential_flow=reg.get("tangential_flow", 0.0))
        # the connectivity may change (the trajectory then stores the faces of every frame)
        self.flips = self.regulariser is not None and (self.regulariser.flips or self.regulariser.remeshing)
        # the fill-reducing ordering from the initial shape, whatever step a run starts (or resumes) at
        self.reach = matrix_reach(self.method, self.fit["rings"])
        node_order(self.mesh0, self.reach)

    # -- pieces -------------------------------------------------------------------------
    def initial_state(self) -> SurfaceState:
        mesh = self.mesh0
        labels = np.array(mesh.points) if self.regulariser is not None else None
        return SurfaceState(mesh, self.tension_of(mesh.points), labels=labels)

    def tension_of(self, labels) -> np.ndarray:
        """The active tension ζ (N,) of the material points whose initial positions are ``labels``
        (N, 3) [R] (the scene's ring/mode pattern about the initial centroid)."""
        c = self.mesh0.centroid
        theta = scenes.polar_angle(labels, self.axis, c)
        unit_points = (labels - c) / np.linalg.norm(labels - c, axis=1, keepdims=True)
        return scenes.initial_tension(self.config["active"], theta, unit_points)

    def external_flow(self, state):
        """The outer fluid's velocity at the nodes, (N, 3) [R/t_a]: the simple shear
        u_ext = γ̇ (X·e_z) e_x of ``physics.shear_rate`` (X from the origin, where the initial
        mesh is centred); None when at rest (γ̇ = 0)."""
        if self.shear_rate == 0.0:
            return None
        u = np.zeros_like(state.mesh.points)
        u[:, 0] = self.shear_rate * state.mesh.points[:, 2]
        return u

    def geometry(self, mesh: Mesh) -> Geometry:
        """The local fits of ``mesh``; the last one is kept, so that an integrator solving several
        times on the same shape (the implicit schemes' repeated passes) fits it once."""
        last = self._last_geometry
        if last is None or last.mesh.topology_cache is not mesh.topology_cache \
                or not np.array_equal(last.mesh.points, mesh.points):
            last = self._last_geometry = Geometry(mesh, **self.fit)
        return last

    def build(self, state: SurfaceState) -> Built:
        t0 = time.perf_counter()
        geo = self.geometry(state.mesh)
        t1 = time.perf_counter()
        system = assemble(geo, state.zeta, self.eta_s, self.eta_b, self.eta_cb, self.fixed_shape,
                          self.friction, self.external_flow(state))
        t2 = time.perf_counter()
        return Built(geo, system, {"geometry": t1 - t0, "assembly": t2 - t1})

    def solve(self, state: SurfaceState, built: Built, previous=None) -> Flow:
        return solve_assembled(built.geometry, built.system, state.zeta, self.method, built.timings,
                               reuse=self.solver_reuse)

    def advance(self, state: SurfaceState, solution: Flow, dt: float) -> SurfaceState:
        if self.fixed_shape:  # physics.fixed_shape: the shape does not move (v^n ≡ 0 is imposed)
            return SurfaceState(state.mesh, state.zeta, state.t + dt, state.step + 1, {"update_time": 0.0},
                                state.labels)
        return self.moved(state, solution.normal_velocity, solution.geometry.normal, dt)

    def moved(self, state, vn, normal, dt) -> SurfaceState:
        """The state with every node moved by dt·v^n along ``normal``; ζ attached to the nodes."""
        return self.moved_to(state, state.mesh.points + dt * vn[:, None] * normal, dt)

    def moved_to(self, state, points, dt) -> SurfaceState:
        """The state at t + dt with the nodes at ``points`` (same connectivity, ζ attached)."""
        t0 = time.perf_counter()
        new = SurfaceState(state.mesh.moved(points), state.zeta, state.t + dt, state.step + 1, labels=state.labels)
        new.extra["update_time"] = time.perf_counter() - t0
        return new

    def regularise(self, state: SurfaceState, flow: Flow | None = None, dt: float = 0.0):
        """(state, W): the state after one tangential regularisation sweep (same t and step) and the
        sparse remap W of the nodal fields (``W @ f``: the field at the new points), or
        (state, None) when no sweep is due (method none, or ``state.step`` not a multiple of
        ``mesh.regularisation.every``).

        ``flow``, ``dt``: the step's flow and time step that produced ``state``; with
        ``mesh.regularisation.tangential_flow`` = α the sweep also moves each node by α dt v_t, v_t
        the tangential part of the flow's velocity at the node (:meth:`cortex.regularise.Regulariser.step`).

        ζ stays attached to the material points moving normally: the material labels (initial
        positions) are carried to the new points, ``W @ labels``, and ζ is the initial tension of
        those labels (:meth:`tension_of`).  (Carrying ζ itself, ``W @ ζ``, is the same to the fit
        accuracy, but the fit of the steep ring on the stretched furrow stencils is biased, and the
        bias accumulates over the sweeps: 2562-node furrow, bdf2, the ring's flanks 2–3 % low
        and the furrow 6 % slower by t = 1.7; the labels are a smooth field.)

        With ``mesh.regularisation.flips`` the sweep runs on the mesh after Delaunay edge flips
        (:meth:`cortex.regularise.Regulariser.flip`; no node moves, so no field is remapped for
        them) and keeps the volume from before them.  A flipped mesh has a new connectivity: its
        fill-reducing ordering is computed here, from the shape at the flip (a checkpoint stores
        it with the faces, :meth:`checkpoint`), and the solver's reuse is forgotten.

        With ``mesh.regularisation.remesh`` a pass of paired edge collapses and splits
        (:meth:`cortex.regularise.Regulariser.remesh`, N kept) comes first; its remap of the fields
        is composed with the sweep's (the returned W carries the fields through both), and the
        flips and the sweep run on the remeshed connectivity."""
        if self.regulariser is None or state.step % self.regularise_every:
            return state, None
        t0 = time.perf_counter()
        mesh, carried = self.regulariser.remesh(state.mesh, self.geometry(state.mesh))
        mesh = self.regulariser.flip(mesh)
        if mesh is not state.mesh:
            node_order(mesh, self.reach)
            self.reset_reuse()
        drift = None
        if self.regulariser.tangential_flow and flow is not None and dt:
            v, n = flow.velocity, flow.geometry.normal
            drift = self.regulariser.tangential_flow * dt * (v - np.einsum("ni,ni->n", v, n)[:, None] * n)
            if carried is not None:  # the remeshed nodes' share of it, as for any field
                drift = carried @ drift
        points, remap = self.regulariser.step(mesh, self.geometry(mesh), volume=float(state.mesh.volume), drift=drift)
        if carried is not None:  # the fields at the remeshed nodes first, then the sweep's
            remap = (remap @ carried).tocsr()
        labels = remap @ (state.labels if state.labels is not None else state.mesh.points)
        zeta = self.tension_of(labels)
        new = SurfaceState(mesh.moved(points), zeta, state.t, state.step, dict(state.extra), labels)
        new.extra["update_time"] = float(state.extra.get("update_time", 0.0)) + time.perf_counter() - t0
        new.extra["unregularised_points"] = state.mesh.points  # the step's move before the sweep (error estimates)
        return new, remap

    def checkpoint(self, state: SurfaceState, history: dict) -> dict:
        out = {"points": (("node", "xyz"), np.array(state.mesh.points)), "zeta": (("node",), np.array(state.zeta)),
               "t": np.float64(state.t), "step": np.int64(state.step)}
        if state.labels is not None:
            out["labels"] = (("node", "xyz"), np.array(state.labels))
        if state.mesh.topology_cache is not self.mesh0.topology_cache:  # flipped/remeshed: the connectivity and its ordering
            out["faces"] = (("face", "three"), np.array(state.mesh.faces))
            out["node_order"] = (("node",), np.array(node_order(state.mesh, self.reach)))
        return out

    def restore(self, variables: dict, history: dict) -> SurfaceState:
        if "faces" in variables:
            mesh = Mesh(variables["points"], variables["faces"])
            # the run's own ordering (whatever this process would compute), so that the resumed run is identical
            mesh.topology_cache[("node_order", self.reach, default_ordering())] = np.array(variables["node_order"],
                                                                                           dtype=np.int64)
        else:
            mesh = self.mesh0.moved(variables["points"])
        labels = np.array(variables["labels"], dtype=float) if "labels" in variables else None
        if labels is None and self.regulariser is not None:
            raise ValueError("the checkpoint has no material labels (written without mesh.regularisation)")
        return SurfaceState(mesh, np.array(variables["zeta"], dtype=float), float(variables["t"]),
                            int(variables["step"]), labels=labels)

    def reset_reuse(self) -> None:
        self.solver_reuse.clear()

    # -- output -------------------------------------------------------------------------
    def diagnostics(self, state: SurfaceState, solution: Flow) -> dict:
        mesh, geo = state.mesh, solution.geometry
        vn = solution.normal_velocity
        timings = solution.timings
        extra, axis = {}, self.axis
        if "orientation" in self.observables:
            axis = ring_plane_normal(mesh, state.zeta, self.zeta0, self.axis)
            if not np.all(np.isfinite(axis)):
                axis = self.axis
            longest = long_axis(mesh, axis)
            extra.update(division_axis=axis, long_axis=longest, axis_angle=line_angle(axis, longest),
                         long_axis_inclination=inclination(longest), division_axis_inclination=inclination(axis))
        if "folds" in self.observables:
            h = geo.mean_curvature
            extra.update(folded_area=folded_area(mesh, h), min_mean_curvature=float(np.min(h)))
        section = _section(mesh, axis)  # furrow_radius and furrow_modes of one section
        return dict(
            volume=float(mesh.volume), area=float(mesh.area),
            furrow_radius=_section_radius(section[1]), furrow_asymmetry=float(np.max(_section_modes(*section))),
            pole_distance=pole_distance(mesh, axis),
            pressure=float(solution.pressure),
            max_speed=float(np.max(np.linalg.norm(solution.velocity, axis=1))),
            max_normal_speed=float(np.max(np.abs(vn))),
            residual=float(solution.residual), fit_condition=float(np.max(geo.fit.condition)),
            fit_fallbacks=geo.fit.fallbacks,
            triangle_quality=triangle_quality(mesh), grid_mode=grid_mode(mesh, vn),
            solve_time=float(sum(timings.get(k, 0.0) for k in ("geometry", "assembly", "solve"))),
            geometry_time=float(timings.get("geometry", 0.0)), assembly_time=float(timings.get("assembly", 0.0)),
            linear_solve_time=float(timings.get("solve", 0.0)), update_time=float(state.extra.get("update_time", 0.0)),
            **extra,
        )

    def frame(self, state: SurfaceState, solution: Flow) -> dict:
        from cortex.trajectory import FRAME_FACES

        faces = {FRAME_FACES: (("face", "three"), np.array(state.mesh.faces, dtype=np.int32))} if self.flips else {}
        return {
            **faces,
            "position": (("node", "xyz"), np.array(state.mesh.points)),
            "velocity": (("node", "xyz"), np.array(solution.velocity)),
            "normal_velocity": (("node",), np.array(solution.normal_velocity)),
            "zeta": (("node",), np.array(state.zeta)),
            "mean_curvature": (("node",), np.array(solution.geometry.mean_curvature)),
        }

    def static(self) -> dict:
        from cortex.trajectory import mesh_topology

        return mesh_topology(np.array(self.mesh0.points), np.array(self.mesh0.faces))

    def attributes(self) -> dict:
        m = self.mesh0
        return dict(n_nodes=int(m.n_nodes), n_faces=int(m.n_faces), mean_edge_length=float(m.mean_edge_length),
                    division_axis=np.asarray(self.axis, dtype=float), **self.mesh_info)
