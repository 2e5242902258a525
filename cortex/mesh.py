"""Closed triangulated surfaces: validation, geometry and neighbourhoods.

A :class:`Mesh` is an immutable, validated, closed, connected, orientable
(2-manifold) triangle mesh whose faces are ordered counter-clockwise seen from
outside (right-hand rule -> outward normal). Everything derived from it
(areas, normals, edges, ordered 1-rings, padded 2-ring stencils, ...) is
computed lazily, vectorised with numpy, and cached.

Units: lengths are in whatever unit the points are given in (the package uses
the initial cell radius R, see MODEL.md section 1); areas are length**2,
volumes length**3, angles degrees where stated.

Constructors: :func:`icosphere`, :func:`ellipsoid`, :func:`irregular_sphere`,
:func:`read_mesh`.

Validation (in :class:`Mesh`), cheapest first; each check may assume the
previous ones passed. Every failure raises ``ValueError`` naming what is wrong
and where (the first few offending node/face indices):

1. shapes / dtypes (points (N,3) real numbers, faces (F,3) integers)
2. non-finite coordinates                      -> node indices
3. face indices out of range / negative        -> face indices
4. degenerate faces: repeated index, zero area -> face indices
5. duplicate faces (same vertex set)           -> face indices
6. unreferenced nodes                          -> node indices
7. open surface (boundary edges)               -> the edges' nodes
8. non-manifold edges (edge in > 2 faces)      -> the edges' nodes and faces
9. inconsistent orientation (edge traversed twice in one direction) -> faces
10. non-manifold vertex (faces around a vertex are not one closed fan) -> node
11. more than one connected component          -> component sizes, a node of each
12. inside-out (negative enclosed volume)      -> 'inside-out', suggests flipping
"""

from __future__ import annotations

import os
import warnings
from functools import cached_property

import numpy as np

from cortex import checks
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

__all__ = ["Mesh", "icosphere", "ellipsoid", "irregular_sphere", "read_mesh", "triangle_qualities"]

_MAX_SHOWN = 5  # offenders listed in error messages
_AREA_RTOL = 1e-12  # a face is degenerate if 2*area <= _AREA_RTOL * (longest edge)**2


def _show(idx, n_max=_MAX_SHOWN) -> str:
    """Format the first few entries of an index array for an error message."""
    idx = np.asarray(idx)
    head = ", ".join(str(v) for v in idx.reshape(len(idx), -1).tolist()[:n_max]) if idx.ndim > 1 else (
        ", ".join(str(int(v)) for v in idx[:n_max]))
    more = f" (and {len(idx) - n_max} more)" if len(idx) > n_max else ""
    return head + more


def _readonly(a: np.ndarray) -> np.ndarray:
    """Mark an array read-only and return it."""
    a.flags.writeable = False
    return a


def triangle_qualities(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Quality 4√3 A / (l₁² + l₂² + l₃²) of every triangle (1 equilateral, 0 degenerate), (F,).

    >>> m = icosphere(162)
    >>> bool(0.8 < triangle_qualities(m.points, m.faces).min() < 1.0)
    True
    """
    p = np.asarray(points, dtype=float)[faces]
    double_area = np.linalg.norm(_face_cross(points, faces), axis=1)
    return 2.0 * np.sqrt(3.0) * double_area / ((p[:, [1, 2, 0]] - p) ** 2).sum(axis=(1, 2))


def _face_cross(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(p1 - p0) x (p2 - p0) per face, shape (F,3); its norm is twice the face area."""
    p0, p1, p2 = points[faces[:, 0]], points[faces[:, 1]], points[faces[:, 2]]
    return np.cross(p1 - p0, p2 - p0)


# --------------------------------------------------------------------------- #
# The mesh
# --------------------------------------------------------------------------- #
class Mesh:
    """Validated closed, connected, outward-oriented triangle mesh (immutable).

    Parameters
    ----------
    points : array_like, (N,3)
        Node coordinates (any real numeric dtype; stored as float64).
    faces : array_like, (F,3)
        Integer node indices of each triangle, counter-clockwise seen from
        outside (stored as int64).

    Raises
    ------
    ValueError
        If the mesh is not a valid closed oriented 2-manifold (see module
        docstring for the list and order of the checks).

    Notes
    -----
    The arrays ``points`` and ``faces`` and all derived arrays are read-only;
    attributes cannot be re-assigned. Derived quantities are cached.
    """

    def __init__(self, points, faces):
        pts, fcs = _check_arrays(points, faces)
        object.__setattr__(self, "_points", _readonly(pts))
        object.__setattr__(self, "_faces", _readonly(fcs))
        # topological validation builds the half-edge twins and the ordered
        # rings anyway: keep them.
        twin, ring_ptr, ring_corner = _check_topology(pts, fcs)
        self.__dict__["_twin"] = _readonly(twin)
        self.__dict__["ring_ptr"] = _readonly(ring_ptr)
        self.__dict__["ring_idx"] = _readonly(fcs[:, [1, 2, 0]].ravel()[ring_corner])
        vol = self.volume
        if not vol > 0:
            raise ValueError(
                f"mesh is inside-out: enclosed volume {vol:.6g} <= 0 (faces are ordered "
                "clockwise seen from outside); flip the orientation, e.g. faces[:, ::-1]"
            )

    def __setattr__(self, name, value):
        raise AttributeError("Mesh is immutable")

    def __reduce__(self):
        # pickle/copy by re-construction (re-validates; derived caches rebuilt lazily)
        return (Mesh, (np.array(self._points), np.array(self._faces)))

    def __repr__(self) -> str:
        return f"Mesh(n_nodes={self.n_nodes}, n_faces={self.n_faces}, area={self.area:.6g})"

    # ---- basic data ------------------------------------------------------ #
    @property
    def points(self) -> np.ndarray:
        """(N,3) float64 node coordinates (read-only)."""
        return self._points

    @property
    def faces(self) -> np.ndarray:
        """(F,3) int64 node indices, CCW seen from outside (read-only)."""
        return self._faces

    @property
    def n_nodes(self) -> int:
        """Number of nodes N."""
        return self._points.shape[0]

    @property
    def n_faces(self) -> int:
        """Number of faces F."""
        return self._faces.shape[0]

    # ---- face geometry --------------------------------------------------- #
    @cached_property
    def _cross(self) -> np.ndarray:
        """(F,3) un-normalised face normals (p1-p0)x(p2-p0), norm = 2*area."""
        return _readonly(_face_cross(self._points, self._faces))

    @cached_property
    def face_areas(self) -> np.ndarray:
        """(F,) face areas [length^2]."""
        return _readonly(0.5 * np.linalg.norm(self._cross, axis=1))

    @cached_property
    def face_normals(self) -> np.ndarray:
        """(F,3) unit outward face normals."""
        return _readonly(self._cross / (2.0 * self.face_areas[:, None]))

    # ---- node geometry --------------------------------------------------- #
    @cached_property
    def node_areas(self) -> np.ndarray:
        """(N,) barycentric node areas: 1/3 of the adjacent face areas [length^2].

        ``node_areas.sum() == area`` (to round-off)."""
        w = np.repeat(self.face_areas / 3.0, 3)
        return _readonly(np.bincount(self._faces.ravel(), weights=w, minlength=self.n_nodes))

    @cached_property
    def vertex_normals(self) -> np.ndarray:
        """(N,3) unit vertex normals: area-weighted mean of adjacent face normals."""
        idx = self._faces.ravel()
        n = np.empty((self.n_nodes, 3))
        for c in range(3):  # loop over the 3 components, not over nodes
            n[:, c] = np.bincount(idx, weights=np.repeat(self._cross[:, c], 3), minlength=self.n_nodes)
        return _readonly(n / np.linalg.norm(n, axis=1, keepdims=True))

    # ---- edges ----------------------------------------------------------- #
    @cached_property
    def edges(self) -> np.ndarray:
        """(E,2) int64 unique undirected edges, rows sorted (i < j), lexicographic order.

        E = 3F/2 on a closed mesh."""
        src = self._faces.ravel()
        dst = self._faces[:, [1, 2, 0]].ravel()
        keep = src < dst  # each undirected edge has exactly one such half-edge
        e = np.stack([src[keep], dst[keep]], axis=1)
        e = e[np.lexsort((e[:, 1], e[:, 0]))]
        return _readonly(e)

    @cached_property
    def edge_lengths(self) -> np.ndarray:
        """(E,) edge lengths [length], same order as :attr:`edges`."""
        e = self.edges
        return _readonly(np.linalg.norm(self._points[e[:, 1]] - self._points[e[:, 0]], axis=1))

    @cached_property
    def mean_edge_length(self) -> float:
        """Mean edge length [length]."""
        return float(self.edge_lengths.mean())

    @cached_property
    def face_angles(self) -> np.ndarray:
        """(F,3) interior triangle angles [degrees] at faces[:, 0], faces[:, 1], faces[:, 2]."""
        p = self._points[self._faces]  # (F,3,3)
        a = p[:, [1, 2, 0]] - p  # edge to next vertex
        b = p[:, [2, 0, 1]] - p  # edge to previous vertex
        cos = np.einsum("fkc,fkc->fk", a, b) / (np.linalg.norm(a, axis=2) * np.linalg.norm(b, axis=2))
        return _readonly(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))

    def edge_stats(self) -> dict:
        """Mesh-quality summary.

        Returns
        -------
        dict with float entries ``min``, ``max``, ``mean``, ``std`` (edge lengths
        [length]), ``min_angle`` (smallest triangle angle [deg]) and int entries
        ``max_valence``, ``min_valence``.
        """
        el = self.edge_lengths
        return {
            "min": float(el.min()),
            "max": float(el.max()),
            "mean": float(el.mean()),
            "std": float(el.std()),
            "min_angle": float(self.face_angles.min()),
            "max_valence": int(self.valence.max()),
            "min_valence": int(self.valence.min()),
        }

    # ---- rings ----------------------------------------------------------- #
    # ring_ptr, ring_idx are set in __init__ (computed by the validation):
    #   ring_ptr (N+1,) int64, ring_idx (2E,) int64; ring_idx[ring_ptr[i]:ring_ptr[i+1]]
    #   is the 1-ring of node i ordered counter-clockwise about the outward
    #   normal, starting at the neighbour with the smallest index; consecutive
    #   entries (cyclically) share a face with i.

    @cached_property
    def valence(self) -> np.ndarray:
        """(N,) int64 number of 1-ring neighbours (= number of adjacent faces)."""
        return _readonly(np.diff(self.ring_ptr))

    def one_ring(self, i) -> np.ndarray:
        """Ordered (CCW about the outward normal) 1-ring of node ``i``: (valence[i],) int64 view."""
        i = int(i)
        if not 0 <= i < self.n_nodes:
            raise IndexError(f"node index {i} out of range [0, {self.n_nodes})")
        return self.ring_idx[self.ring_ptr[i]:self.ring_ptr[i + 1]]

    @cached_property
    def _padded_cache(self) -> dict:
        return self.topology_cache

    @cached_property
    def topology_cache(self) -> dict:
        """Results that depend only on the connectivity (padded rings, fit stencils, orderings,
        sparsity patterns), shared by every mesh made from this one by :meth:`moved`."""
        return {}

    def moved(self, points) -> "Mesh":
        """The same connectivity with new node positions (a time step's moved surface).

        Only the geometric checks are repeated (finite coordinates, no zero-area face, positive
        enclosed volume); the topology, its rings and :attr:`topology_cache` are shared, so
        work that depends only on the connectivity is done once per trajectory.

        >>> m = icosphere(162)
        >>> m2 = m.moved(1.1 * m.points)
        >>> round(m2.volume / m.volume, 6), m2.topology_cache is m.topology_cache
        (1.331, True)
        """
        pts = np.array(points, dtype=np.float64)
        if pts.shape != self._points.shape:
            raise ValueError(f"points must have shape {self._points.shape} (one per node), got {pts.shape}")
        bad = np.flatnonzero(~np.isfinite(pts).all(axis=1))
        if len(bad):
            raise ValueError(f"non-finite coordinates (NaN/inf) at {len(bad)} node(s): {_show(bad)}")
        cr = _face_cross(pts, self._faces)
        p = pts[self._faces]
        longest2 = ((p[:, [1, 2, 0]] - p) ** 2).sum(axis=2).max(axis=1)
        bad = np.flatnonzero(np.linalg.norm(cr, axis=1) <= _AREA_RTOL * longest2)
        if len(bad):
            raise ValueError(f"degenerate faces (zero area) in {len(bad)} face(s): {_show(bad)}")
        new = object.__new__(Mesh)
        object.__setattr__(new, "_points", _readonly(pts))
        object.__setattr__(new, "_faces", self._faces)
        for key in ("_twin", "ring_ptr", "ring_idx"):
            new.__dict__[key] = self.__dict__[key]
        for key in ("edges", "valence"):
            new.__dict__[key] = getattr(self, key)
        new.__dict__["topology_cache"] = self.topology_cache
        new.__dict__["_cross"] = _readonly(cr)
        if not new.volume > 0:
            raise ValueError(f"moved mesh is inside-out: enclosed volume {new.volume:.6g} <= 0")
        return new

    def padded_rings(self, order: int = 1):
        """Neighbourhoods of all nodes as a padded (N,K) array.

        Parameters
        ----------
        order : 1 or 2
            1: the ordered 1-ring (as :meth:`one_ring`). 2: the ordered 1-ring
            first, followed by the remaining 2-ring nodes (neighbours of
            neighbours, excluding the node itself), in order of first
            appearance when walking the 1-ring neighbours' rings in ring order.

        Returns
        -------
        idx : (N,K) int64, node indices padded with -1 (K = largest neighbourhood)
        mask : (N,K) bool, True where ``idx`` is a real node
        Both read-only and cached.
        """
        if order not in (1, 2):
            raise ValueError(f"padded_rings: order must be 1 or 2, got {order!r}")
        cache = self._padded_cache
        if order not in cache:
            n = self.n_nodes
            ptr, ring, val = self.ring_ptr, self.ring_idx, self.valence
            i1 = np.repeat(np.arange(n), val)
            pos1 = np.arange(len(ring)) - ptr[i1]
            if order == 1:
                rows, cols, vals, counts = i1, pos1, ring, val
            else:
                # neighbours of neighbours: for every 1-ring entry (i, j), all of ring(j)
                vj = val[ring]
                i2 = np.repeat(i1, vj)
                start = np.repeat(ptr[ring], vj)
                off = np.arange(len(i2)) - np.repeat(np.cumsum(vj) - vj, vj)
                k2 = ring[start + off]
                ii = np.concatenate([i1, i2])
                kk = np.concatenate([ring, k2])
                keep = kk != ii
                ii, kk = ii[keep], kk[keep]
                # for a fixed i, array position = priority (its 1-ring entries
                # come first, then its 2-ring candidates in walk order), so the
                # first occurrence of each (i, k) is the one to keep
                _, first = np.unique(ii * n + kk, return_index=True)
                first = np.sort(first)
                first = first[np.argsort(ii[first], kind="stable")]
                ii, kk = ii[first], kk[first]
                counts = np.bincount(ii, minlength=n)
                rows, vals = ii, kk
                cols = np.arange(len(ii)) - np.repeat(np.cumsum(counts) - counts, counts)
            idx = np.full((n, int(counts.max())), -1, dtype=np.int64)
            idx[rows, cols] = vals
            cache[order] = (_readonly(idx), _readonly(idx >= 0))
        return cache[order]

    # ---- global quantities ----------------------------------------------- #
    @cached_property
    def area(self) -> float:
        """Total surface area [length^2]."""
        return float(self.face_areas.sum())

    @cached_property
    def volume(self) -> float:
        """Enclosed volume [length^3]; positive for outward orientation (divergence theorem)."""
        c = self._points.mean(axis=0)  # translation reduces cancellation
        p = self._points - c
        f = self._faces
        return float(np.einsum("ij,ij->", p[f[:, 0]], np.cross(p[f[:, 1]], p[f[:, 2]])) / 6.0)

    @cached_property
    def centroid(self) -> np.ndarray:
        """(3,) area-weighted centroid of the surface (not of the enclosed volume)."""
        # Σ_f A_f (x_a + x_b + x_c)/3 = Σ_ν A_ν x_ν with the barycentric node areas (no (F, 3, 3) gather)
        return _readonly(self.node_areas @ self._points / self.area)

    # ---- export ---------------------------------------------------------- #
    def to_pyvista(self):
        """The mesh as a ``pyvista.PolyData`` (copies of points and faces)."""
        import pyvista as pv

        return pv.PolyData.from_regular_faces(self._points.copy(), self._faces.copy())


# --------------------------------------------------------------------------- #
# Validation
# --------------------------------------------------------------------------- #
def _check_distinct_points(pts: np.ndarray) -> None:
    """Refuse coincident nodes (to 1e-12 of the mesh size): a surface touching itself there."""
    extent = float(np.ptp(pts, axis=0).max()) or 1.0
    keys = np.round((pts - pts.min(axis=0)) / (extent * 1e-12)).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    shared = counts[inverse.ravel()] > 1
    if np.any(shared):
        nodes = np.flatnonzero(shared)
        groups = inverse.ravel()[nodes]
        first_group = nodes[groups == groups[0]]
        raise ValueError(
            f"duplicate points: {len(nodes)} nodes share {int(np.sum(counts > 1))} position(s), "
            f"e.g. nodes {first_group.tolist()} coincide (merge them or remove the extra nodes)"
        )


def _check_arrays(points, faces):
    """Checks 1-6 (shapes, dtypes, finiteness, indices, degenerate/duplicate faces,
    unreferenced nodes). Returns (points float64 (N,3), faces int64 (F,3)) copies."""
    pts = np.asarray(points)
    fcs = np.asarray(faces)
    if pts.dtype.kind not in "fiu":
        raise ValueError(f"points must be real numbers (float), got dtype {pts.dtype}")
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {pts.shape}")
    if fcs.dtype.kind not in "iu":
        raise ValueError(f"faces must be an integer array of node indices, got dtype {fcs.dtype}")
    if fcs.ndim != 2 or fcs.shape[1] != 3:
        raise ValueError(f"faces must have shape (F, 3) (triangles only), got {fcs.shape}")
    n, nf = pts.shape[0], fcs.shape[0]
    if n < 4 or nf < 4:
        raise ValueError(f"a closed surface needs >= 4 nodes and >= 4 faces, got N={n}, F={nf}")
    pts = np.array(pts, dtype=np.float64)  # copy

    bad = np.flatnonzero(~np.isfinite(pts).all(axis=1))
    if len(bad):
        raise ValueError(f"non-finite coordinates (NaN/inf) at {len(bad)} node(s): {_show(bad)}")
    _check_distinct_points(pts)

    bad = np.flatnonzero(((fcs < 0) | (fcs >= n)).any(axis=1))
    if len(bad):
        raise ValueError(
            f"face indices out of range [0, {n}) (negative or too large) in {len(bad)} face(s): "
            f"{_show(bad)}; first offender face {bad[0]} = {fcs[bad[0]].tolist()}"
        )
    fcs = np.array(fcs, dtype=np.int64)  # copy

    bad = np.flatnonzero((fcs[:, 0] == fcs[:, 1]) | (fcs[:, 1] == fcs[:, 2]) | (fcs[:, 2] == fcs[:, 0]))
    if len(bad):
        raise ValueError(
            f"degenerate faces (repeated node index) in {len(bad)} face(s): {_show(bad)}; "
            f"first offender face {bad[0]} = {fcs[bad[0]].tolist()}"
        )

    cr = _face_cross(pts, fcs)
    p = pts[fcs]
    longest2 = ((p[:, [1, 2, 0]] - p) ** 2).sum(axis=2).max(axis=1)
    bad = np.flatnonzero(np.linalg.norm(cr, axis=1) <= _AREA_RTOL * longest2)
    if len(bad):
        raise ValueError(f"degenerate faces (zero area) in {len(bad)} face(s): {_show(bad)}")

    srt = np.sort(fcs, axis=1)
    _, inv, cnt = np.unique(srt, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    bad = np.flatnonzero(cnt[inv] > 1)
    if len(bad):
        grp = inv[bad]
        o = np.argsort(grp, kind="stable")
        first = bad[o][: min(len(bad), 2 * _MAX_SHOWN)]
        raise ValueError(
            f"duplicate faces (same vertex set): {len(bad)} face(s) involved, e.g. faces "
            f"{_show(first, 2 * _MAX_SHOWN)} (grouped by vertex set; first set "
            f"{srt[bad[o][0]].tolist()})"
        )

    bad = np.flatnonzero(np.bincount(fcs.ravel(), minlength=n) == 0)
    if len(bad):
        raise ValueError(f"unreferenced nodes (in no face): {len(bad)} node(s): {_show(bad)}")
    return pts, fcs


def _check_topology(pts, fcs):
    """Checks 7-11 (closed, edge-manifold, consistently oriented, vertex-manifold,
    connected). Assumes :func:`_check_arrays` passed.

    Half-edge h = 3f + k goes faces[f,k] -> faces[f,(k+1)%3]; it is also
    'corner' h (node faces[f,k] in face f).

    Returns
    -------
    twin : (3F,) int64, the opposite half-edge of each half-edge
    ring_ptr : (N+1,) int64 CSR pointer of the rings
    ring_corner : (3F,) int64, corners grouped by node, in CCW fan order
    """
    n, nf = pts.shape[0], fcs.shape[0]
    src = fcs.ravel()
    dst = fcs[:, [1, 2, 0]].ravel()
    lo, hi = np.minimum(src, dst), np.maximum(src, dst)
    key = lo * n + hi
    order = np.argsort(key, kind="stable")
    sk = key[order]
    start = np.flatnonzero(np.r_[True, sk[1:] != sk[:-1]])
    cnt = np.diff(np.r_[start, len(sk)])

    if (cnt == 1).any():
        he = order[start[cnt == 1]]
        edges = np.stack([lo[he], hi[he]], axis=1)
        raise ValueError(
            f"open surface: {len(he)} boundary edge(s) (in only one face), nodes "
            f"{_show(edges)}; e.g. edge {edges[0].tolist()} of face {he[0] // 3}"
        )
    if (cnt > 2).any():
        g = np.flatnonzero(cnt > 2)
        he = order[start[g]]
        edges = np.stack([lo[he], hi[he]], axis=1)
        f0 = np.sort(order[start[g[0]]:start[g[0]] + cnt[g[0]]] // 3)
        raise ValueError(
            f"non-manifold edge(s): {len(he)} edge(s) shared by more than 2 faces, nodes "
            f"{_show(edges)}; edge {edges[0].tolist()} is in faces {f0.tolist()}"
        )

    h1, h2 = order[0::2], order[1::2]
    same = src[h1] == src[h2]
    if same.any():
        a, b = h1[same], h2[same]
        pairs = np.stack([a // 3, b // 3], axis=1)
        fid, fcnt = np.unique(pairs, return_counts=True)
        o = np.argsort(-fcnt, kind="stable")
        hint = ""
        if fcnt[o[0]] > 1:
            likely = fid[o][fcnt[o] > 1]
            hint = f"; faces in several such pairs (likely flipped): {_show(likely)}"
        raise ValueError(
            f"inconsistent orientation: {len(a)} edge(s) traversed twice in the same direction; "
            f"face pairs {_show(pairs)} (e.g. edge {src[a[0]]}->{dst[a[0]]} in faces "
            f"{a[0] // 3} and {b[0] // 3}){hint}"
        )
    twin = np.empty(3 * nf, dtype=np.int64)
    twin[h1] = h2
    twin[h2] = h1

    # Fan walk. Corner c = (f,k) of node v with next node a, previous node b.
    # The next corner CCW around v is the corner of v in the face across the
    # edge v-b: twin of half-edge b->v (= 3f + (k+2)%3).
    prev = (np.arange(3 * nf).reshape(nf, 3)[:, [2, 0, 1]]).ravel()
    nxt = twin[prev]
    val = np.bincount(src, minlength=n)
    ring_ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(val, out=ring_ptr[1:])
    by_node = np.lexsort((dst, src))  # corners grouped by node, smallest next-node first
    head = by_node[ring_ptr[:-1]]
    ring_corner = np.empty(3 * nf, dtype=np.int64)
    nodes = np.arange(n)
    cur = head.copy()
    bad = []
    s = 0
    while len(nodes):  # loop over ring positions (<= max valence), vectorised over nodes
        ring_corner[ring_ptr[nodes] + s] = cur
        cur = nxt[cur]
        s += 1
        early = (cur == head[nodes]) & (val[nodes] > s)
        if early.any():
            bad.append(nodes[early])
        keep = val[nodes] > s
        nodes, cur = nodes[keep], cur[keep]
    if bad:
        bad = np.sort(np.concatenate(bad))
        v = bad[0]
        raise ValueError(
            f"non-manifold vertex: the faces around {len(bad)} node(s) {_show(bad)} do not form "
            f"a single closed fan (e.g. two surfaces touching at a vertex); node {v} has "
            f"{val[v]} faces in more than one fan"
        )

    e = src < dst
    adj = sp.coo_matrix((np.ones(int(e.sum())), (src[e], dst[e])), shape=(n, n))
    ncomp, labels = connected_components(adj, directed=False)
    if ncomp > 1:
        sizes = np.bincount(labels)
        reps = np.unique(labels, return_index=True)[1]
        raise ValueError(
            f"mesh has {ncomp} connected components (must be one closed surface); component "
            f"sizes {_show(sizes)} nodes; one node of each: {_show(reps)}"
        )
    return twin, ring_ptr, ring_corner


# --------------------------------------------------------------------------- #
# Constructors
# --------------------------------------------------------------------------- #
def _icosahedron():
    """Unit icosahedron: points (12,3) on the unit sphere, faces (20,3) oriented outward."""
    t = (1.0 + 5.0**0.5) / 2.0
    p = np.array(
        [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0],
         [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
         [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], dtype=np.float64)
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    f = np.array(
        [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
         [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
         [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
         [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], dtype=np.int64)
    return p, _orient_outward(p, f)


def _orient_outward(points, faces, center=(0.0, 0.0, 0.0)):
    """Flip faces whose normal points towards ``center`` (valid for star-shaped surfaces)."""
    c = points[faces].mean(axis=1) - np.asarray(center)
    flip = np.einsum("ij,ij->i", _face_cross(points, faces), c) < 0
    faces = faces.copy()
    faces[flip] = faces[flip][:, ::-1]
    return faces


def _subdivide(points, faces):
    """One 4:1 subdivision with shared edge midpoints projected onto the unit sphere.

    points (N,3), faces (F,3) -> points (N+E,3), faces (4F,3); orientation preserved."""
    n = len(points)
    a, b, c = faces[:, 0], faces[:, 1], faces[:, 2]
    he = np.stack([np.stack([a, b], 1), np.stack([b, c], 1), np.stack([c, a], 1)], axis=1)  # (F,3,2)
    key = np.sort(he, axis=2).reshape(-1, 2)
    uniq, inv = np.unique(key[:, 0] * n + key[:, 1], return_inverse=True)
    lo, hi = uniq // n, uniq % n
    mid = points[lo] + points[hi]
    mid /= np.linalg.norm(mid, axis=1, keepdims=True)
    m = (n + inv).reshape(-1, 3)
    mab, mbc, mca = m[:, 0], m[:, 1], m[:, 2]
    new = np.concatenate(
        [np.stack(s, 1) for s in ((a, mab, mca), (b, mbc, mab), (c, mca, mbc), (mab, mbc, mca))])
    return np.concatenate([points, mid]), new


def _allowed_icosphere_sizes(k_max=9):
    return [10 * 4**k + 2 for k in range(k_max + 1)]


def _unit_icosphere(n_nodes):
    """Unit-sphere icosphere arrays (points (N,3), faces (F,3)); ValueError for bad n_nodes."""
    allowed = _allowed_icosphere_sizes()
    try:
        ok = int(n_nodes) == n_nodes and int(n_nodes) in allowed
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(
            f"icosphere: n_nodes={n_nodes!r} is not 10*4**k + 2; allowed values are "
            f"{', '.join(map(str, allowed))}, ..."
        )
    p, f = _icosahedron()
    for _ in range(allowed.index(int(n_nodes))):
        p, f = _subdivide(p, f)
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    return p, f


def _check_center(center) -> np.ndarray:
    try:
        c = np.asarray(center, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"center must be three finite coordinates, got {center!r}") from None
    if c.shape != (3,) or not np.isfinite(c).all():
        raise ValueError(f"center must be three finite coordinates, got {center!r}")
    return c


def icosphere(n_nodes: int = 2562, radius: float = 1.0, center=(0.0, 0.0, 0.0)) -> Mesh:
    """Subdivided icosahedron projected onto a sphere.

    Parameters
    ----------
    n_nodes : int, 10*4**k + 2 (12, 42, 162, 642, 2562, 10242, 40962, ...)
    radius : float [length]
    center : (3,) [length]

    Returns
    -------
    Mesh with N = n_nodes, F = 2N - 4, E = 3N - 6; every node at distance
    ``radius`` from ``center`` (to round-off); edge midpoints shared between
    faces; each subdivision level is projected onto the sphere.

    Raises
    ------
    ValueError if n_nodes is not of the form 10*4**k + 2.
    """
    radius = checks.positive("radius", radius)
    center = _check_center(center)
    p, f = _unit_icosphere(n_nodes)
    return Mesh(p * radius + center, f)


def ellipsoid(n_nodes: int = 2562, axes=(1.0, 1.0, 1.0)) -> Mesh:
    """Icosphere with ``n_nodes`` nodes scaled by the semi-axes ``axes`` = (a, b, c) along x, y, z.

    Centred at the origin; nodes satisfy (x/a)^2 + (y/b)^2 + (z/c)^2 = 1. Semi-axes in [length], > 0."""
    try:
        ax = np.asarray(axes, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"ellipsoid: axes must be three positive semi-axes, got {axes!r}") from None
    if ax.shape != (3,) or not (np.isfinite(ax) & (ax > 0)).all():
        raise ValueError(f"ellipsoid: axes must be three positive finite semi-axes, got {axes!r}")
    p, f = _unit_icosphere(n_nodes)
    return Mesh(p * ax, f)


def _fibonacci_sphere(n):
    """(n,3) Fibonacci-spiral points on the unit sphere."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (3.0 - 5.0**0.5) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def _hull_faces(points):
    """Convex-hull triangulation of points on the unit sphere, oriented outward."""
    from scipy.spatial import ConvexHull

    return _orient_outward(points, ConvexHull(points).simplices.astype(np.int64))


def _flip_to_valence4(points, faces, n_flips, rng):
    """Edge flips that turn up to ``n_flips`` valence-5 nodes into valence-4 nodes.

    A flip of edge (i, j) between faces (i, j, k) and (j, i, l) replaces them by
    (i, l, k) and (l, j, k): valences of i, j drop by one, of k, l rise by one.
    Only flips with val[i] == 5, val[j] >= 6, val[k], val[l] <= 6 and a new edge
    k-l not already present are used, and the chosen flips are made
    independent (no node of one flip within the 1-ring of another's), so they
    can be applied simultaneously. Orientation is preserved.
    """
    n, nf = len(points), len(faces)
    val = np.bincount(faces.ravel(), minlength=n)
    src = faces.ravel()
    dst = faces[:, [1, 2, 0]].ravel()
    opp = faces[:, [2, 0, 1]].ravel()  # third node of the face of half-edge h
    key = src * n + dst
    order = np.argsort(key)
    # twin of half-edge h (i->j) is the half-edge j->i
    tw = order[np.searchsorted(key[order], dst * n + src)]
    i, j, k, l = src, dst, opp, opp[tw]
    edge_keys = np.sort(key)
    kl = np.minimum(k, l) * n + np.maximum(k, l)
    pos = np.clip(np.searchsorted(edge_keys, kl), 0, len(edge_keys) - 1)
    cand = (val[i] == 5) & (val[j] >= 6) & (val[k] <= 6) & (val[l] <= 6) & (edge_keys[pos] != kl)
    cand = rng.permutation(np.flatnonzero(cand))
    # nodes touched by each candidate flip and their 1-rings must be disjoint
    # between chosen flips; greedy over a shuffled candidate list (a loop over
    # a few hundred candidates at most, only while fewer than n_flips chosen)
    nbr = sp.csr_matrix((np.ones(3 * nf, bool), (src, dst)), shape=(n, n))
    used = np.zeros(n, bool)
    chosen = []
    for h in cand:
        if len(chosen) >= n_flips:
            break
        q = np.array([i[h], j[h], k[h], l[h]])
        if used[q].any():
            continue
        chosen.append(h)
        used[q] = True
        used[nbr[q].indices] = True
    if not chosen:
        return faces
    h = np.array(chosen)
    fa, fb = h // 3, tw[h] // 3
    faces = faces.copy()
    faces[fa] = np.stack([i[h], l[h], k[h]], axis=1)
    faces[fb] = np.stack([l[h], j[h], k[h]], axis=1)
    return faces


def _smooth_on_sphere(points, faces, n_iter=10, step=0.5):
    """Umbrella (Laplacian) smoothing with re-projection onto the unit sphere.

    points (N,3) unit vectors, faces (F,3) fixed; returns new (N,3) unit vectors."""
    n = len(points)
    src = faces.ravel()
    dst = faces[:, [1, 2, 0]].ravel()
    adj = sp.csr_matrix((np.ones(len(src)), (src, dst)), shape=(n, n))
    adj.data[:] = 1.0
    deg = np.asarray(adj.sum(axis=1)).ravel()
    p = points.copy()
    for _ in range(n_iter):  # iterations, each vectorised over nodes
        p = p + step * (adj @ p / deg[:, None] - p)
        p /= np.linalg.norm(p, axis=1, keepdims=True)
    return p


def irregular_sphere(n_nodes: int, radius: float = 1.0, seed: int = 0) -> Mesh:
    """A non-icosphere triangulation of the sphere with irregular valences.

    Construction: Fibonacci-spiral points with a seeded random tangential
    jitter (0.15 of the mean spacing), triangulated by their convex hull
    (= spherical Delaunay; valences 5, 6, 7 and occasionally 4 or 8), faces
    oriented outward. Then about n_nodes/250 (at least 2) valence-5 nodes are
    turned into valence-4 nodes by edge flips, and the points are relaxed by
    a few steps of umbrella smoothing on the sphere (connectivity fixed) to
    restore the triangle quality. A draw that ends up with a valence-3 node
    or a triangle angle below 15 deg is rejected and redrawn from the same
    random stream, so the result depends only on ``n_nodes`` and ``seed``
    (after 20 rejected draws the best one is returned; this has not been
    seen to happen for 50 <= n_nodes <= 40962).

    Parameters
    ----------
    n_nodes : int >= 12, exact number of nodes
    radius : float [length]
    seed : int, random seed

    Returns
    -------
    Mesh with exactly ``n_nodes`` nodes on the sphere of radius ``radius``
    centred at the origin; typically valences 4..8 and min angle > ~20 deg.
    """
    n = checks.integer("n_nodes", n_nodes, 12)
    radius = checks.positive("radius", radius)
    rng = np.random.default_rng(checks.integer("seed", seed, 0))
    base = _fibonacci_sphere(n)
    h = np.sqrt(4.0 * np.pi / n)  # mean spacing on the unit sphere
    best = None
    for _attempt in range(20):  # rejection loop over draws (not over nodes/faces)
        jit = rng.normal(scale=0.15 * h, size=(n, 3))
        jit -= np.einsum("ij,ij->i", jit, base)[:, None] * base  # tangential
        p = base + jit
        p /= np.linalg.norm(p, axis=1, keepdims=True)
        f = _hull_faces(p)
        f = _flip_to_valence4(p, f, max(2, n // 250), rng)
        p = _smooth_on_sphere(p, f)
        f = _orient_outward(p, f)
        val = np.bincount(f.ravel(), minlength=n)
        ang = _min_angle(p, f)
        score = ang if val.min() >= 4 else ang - 90.0
        if best is None or score > best[2]:
            best = (p, f, score)
        if val.min() >= 4 and ang > 15.0:
            break
    p, f = best[0], best[1]
    return Mesh(p * float(radius), f)


def _min_angle(points, faces) -> float:
    """Smallest interior triangle angle [deg] of a triangle set."""
    p = points[faces]
    a = p[:, [1, 2, 0]] - p
    b = p[:, [2, 0, 1]] - p
    cos = np.einsum("fkc,fkc->fk", a, b) / (np.linalg.norm(a, axis=2) * np.linalg.norm(b, axis=2))
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))).min())


def read_mesh(path) -> Mesh:
    """Read a closed triangle mesh from a file via ``pyvista.read``.

    Formats: anything pyvista reads, in particular .vtk, .vtp, .vtu, .ply,
    .stl, .obj. The surface of volumetric/unstructured data is taken with
    ``extract_surface()``. STL files store each triangle separately, so their
    duplicate points are merged (``PolyData.clean()``); other formats are
    taken as they are (duplicate points there are reported by validation).

    Non-triangle cells (quads, polygons, lines, vertices, strips) are REFUSED
    with a ValueError rather than silently triangulated; use e.g.
    ``pyvista.read(path).triangulate()`` and build a :class:`Mesh` yourself
    if that is what you want.

    Parameters
    ----------
    path : str or os.PathLike

    A closed, consistently oriented mesh that is inside-out (faces clockwise
    seen from outside) is flipped with a UserWarning; :class:`Mesh` given
    such arrays refuses them.

    Raises
    ------
    FileNotFoundError if ``path`` does not exist; ValueError if the content is
    not a single valid closed triangle mesh.
    """
    import pyvista as pv

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"read_mesh: no such file: {path!r}")
    try:
        data = pv.read(path)
    except (OSError, RuntimeError, ValueError, TypeError) as exc:
        reason = " ".join(str(exc).split())  # one line
        raise ValueError(f"read_mesh: {path!r} is not a readable mesh file ({reason})") from None
    if isinstance(data, pv.MultiBlock):
        raise ValueError(f"read_mesh: {path!r} contains a MultiBlock dataset, expected one surface")
    if not isinstance(data, pv.PolyData):
        data = data.extract_surface()
    if path.lower().endswith(".stl"):
        data = data.clean(point_merging=True, tolerance=0.0, absolute=True,
                          lines_to_points=False, polys_to_lines=False, strips_to_polys=False)
    n_other = data.n_verts + data.n_lines + data.n_strips
    if data.n_cells == 0:
        raise ValueError(f"read_mesh: {path!r} contains no cells")
    if n_other or not data.is_all_triangles:
        raise ValueError(
            f"read_mesh: {path!r} has non-triangle cells ({data.n_cells} cells, of which "
            f"{data.n_verts} vertices, {data.n_lines} lines, {data.n_strips} strips, the rest "
            "polygons not all triangles); refusing to "
            "guess -- triangulate first (e.g. pyvista.read(path).triangulate())"
        )
    faces = np.asarray(data.regular_faces, dtype=np.int64)
    points = np.asarray(data.points, dtype=np.float64)
    try:
        return Mesh(points, faces)
    except ValueError as exc:
        # closed and consistently oriented (the inside-out test comes last), only the wrong way
        # round (e.g. pyvista's ParametricEllipsoid): flip it, as a file's orientation is a convention
        if not str(exc).startswith("mesh is inside-out"):
            raise
    warnings.warn(f"read_mesh: {path!r} is inside-out (its faces are clockwise seen from outside); "
                  "flipped the orientation of every face", UserWarning, stacklevel=2)
    return Mesh(points, faces[:, ::-1])
