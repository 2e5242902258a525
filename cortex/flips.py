"""Edge flips: connectivity changes of a closed triangle mesh that keep N and the face count.

Why.  The tangential relaxation of :mod:`cortex.regularise` slides nodes with a *fixed*
connectivity, so the rows of nodes of a deepening furrow cannot rearrange: at furrow radius
0.23 R the neck's triangles are 0.014 × 0.12 R (2562 nodes, bdf2), needles no sliding of their
corners can cure.  A flip replaces the diagonal of the quadrilateral of two triangles by the
other one, so nodes can leave a squeezed ring row and a stretched row can gain nodes.

Criterion (Lawson's local Delaunay flip, C. L. Lawson, "Software for C¹ surface
interpolation", in *Mathematical Software III*, Academic Press 1977, pp. 161–194; on surfaces
the criterion of the intrinsic Delaunay triangulation, A. I. Bobenko & B. A. Springborn,
"A discrete Laplace–Beltrami operator for simplicial surfaces", Discrete Comput. Geom. 38,
740–756, 2007, evaluated with the angles of the two current triangles): the edge (a, b) shared
by the triangles (a, b, c) and (b, a, d) is flipped to (c, d) when the angles opposite it sum
to more than π,

    ∠acb + ∠adb > π + DELAUNAY_TOL.

In the plane repeated such flips reach the Delaunay triangulation, which maximises the smallest
angle; on a curved surface the two new triangles are not coplanar with the old, so every flip
must also pass these guards:

* it must raise the smaller of the two triangles' smallest angles (no flip back and forth);
* no node may fall below ``min_valence`` (a and b lose a neighbour; default 4, never < 3);
* c ≠ d and (c, d) must not already be an edge (no duplicate edge, the mesh stays a manifold);
* no fold: both new triangles' normals point to the side of the old pair's mean normal, and the
  new hinge is not sharper than ``max_dihedral`` (or than the old hinge, if that was sharper) —
  a flip across a strongly curved quadrilateral changes the polyhedral surface by the
  tetrahedron (a, b, c, d).
* orientation is kept: (a, b, c), (b, a, d) → (a, d, c), (b, c, d), both counter-clockwise seen
  from outside like the old pair.

The flips of one round have disjoint node sets {a, b, c, d} (a node's candidates are ordered by
their excess angle, and a candidate is taken when it is first at each of its four nodes: a
deterministic independent set), so they are applied together; a few rounds are repeated
while any candidate is left.  Flips move no node: every nodal field stays as it is.

Units: lengths as the points; angles in radians (``max_dihedral`` in degrees).

>>> import numpy as np
>>> from cortex.mesh import icosphere
>>> m = icosphere(642)
>>> faces, n = flip_edges(m.points, m.faces)     # an icosphere is Delaunay already
>>> n, bool(np.array_equal(faces, m.faces))
(0, True)
"""

from __future__ import annotations

import numpy as np

__all__ = ["DELAUNAY_TOL", "flip_candidates", "flip_edges", "apply_flips", "edge_quads"]

#: A flip needs ∠acb + ∠adb > π + DELAUNAY_TOL [rad] (no flips of cocircular quadrilaterals).
DELAUNAY_TOL = 1e-9


def edge_quads(faces: np.ndarray, n_nodes: int):
    """Every interior edge once, as its quadrilateral: (a, b, c, d, f1, f2), int arrays (E,).

    The edge a→b is a half-edge of face f1 = (a, b, c) (up to rotation) and b→a of f2 = (b, a, d).
    """
    faces = np.asarray(faces, dtype=np.int64)
    src, dst, opp = faces.ravel(), faces[:, [1, 2, 0]].ravel(), faces[:, [2, 0, 1]].ravel()
    key = src * n_nodes + dst
    order = np.argsort(key, kind="stable")
    twin = order[np.searchsorted(key[order], dst * n_nodes + src)]
    h = np.flatnonzero(src < dst)
    t = twin[h]
    return src[h], dst[h], opp[h], opp[t], h // 3, t // 3


def _angle(at, p, q):
    """Angle (rad) at ``at`` between the directions to ``p`` and to ``q`` (arrays (M, 3))."""
    u, v = p - at, q - at
    return np.arctan2(np.linalg.norm(np.cross(u, v), axis=1), np.einsum("mi,mi->m", u, v))


def _min_angles(x, y, z):
    """Smallest angle of each triangle (x, y, z), (M,)."""
    return np.minimum(np.minimum(_angle(x, y, z), _angle(y, z, x)), _angle(z, x, y))


def _unit(v):
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)


def flip_candidates(points: np.ndarray, faces: np.ndarray, min_valence: int = 4, max_dihedral: float = 30.0,
                    tolerance: float = DELAUNAY_TOL):
    """The edges a Delaunay flip would change, with every guard of the module docstring passed:
    (quads, excess) — ``quads`` the tuple of :func:`edge_quads` restricted to them and
    ``excess`` = ∠acb + ∠adb − π > ``tolerance`` (rad) of each."""
    if int(min_valence) < 3:
        raise ValueError(f"mesh.regularisation flips: min_valence must be >= 3, got {min_valence!r}")
    p = np.asarray(points, dtype=float)
    n = len(p)
    a, b, c, d, f1, f2 = edge_quads(faces, n)
    pa, pb, pc, pd = p[a], p[b], p[c], p[d]
    excess = _angle(pc, pa, pb) + _angle(pd, pb, pa) - np.pi
    # the other guards on the Delaunay-violating edges only (few on a good mesh)
    s = np.flatnonzero(excess > float(tolerance))
    valence = np.bincount(np.asarray(faces).ravel(), minlength=n)
    ok = (valence[a[s]] > min_valence) & (valence[b[s]] > min_valence) & (c[s] != d[s])
    # the new edge must not exist already (a < b: every edge's key once)
    existing = np.sort(a * n + b)
    lo, hi = np.minimum(c[s], d[s]), np.maximum(c[s], d[s])
    pos = np.clip(np.searchsorted(existing, lo * n + hi), 0, len(existing) - 1)
    ok &= existing[pos] != lo * n + hi
    s = s[ok]
    pa, pb, pc, pd = pa[s], pb[s], pc[s], pd[s]
    # no fold, no sharp new hinge
    n1, n2 = _unit(np.cross(pb - pa, pc - pa)), _unit(np.cross(pa - pb, pd - pb))
    m1, m2 = _unit(np.cross(pd - pa, pc - pa)), _unit(np.cross(pc - pb, pd - pb))
    mean = n1 + n2
    good = (np.einsum("mi,mi->m", m1, mean) > 0) & (np.einsum("mi,mi->m", m2, mean) > 0)
    cos_new, cos_old = np.einsum("mi,mi->m", m1, m2), np.einsum("mi,mi->m", n1, n2)
    good &= cos_new >= np.minimum(cos_old, np.cos(np.radians(float(max_dihedral))))
    # the smallest angle of the pair must grow
    good &= np.minimum(_min_angles(pa, pd, pc), _min_angles(pb, pc, pd)) > \
        np.minimum(_min_angles(pa, pb, pc), _min_angles(pb, pa, pd)) + 1e-12
    keep = s[good]
    return tuple(x[keep] for x in (a, b, c, d, f1, f2)), excess[keep]


def _independent(quads, excess, n_nodes: int) -> np.ndarray:
    """Indices of candidates with pairwise disjoint node sets: each taken candidate is the first
    (largest excess; ties: the lower index) among the candidates at each of its four nodes."""
    m = len(excess)
    if m == 0:
        return np.zeros(0, dtype=np.int64)
    rank = np.empty(m, dtype=np.int64)
    rank[np.lexsort((-np.arange(m), excess))] = np.arange(m)  # unique, higher = first
    nodes = np.stack(quads[:4], axis=1)  # (M, 4)
    best = np.full(n_nodes, -1, dtype=np.int64)
    np.maximum.at(best, nodes.ravel(), np.repeat(rank, 4))
    return np.flatnonzero((best[nodes] == rank[:, None]).all(axis=1))


def apply_flips(faces: np.ndarray, quads) -> np.ndarray:
    """``faces`` with the edges of ``quads`` (non-overlapping, from :func:`edge_quads`) flipped:
    (a, b, c), (b, a, d) → (a, d, c), (b, c, d) (orientation kept).

    >>> quad = np.array([[0, 1, 2], [1, 0, 3]])       # the diagonal 0-1 of the quad 0, 3, 1, 2
    >>> one = lambda *v: tuple(np.array([x]) for x in v)
    >>> apply_flips(quad, one(0, 1, 2, 3, 0, 1)).tolist()  # (a, b, c, d, f1, f2)
    [[0, 3, 2], [1, 2, 3]]
    """
    a, b, c, d, f1, f2 = quads
    out = np.array(faces, dtype=np.int64, copy=True)
    out[f1] = np.stack([a, d, c], axis=1)
    out[f2] = np.stack([b, c, d], axis=1)
    return out


def flip_edges(points: np.ndarray, faces: np.ndarray, rounds: int = 8, min_valence: int = 4,
               max_dihedral: float = 30.0, tolerance: float = DELAUNAY_TOL) -> tuple[np.ndarray, int]:
    """(faces, number of flips): up to ``rounds`` rounds of independent Delaunay flips (module
    docstring) of the closed mesh (``points`` (N, 3), ``faces`` (F, 3) counter-clockwise from
    outside).  The input arrays are not changed; N, F, the Euler characteristic and the
    orientation are kept.  ``tolerance`` [rad]: the excess angle a flip needs (a hysteresis:
    0.2 rad flipped 2562-node furrow edges less often, see :mod:`cortex.regularise`)."""
    faces = np.asarray(faces, dtype=np.int64)
    n, total = len(points), 0
    for _ in range(int(rounds)):  # a few rounds, each vectorised over the edges
        quads, excess = flip_candidates(points, faces, min_valence, max_dihedral, tolerance)
        take = _independent(quads, excess, n)
        if take.size == 0:
            break
        faces = apply_flips(faces, tuple(q[take] for q in quads))
        total += int(take.size)
    return faces, total
