"""Tangential mesh regularisation: nodes slide within the surface to keep the triangles well shaped.

Why.  The 3D model moves every node along its fitted normal (MODEL.md §4), so the mesh follows
the material points of a purely normal motion.  In a deepening cleavage furrow that motion
stretches the triangles along the meridian and squeezes them around the ring (at 2562 nodes,
bdf2: edges 0.034–0.22 R at furrow radius 0.5, triangle quality 0.38); the local fits of the
stretched 1-rings become ill conditioned (fit condition 15 → 9e3) and a grid-scale normal mode
grows (status ``unstable``/``grid_mode`` at t ≈ 1.73).

What.  After a step, every node ν moves within the surface toward the weighted mean of its
1-ring, by a fraction ω (``strength``) of the way:

    d_ν = ω P_ν ( Σ_a w_νa X_a − X_ν )          (P_ν: projection on the fitted tangent plane)

``method``:

* ``laplacian`` — the weights w_νa ≥ … reproduce the *initial* mesh: on the reference mesh
  (the run's initial surface) they are the weights closest to uniform (1/valence) whose
  weighted mean of the projected 1-ring is the node itself (Σ_a w_νa = 1, Σ_a w_νa ξ_a =
  Σ_a w_νa η_a = 0 in the node's tangent chart).  The initial mesh is an equilibrium (d = 0
  at t = 0: a regularised run starts exactly as the unregularised one), and the relaxation
  restores its local shape — the uniform (umbrella) Laplacian's isotropic triangles — where
  the flow distorts it.
* ``umbrella`` — uniform weights 1/valence (the classical umbrella operator; moves the nodes
  of an icosphere already at t = 0, by up to ≈ 0.05 h).
* ``isotropic`` — the laplacian pull plus 1-ring edge springs with rest lengths from the node
  areas, d_ν = ω P_ν [½ (Σ_a w_νa X_a − X_ν) + ½ Σ_a (l_νa − L_νa) ê_νa / k_ν],
  L_νa = ½(L_ν + L_a), L_ν = (12 A_ν/(√3 k_ν))^½ (k_ν the valence: the edge of k_ν equilateral
  triangles of node area A_ν).  The laplacian and umbrella weights equalise the spacing *along*
  each mesh direction: a uniformly stretched neck (a cylinder of any row spacing) is their
  equilibrium, so a deep furrow's triangles still become long and thin around the ring (2562
  nodes, bdf2: edges 0.011 × 0.12 R at R_f = 0.24).  The springs' tension l − L is uniform along a
  meridian at equilibrium and vanishes at the isotropic poles, so they drive every triangle
  toward isotropy (rows of nodes move into the neck); alone they are unstable next to the
  valence-5 nodes (a necked 642-node sphere folded after ~40 sweeps), the laplacian half damps that.

The node then lands on the surface through its own local parabolic fit (:class:`cortex.fit.Geometry`):
in the node's frame (ξ̂, η̂, n̂₀) with d = ξ ξ̂ + η η̂ the new point is the fitted graph at
(ξ, η).  Every nodal field f (a previous step's positions or velocity, the material labels) is
carried to the new point by the same fit, f(ξ, η) = f + f_ξ ξ + f_η η + ½ f_ξξ ξ² + ½ f_ηη η² +
f_ξη ξη: one sparse (N, N) matrix W (:func:`interpolation_matrix`) with W X = the new positions
(the fit reproduces the linear in-plane coordinates exactly and gives the fitted height).
Error of one remap: O(|d| h²) for a smooth field (quadratic fit; measured third order on a
jittered sphere).  Finally one uniform normal offset restores the polyhedral volume
(:func:`keep_volume`; |offset| ~ 1e-6 R per sweep).  The 3D model carries the material labels
(initial positions) and takes ζ as the initial tension of the carried labels, so ζ stays attached
to the material points moving normally (:meth:`cortex.dynamics.SurfaceModel.regularise`).

Edge flips (``flips: true``, :mod:`cortex.flips`): before each sweep the mesh's Delaunay-violating
edges are flipped (Lawson's criterion, with no-fold and valence guards), so that the rows of
nodes of a deep neck can rearrange, which no sliding with a fixed connectivity does.  A flip moves
no node, so no nodal field needs a remap for it; the mesh gets a new connectivity (a fresh
``topology_cache``), the sweep's weights are those of :meth:`Regulariser.weights_of`, and the
sweep keeps the volume from before the flips.

Remeshing (``remesh: true``, :mod:`cortex.remesh`): before the flips, one pass of paired edge
collapses and splits (N and the face count kept: the freed node of a collapse is re-used at a
split), with targets graded by the curvature (``remesh_target: curvature``, the default: nodes move
into a deep neck) or from the node areas (``local``); the pass's remap W₁ of the nodal fields (the
fits of the changed edges' endpoints) is composed with the sweep's, W = W_sweep W₁.  Measured
(2562 furrow, isotropic + flips + curvature remesh): R_f = 0.227 at t = 5.89 (grid mode), the
neck 252 → 602 nodes (|z| < 0.1); see :mod:`cortex.remesh`.

Measured (2562 nodes, bdf2, Δt = 1/66, furrow scene; the curve difference of
:func:`cortex.depth.reachable_depth` against the unregularised run, t < 1.39): ``isotropic``
alone ends at R_f = 0.230 (t = 5.55, folded neck; curve 0.49 %); with flips the mesh stays
good (worst triangle quality 0.57 against 0.23, fit condition ≤ 26 against 4.6e3) but the run
ends at R_f = 0.369 (t = 4.85, grid mode; curve 0.78 %), and with a flip hysteresis of 0.2 rad
(:func:`cortex.flips.flip_edges` ``tolerance``) it runs to t = 10 and stalls at R_f = 0.283.
Why flips alone do not reach 0.1 R: a staggered row lattice is Delaunay at any aspect ratio,
so the needles of the neck (0.025 × 0.080 R at R_f = 0.33 without flips) are never flipped (a
flip only on pairs of quality < 0.25 never fired); the flips that do fire remove nodes from the
neck (|z| < 0.1: 252 → 192 nodes by t = 1.5) and leave 5–7 defects whose lopsided 1-rings fit
the steep ring of ζ badly (v^n at such a node −0.078 → +0.63 when the no-flip mesh of
t = 1.52 is flipped), so the 3D furrow, 13 % behind the axisymmetric one at t = 1.5 already,
falls further behind (R_f 0.446 against 0.430 without flips at t = 3.03; the 1D: 0.24).

Following the flow (``tangential_flow``: α, :meth:`Regulariser.step`'s ``drift``): every sweep
also moves each node by α Δt v_t, the tangential part of the step's flow, faded where the mesh
has become coarser than the initial mesh anywhere (:func:`flow_drift`) — an arbitrary
Lagrangian–Eulerian mesh.  The flow into the furrow brings rows of nodes into the neck, which
no sweep of a fixed connectivity and no Delaunay flip does (they keep the rows' count, and the
neck's meridional spacing grows to 0.1 R while its meridional radius of curvature falls to
0.04 R).  Measured (2562 nodes, bdf2, Δt = 1/66, isotropic + flips, α = 0.3): R_f = 0.1 at
t = 5.06 with the quartic 2-ring fit (a rotated icosphere: 5.08; the 1D reference: 4.31; the
time to a given depth 3 % behind the 1D at R_f = 0.5, 13 % at 0.2, 17 % at 0.1), 6.42 with the
quadratic fit; without the fade the flow empties the poles (α = 0.2: a spike at the pole,
R_f = 0.149 at t = 4.97); umbrella + flips, α = 0.2 without the fade: 0.163.  The curve differs
from the unregularised quartic run by 4.9 % before that run's growing mode (t < 1.21): the
mesh-following run is the one close to the 1D reference (+0.0033 R at t = 1 against +0.019).
At 10242 nodes the flow crowds 4000–6000 nodes into the neck (|z| < 0.1) and the runs end there
with a grid mode: α = 0.3 at R_f = 0.27, 0.15 at 0.20 (quartic; quadratic 0.15: 0.17) — the
sweeps' relaxation per unit time falls with the spacing, the flow's concentration does not.

Units: lengths in R (like the mesh); weights and ``strength`` dimensionless.

>>> import numpy as np
>>> from cortex.mesh import icosphere, Mesh
>>> m = icosphere(642)
>>> r = Regulariser(m, "laplacian", strength=0.5)
>>> points, W = r.step(m)            # the reference mesh is an equilibrium: nothing moves
>>> float(np.abs(points - m.points).max()) < 1e-12
True
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from cortex.fit import D_ETA, D_ETAETA, D_XI, D_XIETA, D_XIXI, VALUE, Geometry
from cortex.mesh import triangle_qualities

__all__ = ["METHODS", "Regulariser", "reference_weights", "uniform_weights", "interpolation_matrix", "fit_rows",
           "tangential_shift", "spring_pull", "flow_drift", "FLOW_FADE", "isotropic_lengths", "triangle_qualities", "keep_volume"]

#: The methods this module implements (the enum of ``mesh.regularisation.method`` in
#: cortex/schemas/run.yaml, its single source, must match: a test checks it).
METHODS = ("none", "laplacian", "umbrella", "isotropic")


def _ring(mesh):
    """The padded 1-ring (N, K) with the padding pointing at the node itself, and its mask."""
    ring, mask = mesh.padded_rings(order=1)
    return np.where(mask, ring, np.arange(mesh.n_nodes)[:, None]), mask


def _ring_pull(points: np.ndarray, ring: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Σ_a w_νa X_a − X_ν (N, 3): from each node to the weighted mean of its 1-ring."""
    return np.einsum("nk,nki->ni", weights, points[ring]) - points


def _local_ring(mesh, frame: np.ndarray):
    """The padded 1-ring (N, K), its mask and the in-plane coordinates (N, K, 2) of the ring
    nodes in each node's frame (rows ξ̂, η̂, n̂)."""
    safe, mask = _ring(mesh)
    offsets = mesh.points[safe] - mesh.points[:, None, :]
    local = np.einsum("nki,nai->nka", offsets, frame[:, :2])
    return safe, mask, local * mask[..., None]


def uniform_weights(mesh) -> tuple[np.ndarray, np.ndarray]:
    """(ring, weights): the padded 1-ring (N, K) and the umbrella weights 1/valence (0 on padding)."""
    safe, mask = _ring(mesh)
    return safe, mask / mesh.valence[:, None].astype(float)


def reference_weights(mesh, geometry: Geometry | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(ring, weights) whose weighted 1-ring mean reproduces every node of ``mesh`` in its tangent plane.

    Per node: the weights w (Σ w = 1) closest to uniform in the least-squares sense with
    Σ_a w_a (ξ_a, η_a) = 0 (ξ, η: the ring nodes' coordinates in the fitted tangent frame):
    w = u + Cᵀ (C Cᵀ)⁻¹ (c − C u), C = [ξ; η; 1], c = (0, 0, 1), u = 1/valence.

    >>> from cortex.mesh import icosphere
    >>> m = icosphere(162)
    >>> ring, w = reference_weights(m)
    >>> bool(np.allclose(w.sum(axis=1), 1.0)), bool(w[w != 0].min() > 0)   # (0 on the padding)
    (True, True)
    """
    geometry = geometry if geometry is not None else Geometry(mesh)
    ring, mask, local = _local_ring(mesh, geometry.fit.frame)
    n, k = ring.shape
    u = mask / mesh.valence[:, None].astype(float)
    c_mat = np.concatenate([np.swapaxes(local, 1, 2), mask[:, None, :].astype(float)], axis=1)  # (N, 3, K)
    target = np.zeros((n, 3))
    target[:, 2] = 1.0
    residual = target - np.einsum("nck,nk->nc", c_mat, u)
    gram = np.matmul(c_mat, np.swapaxes(c_mat, 1, 2))  # (N, 3, 3)
    lam = np.linalg.solve(gram, residual[..., None])[..., 0]
    w = u + np.einsum("nck,nc->nk", c_mat, lam)
    return ring, w * mask


def tangential_shift(geometry: Geometry, ring: np.ndarray, weights: np.ndarray, strength: float,
                     pull: np.ndarray | None = None) -> np.ndarray:
    """In-plane coordinates (N, 2) [R] of each node's move in its fit frame (ξ̂, η̂):
    ``strength`` × the tangential part of ``pull`` (N, 3), by default Σ_a w_a X_a − X_ν."""
    if pull is None:
        pull = _ring_pull(geometry.mesh.points, ring, weights)
    return strength * np.einsum("ni,nai->na", pull, geometry.fit.frame[:, :2])


def spring_pull(mesh) -> np.ndarray:
    """Σ_a (l_νa − L_νa) ê_νa / k_ν (N, 3) [R]: the 1-ring edge springs with rest lengths
    L_νa = ½(L_ν + L_a), L_ν = (12 A_ν/(√3 k_ν))^½ from the node areas A_ν and valences k_ν
    (see ``isotropic``).

    >>> from cortex.mesh import icosphere
    >>> m = icosphere(642)
    >>> bool(np.linalg.norm(spring_pull(m), axis=1).max() < 0.05 * m.mean_edge_length)   # nearly an equilibrium
    True
    """
    safe, mask = _ring(mesh)
    edges = mesh.points[safe] - mesh.points[:, None, :]
    length = np.linalg.norm(edges, axis=2)
    size = isotropic_lengths(mesh)
    rest = 0.5 * (size[:, None] + size[safe])
    stretch = np.where(mask, (length - rest) / np.where(mask, length, 1.0), 0.0)
    return np.einsum("nk,nki->ni", stretch, edges) / mesh.valence[:, None]


#: Exponent k of the fade of the tangential-flow drift, w_ν = min(1, (L₀/L_ν)^k) (:func:`flow_drift`).
#: Measured (2562-node furrow, bdf2, Δt = 1/66, quartic 2-ring fit, flips): without the fade the
#: flow empties the poles (isotropic sweeps, tangential_flow 0.2: a spike at the pole, edges 0.7 R,
#: R_f = 0.149 at t = 4.97; umbrella sweeps, 0.3: R_f = 0.24).  With it, isotropic sweeps and 0.3
#: reach R_f = 0.1 (the 1D reference at t = 4.31): this code (L₀ the initial coarsest spacing)
#: at t = 5.06, on a rotated icosphere 5.08; a first version with each node's own initial spacing
#: as L₀ at 5.08, with k = 1 at 5.18, with 0.35 at 4.88.
FLOW_FADE = 2.0


def flow_drift(mesh, drift: np.ndarray, spacing: float, fade: float = FLOW_FADE) -> np.ndarray:
    """``drift`` (N, 3) [R] faded where the mesh has coarsened: × w_ν = min(1, (L₀/L_ν)^fade),
    L_ν the node's :func:`isotropic_lengths`, L₀ = ``spacing`` (:class:`Regulariser`: the largest
    of the initial mesh, so that nothing fades at t = 0).  The flow into a furrow carries nodes out
    of the poles; the fade stops it there (w < 1 only where the mesh has become coarser than it was
    anywhere) and leaves it whole where the flow concentrates the nodes (the neck).

    >>> from cortex.mesh import icosphere
    >>> m = icosphere(642)
    >>> d = np.ones((m.n_nodes, 3))
    >>> bool(np.allclose(flow_drift(m, d, 2 * m.mean_edge_length), d))   # finer than L₀ everywhere: whole
    True
    >>> float(np.round(flow_drift(m, d, 0.5 * isotropic_lengths(m).mean())[:, 0].mean(), 2))  # twice L₀: a quarter
    0.25
    """
    w = np.minimum(1.0, (float(spacing) / isotropic_lengths(mesh)) ** fade)
    return np.asarray(drift) * w[:, None]


def isotropic_lengths(mesh) -> np.ndarray:
    """L_ν = (12 A_ν/(√3 k_ν))^½ (N,) [R]: the edge of k_ν equilateral triangles of the node area A_ν
    (valence k_ν); the rest lengths of :func:`spring_pull` and the target of :mod:`cortex.remesh`.

    >>> from cortex.mesh import icosphere
    >>> m = icosphere(642)
    >>> bool(abs(isotropic_lengths(m).mean() / m.mean_edge_length - 1) < 0.03)
    True
    """
    return np.sqrt(12.0 * mesh.node_areas / (np.sqrt(3.0) * mesh.valence))


def _basis(geometry: Geometry, local: np.ndarray) -> np.ndarray:
    """The quadratic Taylor basis (M, n_deriv) at the in-plane points ``local`` (M, 2)."""
    xi, eta = local[:, 0], local[:, 1]
    basis = np.zeros((len(xi), geometry.fit.weights.shape[1]))
    basis[:, VALUE] = 1.0
    basis[:, D_XI], basis[:, D_ETA] = xi, eta
    basis[:, D_XIXI], basis[:, D_ETAETA], basis[:, D_XIETA] = 0.5 * xi * xi, 0.5 * eta * eta, xi * eta
    return basis


def fit_rows(geometry: Geometry, nodes: np.ndarray, local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(weights, stencil), both (M, K+1): the local quadratic fit of each of ``nodes`` (M,) evaluated
    at the in-plane point ``local`` (M, 2) [R] of its chart, Σ_a weights[m, a] f[stencil[m, a]]
    (0 on the stencil's padding) — the rows of :func:`interpolation_matrix` for those nodes.

    >>> from cortex.mesh import icosphere
    >>> m = icosphere(162)
    >>> w, s = fit_rows(Geometry(m), np.array([3]), np.zeros((1, 2)))
    >>> bool(np.allclose(w[0] @ m.points[s[0]], m.points[3]))
    True
    """
    nodes = np.asarray(nodes, dtype=np.int64)
    weights = np.einsum("nk,nka->na", _basis(geometry, np.asarray(local, dtype=float)), geometry.fit.weights[nodes])
    return weights * geometry.fit.mask[nodes], geometry.fit.stencil[nodes]


def interpolation_matrix(geometry: Geometry, local: np.ndarray) -> sp.csr_matrix:
    """The sparse (N, N) matrix W that evaluates every node's local quadratic fit at the in-plane
    point ``local`` (N, 2) [R] of its chart: (W f)_ν = f(ξ_ν, η_ν) for any nodal field f (N, …).

    Applied to the node positions it gives the points of the fitted surface over those
    in-plane points (the fit reproduces the linear coordinates exactly).

    >>> from cortex.mesh import icosphere
    >>> m = icosphere(162)
    >>> g = Geometry(m)
    >>> W = interpolation_matrix(g, np.zeros((m.n_nodes, 2)))
    >>> bool(np.allclose(W @ m.points, m.points))
    True
    """
    row_weights = np.einsum("nk,nka->na", _basis(geometry, local), geometry.fit.weights)  # (N, K+1)
    stencil, mask = geometry.fit.stencil, geometry.fit.mask
    n, width = stencil.shape
    rows = np.repeat(np.arange(n), width)
    return sp.csr_matrix(((row_weights * mask).ravel(), (rows, stencil.ravel())), shape=(n, n))


def keep_volume(points: np.ndarray, mesh, normal: np.ndarray, passes: int = 2, target: float | None = None) -> np.ndarray:
    """``points`` offset by c n (one uniform c [R] along the unit normals ``normal``, Newton on c)
    so that their polyhedral volume (with the faces of ``mesh``) is ``target``, by default that
    of ``mesh``: the sweep moves no volume (the nodes land on the curved fit, the polyhedron
    between them changes; explicit Euler, which does not restore the volume, drifted 1.4 % by
    t = 3 on the 642-node furrow without this).  After edge flips ``target`` is the volume
    before them (a flip changes the polyhedron by the tetrahedron of its quadrilateral)."""
    from cortex.implicit import polyhedron_volume, volume_gradient

    if target is None:
        target = polyhedron_volume(mesh.points, mesh.faces)
    for _ in range(passes):
        slope = float(np.einsum("ni,ni->", volume_gradient(points, mesh.faces), normal))
        points = points + (target - polyhedron_volume(points, mesh.faces)) / slope * normal
    return points


class Regulariser:
    """One tangential relaxation sweep of a mesh (see the module docstring), optionally after
    edge flips (:mod:`cortex.flips`).

    Parameters
    ----------
    reference : the run's initial mesh; the ``laplacian`` weights are computed on it once.
    method : ``laplacian``, ``umbrella`` or ``isotropic`` (``none``: :meth:`step` moves nothing).
    strength : ω in (0, 1], the fraction of the way to the weighted 1-ring mean per sweep.
    geometry_of : optional callable mesh -> Geometry (e.g. a model's cached fits).
    flips : Delaunay edge flips before each sweep (:meth:`flip`).
    remesh, remesh_ratio : paired edge collapses and splits before the flips (:meth:`remesh`,
        :mod:`cortex.remesh`; ``remesh_ratio`` > 1 the short/long threshold).
    tangential_flow : α in [0, 1], the fraction of the step's tangential flow the nodes follow
        (the ``drift`` :meth:`step` is given, faded by :func:`flow_drift` against ``size0``, the
        initial mesh's coarsest spacing).

    Weights on a flipped connectivity: a node whose 1-ring is still its ring on ``reference``
    keeps its reference weights, a node whose 1-ring changed takes the umbrella weights
    1/valence (the reference weights exist only for the reference's rings); a function of the
    connectivity alone (kept in the mesh's ``topology_cache``), so a resumed run has the same.
    """

    def __init__(self, reference, method: str = "laplacian", strength: float = 0.5, geometry_of=None,
                 flips: bool = False, remesh: bool = False, remesh_ratio: float | None = None,
                 remesh_target: str = "curvature", tangential_flow: float = 0.0):
        if method not in METHODS:
            raise ValueError(f"mesh.regularisation.method: unknown method {method!r} (choose from {', '.join(METHODS)})")
        strength = float(strength)
        if not 0.0 < strength <= 1.0:
            raise ValueError(f"mesh.regularisation.strength: must be in (0, 1], got {strength!r}")
        if not isinstance(flips, (bool, np.bool_)):
            raise ValueError(f"mesh.regularisation.flips: must be true or false, got {flips!r}")
        if flips and method == "none":
            raise ValueError("mesh.regularisation.flips: needs a method other than none (the flips come with the sweeps)")
        if not isinstance(remesh, (bool, np.bool_)):
            raise ValueError(f"mesh.regularisation.remesh: must be true or false, got {remesh!r}")
        if remesh and method == "none":
            raise ValueError("mesh.regularisation.remesh: needs a method other than none (the remeshing comes with the sweeps)")
        if remesh and not (isinstance(remesh_ratio, (int, float)) and remesh_ratio > 1.0):
            raise ValueError(f"mesh.regularisation.remesh_ratio: must be a number > 1, got {remesh_ratio!r}")
        if not (isinstance(tangential_flow, (int, float, np.floating)) and 0.0 <= float(tangential_flow) <= 1.0):
            raise ValueError(f"mesh.regularisation.tangential_flow: must be a number in [0, 1], got {tangential_flow!r}")
        self.method, self.strength, self.flips = method, strength, bool(flips)
        self.tangential_flow = float(tangential_flow)
        self.size0 = float(np.max(isotropic_lengths(reference)))  # the initial mesh's coarsest spacing (flow_drift)
        self.remeshing, self.remesh_ratio, self.remesh_target = bool(remesh), remesh_ratio, remesh_target
        self.geometry_of = geometry_of or Geometry
        self.reference = reference
        if method in ("laplacian", "isotropic"):
            self.ring, self.weights = reference_weights(reference, self.geometry_of(reference))
        elif method == "umbrella":
            self.ring, self.weights = uniform_weights(reference)
        else:  # none
            self.ring = self.weights = None
        self.mask = reference.padded_rings(order=1)[1]

    def weights_of(self, mesh) -> tuple[np.ndarray, np.ndarray]:
        """(ring, weights) of the sweep on ``mesh``'s connectivity (see the class docstring)."""
        if mesh.topology_cache is self.reference.topology_cache:
            return self.ring, self.weights
        cache = mesh.topology_cache
        key = ("regularise_weights", self.method)
        if key not in cache:
            ring, mask = _ring(mesh)
            uniform = mask / mesh.valence[:, None].astype(float)
            width = max(ring.shape[1], self.ring.shape[1])
            own = np.full((mesh.n_nodes, width), -1)
            own[:, :ring.shape[1]] = np.where(mask, ring, -1)
            ref = np.full((mesh.n_nodes, width), -1)
            ref[:, :self.ring.shape[1]] = np.where(self.mask, self.ring, -1)
            same = (own == ref).all(axis=1)
            ref_w = np.zeros((mesh.n_nodes, ring.shape[1]))
            k = min(ring.shape[1], self.ring.shape[1])
            ref_w[:, :k] = self.weights[:, :k]
            cache[key] = (ring, np.where(same[:, None], ref_w, uniform))
        return cache[key]

    def remesh(self, mesh, geometry: Geometry | None = None):
        """(mesh, W): ``mesh`` after one pass of paired edge collapses and splits
        (:func:`cortex.remesh.remesh`; a new :class:`cortex.mesh.Mesh`, N kept) and the remap W of
        the nodal fields, or (``mesh``, None) when nothing changes (or ``remesh`` is off)."""
        if not self.remeshing:
            return mesh, None
        from cortex.remesh import remesh

        geometry = geometry if geometry is not None else self.geometry_of(mesh)
        new, remap, _ = remesh(mesh, geometry, self.remesh_ratio, self.remesh_target)
        return new, remap

    def flip(self, mesh):
        """``mesh`` after Delaunay edge flips (:func:`cortex.flips.flip_edges`): a new
        :class:`cortex.mesh.Mesh` (fresh ``topology_cache``) with the same points, or ``mesh``
        itself when no edge flips (or ``flips`` is off)."""
        if not self.flips:
            return mesh
        from cortex.flips import flip_edges
        from cortex.mesh import Mesh

        faces, count = flip_edges(mesh.points, mesh.faces)
        return Mesh(mesh.points, faces) if count else mesh

    def step(self, mesh, geometry: Geometry | None = None, volume: float | None = None, drift=None):
        """(points, W): the regularised node positions (N, 3) and the remap matrix W of the nodal
        fields (``W @ f``: the field at the new points); (mesh.points, None) for ``none``.
        ``volume``: the polyhedral volume to keep (default: ``mesh``'s; after flips, the volume
        before them).  ``drift`` (N, 3) [R]: a displacement added to the sweep's, d_ν = ω P_ν(pull)
        + P_ν w_ν drift_ν (``tangential_flow``: α Δt v_t of the step's flow; w_ν the fade of
        :func:`flow_drift`), landing on the fit as any."""
        if self.method == "none":
            return np.array(mesh.points), None
        geometry = geometry if geometry is not None else self.geometry_of(mesh)
        ring, weights = self.weights_of(mesh)
        pull = None
        if self.method == "isotropic":
            pull = 0.5 * _ring_pull(mesh.points, ring, weights) + 0.5 * spring_pull(mesh)
        if drift is not None:
            pull = (_ring_pull(mesh.points, ring, weights) if pull is None else pull) + flow_drift(mesh, drift, self.size0) / self.strength
        local = tangential_shift(geometry, ring, weights, self.strength, pull)
        w = interpolation_matrix(geometry, local)
        return keep_volume(w @ mesh.points, mesh, geometry.normal, target=volume), w
