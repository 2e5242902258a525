"""Node-count-preserving remeshing: paired edge collapse and edge split (issue 11, item 2).

Why.  Sliding nodes (:mod:`cortex.regularise`) and Delaunay flips (:mod:`cortex.flips`) keep the
number of nodes in every ring row of a deepening neck: its triangles become needles, short
around the ring and long along the meridian (2562 nodes at R_f = 0.33: 0.025 × 0.080 R), and a
staggered row lattice is Delaunay at any aspect ratio, so no flip cures them; and the normal
motion carries nodes out of the neck (|z| < 0.1: 252 → 80 nodes by t = 1.7 unregularised, → 192
with isotropic sweeps and flips).  Only a change of the node count *per row* helps: a row around
the neck must lose nodes and the meridian must gain rows.  With N fixed (the trajectory's node
dimension, checkpoints and solver set-up stay as they are) every removed node is re-used at
once: one pass pairs

* an **edge collapse** of a short edge (a, b) — a and b merge at the point over the edge's
  midpoint given by the mean of the two endpoints' local fits (each evaluated at the midpoint's
  in-plane point of its chart), the two triangles on the edge vanish, b's other triangles take
  a — with
* an **edge split** of a long edge (u, v) — the freed index b becomes a new node over the
  midpoint of (u, v) (the mean of the fits of u and v), and the two triangles (u, v, x),
  (v, u, y) on the edge become (u, m, x), (m, v, x), (v, m, y), (m, u, y) (the two new ones in
  the collapse's freed face slots: the face count is kept too).

Short and long are relative to a target length L_ab = ½(L_a + L_b): an edge is short when
l < L/ρ and long when l > ρL (``ratio`` ρ > 1, ``mesh.regularisation.remesh_ratio``), with
(``target``, ``mesh.regularisation.remesh_target``)

* ``local`` — the isotropic length of the node areas, L_ν = (12 A_ν/(√3 k_ν))^½
  (:func:`cortex.regularise.isotropic_lengths`): keeps the local node density.  On a lattice of
  rows spaced h with spacing s along them l/L ≈ 0.93 (s/h)^±½, so with ρ = 1.5 a neck's ring
  edges and its meridional edges qualify together once h/s > 2.6 (triangle quality 0.6);
* ``curvature`` — lengths graded by the fitted curvature with the mesh's node count,
  L_ν = c (1 + ½|C|²_ν)^(-½) (:func:`curvature_lengths`): nodes move from the flat poles into a
  deep neck, whose ring and meridian curvatures grow like 1/R_f.

A fresh icosphere has no candidate for either (l/L within 0.88–1.13): a remeshed run starts as
the unremeshed one, bitwise, until the first pair.

Guards (each op is checked on the current mesh; the ops of one pass are applied together):

* collapse: the link condition (a and b share exactly the two neighbours c, d of the edge's
  triangles: the mesh stays a closed manifold), the merged node's valence k_a + k_b − 4 ≤
  ``max_valence`` and k_c − 1, k_d − 1 ≥ ``min_valence``; no triangle of the merged node turns by
  more than MAX_TURN from its old normal, and none is worse than min(``quality_floor``, the worst
  old triangle around a and b);
* split: k_x + 1, k_y + 1 ≤ ``max_valence`` (the new node has valence 4, so ``min_valence`` ≤ 4);
  the four new triangles turn by less than MAX_TURN and are not worse than min(``quality_floor``,
  the worse old one);
* independence: an op's nodes (collapse: a, b and their 1-rings; split: u, v, x, y) must not be
  nodes or 1-ring neighbours of an op taken before in the same pass.  The candidates come in
  order (the shortest collapses, then as many of the longest splits, alternately), a group of
  tied candidates (ratios equal to TIE, e.g. mirror images) at a time; tied candidates that
  conflict with each other are all left out, and the pairs are cut so that no tied group is
  split.  So the choice does not depend on the node numbering and a mirror-symmetric mesh stays
  mirror-symmetric to round-off — which matters: the furrow has an antisymmetric mode (the
  neck sliding along the axis, the ring's ζ-weighted centre leaving the centroid's plane) that
  grows at 2.2–3 /t_a in every 3D furrow run (642 and 2562 nodes, with or without flips,
  measured from round-off 1e-16 to 1e-2; the axisymmetric reference imposes the mirror
  symmetry and cannot have it).  Breaking ties by index seeded it at 1e-5–1e-4 by t ≈ 0.6 and
  the neck slid off (2562, isotropic + flips + curvature remesh: the furrow reopened from
  R_f = 0.366 at t = 3.2); with the tie rule it stays at 1e-11 by t = 5.

Fields.  No node of an unchanged index moves, so the remap W (``W @ f``: the field at the new
nodes) has identity rows except two per pair: the merged and the new node's rows evaluate the
mean of their edge's two fits at their points (rows of :func:`cortex.regularise.fit_rows`).  W
reproduces linear fields exactly and a smooth field to the quadratic fit's accuracy (O(h³),
measured order 2.9–3.0); W applied to the positions gives the new positions.  The connectivity
changes: a new :class:`cortex.mesh.Mesh` with a fresh ``topology_cache``.

Measured (2562 nodes, bdf2, Δt = 1/66, furrow_stop 0.1, isotropic sweeps + flips; the 1D
reference on 400 intervals): ``local`` never fires (the run is the one without remeshing: grid
mode at t = 4.85, R_f = 0.369); ``curvature`` fills the neck (|z| < 0.1: 252 → 602 nodes by
t = 5.9) and the furrow is faster (lag behind 1D at t = 3: +77 % against +86 %; with ratio 1.3
+56 %) but the runs end in grid-mode bursts at the neck's valence defects: R_f = 0.227 at
t = 5.89 (ratio 1.5), 0.232 at t = 4.50 (ratio 1.3, a fold) — short of 0.1 R.  The curve
differs from the unregularised one by 0.61 % (1.13 % at ratio 1.3: the faster furrow) before
that run's growing mode.  Valence-equalising flips after the pass (VALENCE_FLIPS) and a valence
bound of 8 on the Delaunay flips were measured worse (0.287 at t = 5.47; 0.387 at t = 3.55).

Units: lengths in R; ``ratio`` and qualities dimensionless.

>>> from cortex.mesh import icosphere
>>> from cortex.fit import Geometry
>>> m = icosphere(642)
>>> new, W, pairs = remesh(m, Geometry(m), ratio=1.5)        # nothing to do on an icosphere
>>> new is m, W is None, pairs
(True, True, 0)
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from cortex.flips import apply_flips, edge_quads
from cortex.mesh import Mesh, triangle_qualities
from cortex.regularise import fit_rows, isotropic_lengths

__all__ = ["MIN_VALENCE", "MAX_VALENCE", "QUALITY_FLOOR", "MAX_TURN", "TARGETS", "remesh", "edge_ratios",
           "curvature_lengths", "equalise_valences"]

#: Smallest valence a collapse may leave at the two nodes opposite the edge (a split node has 4).
MIN_VALENCE = 4
#: Largest valence a collapse (merged node) or a split (the two opposite nodes) may make.
MAX_VALENCE = 8
#: A new triangle must not be worse than min(QUALITY_FLOOR, the worst old triangle it replaces).
#: Measured (2562 furrow, isotropic + flips + curvature remesh): 0.3 → R_f 0.255 at t = 5.30,
#: 0.5 → 0.227 at t = 5.89, 0.6 → 0.511 at t = 1.95 (all ended by grid mode: single runs, sensitive).
QUALITY_FLOOR = 0.5
#: Largest angle [degrees] between a changed triangle's new normal and its old one.
MAX_TURN = 30.0
#: After the ops of a pass, flips that even out the valences (:func:`equalise_valences`).  Off: measured
#: worse (2562 furrow, isotropic + flips + curvature remesh: R_f 0.287 at t = 5.47 with them, 0.263
#: at t = 5.26 without; without the Delaunay flips 0.49 at t = 2.42, grid mode).
VALENCE_FLIPS = False


def curvature_lengths(mesh, geometry) -> np.ndarray:
    """Target edge lengths L_ν (N,) [R] graded by the curvature with the mesh's node count:
    L_ν = c m_ν^(-1/2), m_ν = 1 + ½ R² |C|²_ν (|C|² = κ₁² + κ₂² of the fitted curvature tensor,
    averaged with the 1-ring: 2 on a sphere of radius R = 1, so m = 2 there), and c such that an
    equilateral lattice of these lengths has N nodes, Σ_ν A_ν m_ν / (½√3 c²) = N.  Sphere: the
    uniform ½√3 L² = A/N; a neck of radius r needs |C|⁻¹ ~ r: edges ~ c r/√½ where it is deep.

    >>> from cortex.mesh import icosphere
    >>> from cortex.fit import Geometry
    >>> m = icosphere(642)
    >>> L = curvature_lengths(m, Geometry(m))
    >>> bool(np.ptp(L) < 1e-3 * L.mean()), bool(abs(0.5 * np.sqrt(3) * L.mean() ** 2 * m.n_nodes / m.area - 1) < 2e-3)
    (True, True)
    """
    c2 = np.einsum("nij,nij->n", geometry.curvature_tensor, geometry.curvature_tensor)
    c2 = 0.5 * (c2 + np.add.reduceat(c2[mesh.ring_idx], mesh.ring_ptr[:-1]) / mesh.valence)
    monitor = 1.0 + 0.5 * c2
    scale2 = float(mesh.node_areas @ monitor) / (0.5 * np.sqrt(3.0) * mesh.n_nodes)
    return np.sqrt(scale2 / monitor)


#: The target lengths of ``mesh.regularisation.remesh_target`` (the enum of cortex/schemas/run.yaml).
TARGETS = ("local", "curvature")


def edge_ratios(mesh, geometry=None, target: str = "local"):
    """(quads, ratio): every edge as its quadrilateral (:func:`cortex.flips.edge_quads`) and its
    length over the target ½(L_a + L_b): ``local`` the isotropic lengths of the node areas
    (:func:`cortex.regularise.isotropic_lengths`), ``curvature`` the curvature-graded lengths
    with the mesh's node count (:func:`curvature_lengths`, needs ``geometry``).

    >>> from cortex.mesh import icosphere
    >>> r = edge_ratios(icosphere(2562))[1]
    >>> bool(0.85 < r.min() and r.max() < 1.15)
    True
    """
    quads = edge_quads(mesh.faces, mesh.n_nodes)
    a, b = quads[0], quads[1]
    p = mesh.points
    if target == "local":
        size = isotropic_lengths(mesh)
    elif target == "curvature":
        size = curvature_lengths(mesh, geometry)
    else:
        raise ValueError(f"mesh.regularisation.remesh_target: unknown target {target!r} (choose from {', '.join(TARGETS)})")
    return quads, np.linalg.norm(p[b] - p[a], axis=1) / (0.5 * (size[a] + size[b]))


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _normals(tri):
    """Unit normals (M, 3) of triangles given by their corner points (M, 3, 3)."""
    return _unit(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]))


class _Pass:
    """The state of one remeshing pass: the mesh, its incidences and the nodes already locked."""

    def __init__(self, mesh, geometry, min_valence, max_valence, quality_floor):
        self.mesh, self.geometry = mesh, geometry
        self.points, self.faces = mesh.points, mesh.faces
        self.valence = mesh.valence
        self.min_valence, self.max_valence, self.floor = int(min_valence), int(max_valence), float(quality_floor)
        self.cos_turn = np.cos(np.radians(MAX_TURN))
        order = np.argsort(self.faces.ravel(), kind="stable")
        self.face_ptr = np.concatenate([[0], np.cumsum(np.bincount(self.faces.ravel(), minlength=mesh.n_nodes))])
        self.face_idx = order // 3
        self.quality = triangle_qualities(self.points, self.faces)
        self.normal = mesh.face_normals
        self.locked = np.zeros(mesh.n_nodes, dtype=bool)

    def ring(self, i):
        return self.mesh.ring_idx[self.mesh.ring_ptr[i]:self.mesh.ring_ptr[i + 1]]

    def faces_of(self, i):
        return self.face_idx[self.face_ptr[i]:self.face_ptr[i + 1]]

    def region(self, nodes):
        """``nodes`` and their 1-ring neighbours (what an op there changes or depends on)."""
        nodes = np.asarray(nodes)
        ptr = self.mesh.ring_ptr
        return np.union1d(nodes, self.mesh.ring_idx[np.concatenate([np.arange(ptr[k], ptr[k + 1]) for k in nodes])])

    def on_fit(self, i, j):
        """(row weights, stencil, point): the mean of the fits of i and j over the edge's midpoint
        (each fit evaluated at the midpoint's in-plane point of its chart; symmetric in i, j)."""
        target = 0.5 * (self.points[i] + self.points[j])
        nodes = np.array([i, j])
        frame = self.geometry.fit.frame[nodes]
        local = np.einsum("nai,ni->na", frame[:, :2], target - self.points[nodes])
        weights, stencil = fit_rows(self.geometry, nodes, local)
        weights, stencil = 0.5 * weights.ravel(), stencil.ravel()
        return weights, stencil, weights @ self.points[stencil]

    def acceptable(self, new_tri, old_normals, old_quality) -> bool:
        """No new triangle turned by more than MAX_TURN or worse than the quality floor."""
        if np.any(np.einsum("mi,mi->m", _normals(new_tri), old_normals) < self.cos_turn):
            return False
        q = triangle_qualities(new_tri.reshape(-1, 3), np.arange(3 * len(new_tri)).reshape(-1, 3))
        return bool(q.min() >= min(self.floor, old_quality))

    def collapse(self, a, b, c, d, f1, f2):
        """The collapse op of edge (a, b) (None if a guard refuses it)."""
        ra, rb = self.ring(a), self.ring(b)
        if c == d or set(ra.tolist()) & set(rb.tolist()) != {int(c), int(d)}:
            return None  # the link condition
        v = self.valence
        if v[a] + v[b] - 4 > self.max_valence or min(v[c], v[d]) - 1 < self.min_valence:
            return None
        weights, stencil, x = self.on_fit(a, b)
        around = np.setdiff1d(np.union1d(self.faces_of(a), self.faces_of(b)), [f1, f2])
        tri_nodes = np.where(self.faces[around] == b, a, self.faces[around])
        tri = self.points[tri_nodes]
        tri[tri_nodes == a] = x
        if not self.acceptable(tri, self.normal[around], float(self.quality[np.concatenate([around, [f1, f2]])].min())):
            return None
        return dict(core=np.unique(np.concatenate([[a, b], ra, rb])), keep=int(a), free=int(b), faces=(int(f1), int(f2)),
                    changed=around, weights=weights, stencil=stencil, point=x)

    def split(self, u, v, x, y, g1, g2):
        """The split op of edge (u, v) (None if a guard refuses it)."""
        if x == y or max(self.valence[x], self.valence[y]) + 1 > self.max_valence:
            return None
        weights, stencil, m = self.on_fit(u, v)
        p = self.points
        tri = np.array([[p[u], m, p[x]], [m, p[v], p[x]], [p[v], m, p[y]], [m, p[u], p[y]]])
        old = self.normal[[g1, g1, g2, g2]]
        if not self.acceptable(tri, old, float(min(self.quality[g1], self.quality[g2]))):
            return None
        return dict(core=np.array([u, v, x, y]), edge=(int(u), int(v), int(x), int(y)), faces=(int(g1), int(g2)),
                    weights=weights, stencil=stencil, point=m)

    def take_group(self, make, quads, edges, rho, start):
        """(ops taken, next start): the next group of tied candidates ``edges[start:]`` (their ratios
        ``rho`` equal to TIE) that pass the guards (``make``: :meth:`collapse` or :meth:`split`) and
        whose nodes are outside the regions (nodes and 1-rings) of the ops taken before; members
        of the group that conflict with each other are all left out, so the choice does not depend
        on the node numbering (a mirror-symmetric mesh stays mirror-symmetric)."""
        stop = start + 1
        while stop < len(edges) and abs(rho[edges[stop]] - rho[edges[start]]) <= TIE * rho[edges[start]]:
            stop += 1
        group = []
        for e in edges[start:stop]:
            op = make(*(int(q[e]) for q in quads))
            if op is not None and not self.locked[op["core"]].any():
                group.append(op)
        regions = [self.region(op["core"]) for op in group]
        free = [k for k, op in enumerate(group)
                if not any(np.isin(op["core"], regions[m]).any() for m in range(len(group)) if m != k)]
        for k in free:
            self.locked[regions[k]] = True
        return [group[k] for k in free], stop


#: Relative difference of two edge ratios below which they count as equal (a tie, e.g. mirror images).
TIE = 1e-9


def remesh(mesh, geometry, ratio: float, target: str = "curvature", min_valence: int = MIN_VALENCE,
           max_valence: int = MAX_VALENCE, quality_floor: float = QUALITY_FLOOR, max_pairs: int | None = None):
    """(mesh, W, pairs): one pass of paired edge collapses and splits (module docstring) of the
    closed ``mesh`` with its local fits ``geometry`` (:class:`cortex.fit.Geometry` of ``mesh``).

    Returns the new :class:`cortex.mesh.Mesh` (same N and face count, a fresh ``topology_cache``),
    the sparse (N, N) remap W of the nodal fields and the number of collapse–split pairs; when no
    pair passes the guards, (``mesh``, None, 0).  ``ratio`` > 1: an edge is short below 1/ratio
    and long above ratio times its target length (``target``: ``local`` or ``curvature``,
    :func:`edge_ratios`); ``max_pairs``: at most this many pairs.
    """
    ratio = float(ratio)
    if not ratio > 1.0:
        raise ValueError(f"mesh.regularisation.remesh_ratio: must be > 1, got {ratio!r}")
    if not 3 <= int(min_valence) <= 4:
        raise ValueError(f"remesh: min_valence must be 3 or 4 (a split node has valence 4), got {min_valence!r}")
    quads, rho = edge_ratios(mesh, geometry, target)
    short = np.flatnonzero(rho < 1.0 / ratio)
    long = np.flatnonzero(rho > ratio)
    if not short.size or not long.size:
        return mesh, None, 0
    short = short[np.argsort(rho[short], kind="stable")]
    long = long[np.argsort(-rho[long], kind="stable")]
    state = _Pass(mesh, geometry, min_valence, max_valence, quality_floor)
    limit = np.inf if max_pairs is None else int(max_pairs)
    col_groups, split_groups = [], []
    nc = ns = i = j = 0
    splits_done = False
    # alternate: the next group of shortest edges to collapse, then groups of long edges to split
    # until as many; once no split is left, only collapse groups that the splits taken can match
    # (a loop over the candidate edges, not over the nodes)
    while i < len(short) and min(nc, ns) < limit and not (splits_done and nc == ns):
        if nc <= ns or splits_done:
            ops, i = state.take_group(state.collapse, quads, short, rho, i)
            if ops and not (splits_done and nc + len(ops) > ns):
                col_groups.append(ops)
                nc += len(ops)
        elif j < len(long):
            ops, j = state.take_group(state.split, quads, long, rho, j)
            if ops:
                split_groups.append(ops)
                ns += len(ops)
        else:
            splits_done = True
            while nc > ns:  # the last collapse groups cannot be matched: left out (their regions stay locked)
                nc -= len(col_groups.pop())
    while nc != ns or nc > limit:  # whole tied groups only (so that symmetric ops go together)
        if ns > nc or ns > limit:
            ns -= len(split_groups.pop())
        else:
            nc -= len(col_groups.pop())
    if nc == 0:
        return mesh, None, 0
    collapses = [op for g in col_groups for op in g]
    splits = [op for g in split_groups for op in g]
    k = nc
    pairs = list(zip(collapses[:k], splits[:k]))
    return _apply(mesh, pairs) + (len(pairs),)


def _apply(mesh, pairs):
    """(new mesh, W) of the chosen (collapse, split) pairs."""
    n = mesh.n_nodes
    faces = np.array(mesh.faces, dtype=np.int64, copy=True)
    rows = {}
    for col, spl in pairs:
        a, b = col["keep"], col["free"]
        around = col["changed"]
        faces[around] = np.where(faces[around] == b, a, faces[around])
        rows[a] = (col["weights"], col["stencil"])
        u, v, x, y = spl["edge"]
        g1, g2 = spl["faces"]
        f1, f2 = col["faces"]
        m = b  # the freed index is the new node
        faces[g1], faces[f1] = (u, m, x), (m, v, x)
        faces[g2], faces[f2] = (v, m, y), (m, u, y)
        rows[m] = (spl["weights"], spl["stencil"])
    changed = np.array(sorted(rows))
    keep = np.setdiff1d(np.arange(n), changed)
    r = [keep, np.repeat(changed, [len(rows[k][0]) for k in changed])]
    c = [keep, np.concatenate([rows[k][1] for k in changed])]
    w = [np.ones(len(keep)), np.concatenate([rows[k][0] for k in changed])]
    remap = sp.csr_matrix((np.concatenate(w), (np.concatenate(r), np.concatenate(c))), shape=(n, n))
    points = remap @ mesh.points
    if VALENCE_FLIPS:
        faces = equalise_valences(points, faces)[0]
    return Mesh(points, faces), remap


def _tie_free(priority, nodes, n_nodes):
    """Candidates (indices) with pairwise disjoint ``nodes`` (M, 4): each taken one has the largest
    priority at each of its nodes, and no other candidate there ties with it (to TIE: tied
    conflicting candidates are all left out, whatever the node numbering)."""
    if not len(priority):
        return np.zeros(0, dtype=np.int64)
    best = np.full(n_nodes, -np.inf)
    np.maximum.at(best, nodes.ravel(), np.repeat(priority, nodes.shape[1]))
    top = (priority[:, None] >= best[nodes] - TIE * np.abs(best[nodes])).all(axis=1)
    count = np.zeros(n_nodes, dtype=np.int64)
    np.add.at(count, nodes[top].ravel(), 1)
    return np.flatnonzero(top & (count[nodes] == 1).all(axis=1))


def equalise_valences(points, faces, rounds: int = 4, min_valence: int = MIN_VALENCE, max_valence: int = MAX_VALENCE,
                      quality_floor: float = QUALITY_FLOOR):
    """(faces, flips): edge flips (a, b) → (c, d) that lower Σ (k − 6)² over the quadrilateral's
    four nodes (a split leaves a valence-4 node, a collapse a valence-7/8 one), guarded like the
    ops of :func:`remesh` (no duplicate edge, no turn of a triangle by more than MAX_TURN, no
    triangle worse than min(``quality_floor``, the worse old one), valences within the bounds);
    independent, tie-free rounds (vectorised over the edges).

    >>> from cortex.mesh import icosphere
    >>> m = icosphere(162)
    >>> equalise_valences(m.points, m.faces)[1]             # 5s and 6s only: nothing to gain
    0
    """
    p = np.asarray(points, dtype=float)
    faces = np.asarray(faces, dtype=np.int64)
    n, total = len(p), 0
    cos_turn = np.cos(np.radians(MAX_TURN))
    for _ in range(int(rounds)):
        a, b, c, d, f1, f2 = edge_quads(faces, n)
        k = np.bincount(faces.ravel(), minlength=n)
        gain = ((k[a] - 6) ** 2 + (k[b] - 6) ** 2 + (k[c] - 6) ** 2 + (k[d] - 6) ** 2
                - (k[a] - 7) ** 2 - (k[b] - 7) ** 2 - (k[c] - 5) ** 2 - (k[d] - 5) ** 2)
        s = np.flatnonzero((gain > 0) & (k[a] > min_valence) & (k[b] > min_valence) & (k[c] < max_valence)
                           & (k[d] < max_valence) & (c != d))
        existing = np.sort(a * n + b)
        lo, hi = np.minimum(c[s], d[s]), np.maximum(c[s], d[s])
        pos = np.clip(np.searchsorted(existing, lo * n + hi), 0, len(existing) - 1)
        s = s[existing[pos] != lo * n + hi]
        old1, old2 = np.stack([a[s], b[s], c[s]], 1), np.stack([b[s], a[s], d[s]], 1)
        new1, new2 = np.stack([a[s], d[s], c[s]], 1), np.stack([b[s], c[s], d[s]], 1)
        n_old = _normals(p[old1]) + _normals(p[old2])
        ok = (np.einsum("mi,mi->m", _normals(p[new1]), _unit(n_old)) > cos_turn) & \
             (np.einsum("mi,mi->m", _normals(p[new2]), _unit(n_old)) > cos_turn)
        q_old = np.minimum(triangle_qualities(p, old1), triangle_qualities(p, old2))
        q_new = np.minimum(triangle_qualities(p, new1), triangle_qualities(p, new2))
        ok &= q_new >= np.minimum(float(quality_floor), q_old)
        s, q_new = s[ok], q_new[ok]
        take = _tie_free(gain[s] + q_new, np.stack([a[s], b[s], c[s], d[s]], axis=1), n)
        if not take.size:
            break
        faces = apply_flips(faces, tuple(x[s[take]] for x in (a, b, c, d, f1, f2)))
        total += int(take.size)
    return faces, total
