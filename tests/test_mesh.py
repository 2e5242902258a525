"""Tests for cortex.mesh: constructors, geometry, rings, validation, I/O."""

import warnings

import numpy as np
import pytest

from cortex.mesh import Mesh, ellipsoid, icosphere, irregular_sphere, read_mesh


@pytest.fixture(scope="module")
def ico162():
    return icosphere(162)


@pytest.fixture(scope="module")
def ico2562():
    return icosphere(2562)


@pytest.fixture(scope="module")
def irr2000():
    return irregular_sphere(2000, seed=0)


def _arrays(m):
    return np.array(m.points), np.array(m.faces)


# --------------------------------------------------------------------------- #
# icosphere
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("k", range(6))
def test_icosphere_counts(k):
    n = 10 * 4**k + 2
    m = icosphere(n)
    assert m.n_nodes == n
    assert m.n_faces == 2 * n - 4
    assert len(m.edges) == 3 * m.n_faces // 2
    assert m.n_nodes - len(m.edges) + m.n_faces == 2
    assert m.points.dtype == np.float64 and m.faces.dtype == np.int64
    assert np.all(m.edges[:, 0] < m.edges[:, 1])
    assert len(np.unique(m.edges, axis=0)) == len(m.edges)
    # valences: 12 nodes of valence 5, the rest 6
    assert np.sum(m.valence == 5) == 12 and np.all((m.valence == 5) | (m.valence == 6))
    assert m.valence.sum() == 2 * len(m.edges)


def test_icosphere_on_sphere():
    c = np.array([0.3, -1.0, 2.0])
    m = icosphere(642, radius=2.5, center=c)
    r = np.linalg.norm(m.points - c, axis=1)
    np.testing.assert_allclose(r, 2.5, rtol=1e-14)
    np.testing.assert_allclose(m.centroid, c, atol=1e-12)


def test_icosphere_area_volume_converge():
    r = 1.7
    a_err, v_err = [], []
    for n in (162, 642, 2562, 10242):
        m = icosphere(n, radius=r)
        a_err.append(abs(m.area / (4 * np.pi * r**2) - 1))
        v_err.append(abs(m.volume / (4 / 3 * np.pi * r**3) - 1))
        np.testing.assert_allclose(m.node_areas.sum(), m.area, rtol=1e-13)
        assert m.volume > 0
    # second order: errors drop ~4x per level
    assert np.all(np.diff(np.log(a_err)) < -1.2)
    assert np.all(np.diff(np.log(v_err)) < -1.2)
    # at 2562 nodes: area -0.12 %, volume -0.22 % (inscribed polyhedron)
    m = icosphere(2562, radius=r)
    assert m.area == pytest.approx(4 * np.pi * r**2, rel=2e-3)
    assert m.volume == pytest.approx(4 / 3 * np.pi * r**3, rel=3e-3)
    assert m.area < 4 * np.pi * r**2 and m.volume < 4 / 3 * np.pi * r**3


def test_icosphere_bad_n_nodes():
    with pytest.raises(ValueError, match="n_nodes") as e:
        icosphere(100)
    assert "2562" in str(e.value)  # lists allowed values
    with pytest.raises(ValueError, match="n_nodes"):
        icosphere(2562.5)


def test_icosphere_40962_is_a_valid_mesh():
    # (its construction time is a benchmark's business, not a unit test's: cortex bench scaling)
    m = icosphere(40962)
    assert m.n_nodes == 40962 and m.n_faces == 2 * 40962 - 4
    assert m.volume == pytest.approx(4 / 3 * np.pi, rel=1e-3)


def test_ellipsoid():
    ax = (1.0, 2.0, 0.5)
    m = ellipsoid(2562, ax)
    q = ((m.points / ax) ** 2).sum(axis=1)
    np.testing.assert_allclose(q, 1.0, rtol=1e-13)
    assert m.volume == pytest.approx(4 / 3 * np.pi * np.prod(ax), rel=3e-3)
    assert np.all(np.einsum("ij,ij->i", m.vertex_normals, m.points / np.square(ax)) > 0)
    with pytest.raises(ValueError, match="axes"):
        ellipsoid(162, (1.0, -1.0, 1.0))


# --------------------------------------------------------------------------- #
# geometry
# --------------------------------------------------------------------------- #
def test_normals_outward(ico2562, irr2000):
    for m in (ico2562, irr2000):
        fc = m.points[m.faces].mean(axis=1)
        assert np.all(np.einsum("ij,ij->i", m.face_normals, fc) > 0)
        assert np.all(np.einsum("ij,ij->i", m.vertex_normals, m.points) > 0)
        np.testing.assert_allclose(np.linalg.norm(m.face_normals, axis=1), 1.0, rtol=1e-14)
        np.testing.assert_allclose(np.linalg.norm(m.vertex_normals, axis=1), 1.0, rtol=1e-14)
    # on the icosphere the vertex normal is close to the radial direction
    cos = np.einsum("ij,ij->i", ico2562.vertex_normals, ico2562.points)
    assert cos.min() > 0.9999


def test_face_areas_and_node_areas(ico162):
    m = ico162
    p = m.points[m.faces]
    a = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    np.testing.assert_allclose(m.face_areas, a)
    ref = np.zeros(m.n_nodes)
    np.add.at(ref, m.faces.ravel(), np.repeat(a / 3, 3))
    np.testing.assert_allclose(m.node_areas, ref)


def test_edge_stats(ico2562):
    s = ico2562.edge_stats()
    assert set(s) >= {"min", "max", "mean", "std", "min_angle", "max_valence", "min_valence"}
    assert s["min"] <= s["mean"] <= s["max"]
    assert s["mean"] == pytest.approx(ico2562.mean_edge_length)
    assert 50 < s["min_angle"] < 60
    assert (s["min_valence"], s["max_valence"]) == (5, 6)
    np.testing.assert_allclose(ico2562.face_angles.sum(axis=1), 180.0)


def test_immutable(ico162):
    m = ico162
    with pytest.raises(ValueError):
        m.points[0, 0] = 1.0
    with pytest.raises(ValueError):
        m.faces[0, 0] = 1
    with pytest.raises(ValueError):
        m.node_areas[0] = 1.0
    with pytest.raises(AttributeError):
        m.points = np.zeros((3, 3))


def test_pickle_copy(ico162):
    import copy
    import pickle

    for m in (pickle.loads(pickle.dumps(ico162)), copy.deepcopy(ico162)):
        np.testing.assert_array_equal(m.points, ico162.points)
        np.testing.assert_array_equal(m.ring_idx, ico162.ring_idx)
        assert not m.points.flags.writeable


def test_input_not_aliased():
    p, f = _arrays(icosphere(42))
    m = Mesh(p, f)
    p[0] = 10.0
    f[0] = 0
    assert np.linalg.norm(m.points[0]) == pytest.approx(1.0)
    assert len(set(m.faces[0])) == 3


def test_to_pyvista(ico162):
    pytest.importorskip("pyvista")
    pd = ico162.to_pyvista()
    assert pd.n_points == 162 and pd.n_cells == 320
    np.testing.assert_array_equal(pd.regular_faces, ico162.faces)


# --------------------------------------------------------------------------- #
# rings
# --------------------------------------------------------------------------- #
def _check_rings(m, smooth=True):
    n = m.n_nodes
    assert m.ring_ptr.shape == (n + 1,) and m.ring_ptr[0] == 0
    assert m.ring_ptr[-1] == len(m.ring_idx) == 2 * len(m.edges)
    np.testing.assert_array_equal(np.diff(m.ring_ptr), m.valence)
    # the ring as a set equals the edge neighbours
    i = np.repeat(np.arange(n), m.valence)
    pairs = np.sort(np.stack([i, m.ring_idx], 1), axis=1)
    assert len(np.unique(pairs, axis=0)) == len(m.edges)
    np.testing.assert_array_equal(np.unique(pairs, axis=0), m.edges)
    # consecutive ring nodes (cyclic) j, k: (i, j, k) is a face with this
    # orientation, and (j - i) x (k - i) . n_i > 0
    nxt_pos = np.arange(len(m.ring_idx)) + 1
    nxt_pos[m.ring_ptr[1:] - 1] = m.ring_ptr[:-1]
    j, k = m.ring_idx, m.ring_idx[nxt_pos]
    faces = {tuple(np.roll(f, -np.argmin(f))) for f in m.faces.tolist()}
    tri = np.stack([i, j, k], 1)
    tri = np.array([np.roll(t, -np.argmin(t)) for t in tri])
    assert all(tuple(t) in faces for t in tri.tolist())
    x = m.points
    cr = np.cross(x[j] - x[i], x[k] - x[i])
    if smooth:  # (on a sharp tetrahedron a face can be perpendicular to n_i)
        assert np.all(np.einsum("ij,ij->i", cr, m.vertex_normals[i]) > 0)


def test_rings_icosphere(ico162):
    _check_rings(ico162)
    r = ico162.one_ring(0)
    assert len(r) == 5 and r[0] == r.min()
    with pytest.raises(IndexError):
        ico162.one_ring(162)


def test_rings_irregular(irr2000):
    _check_rings(irr2000)


def test_padded_rings_order1(irr2000):
    m = irr2000
    idx, mask = m.padded_rings(1)
    assert idx.shape == (m.n_nodes, m.valence.max()) and idx.dtype == np.int64
    np.testing.assert_array_equal(mask.sum(axis=1), m.valence)
    np.testing.assert_array_equal(mask, idx >= 0)
    for i in (0, 17, m.n_nodes - 1, int(np.argmin(m.valence)), int(np.argmax(m.valence))):
        np.testing.assert_array_equal(idx[i, mask[i]], m.one_ring(i))
        assert np.all(mask[i, : m.valence[i]]) and not np.any(mask[i, m.valence[i]:])
    assert m.padded_rings(1)[0] is idx  # cached


def test_padded_rings_order2(ico162, irr2000):
    for m in (ico162, irr2000):
        idx, mask = m.padded_rings(2)
        n = m.n_nodes
        sizes = mask.sum(axis=1)
        assert idx.shape == (n, sizes.max())
        np.testing.assert_array_equal(mask, idx >= 0)
        # contiguous from the left
        assert np.all(mask == (np.arange(idx.shape[1]) < sizes[:, None]))
        for i in range(0, n, max(1, n // 50)):
            row = idx[i, mask[i]]
            r1 = m.one_ring(i)
            np.testing.assert_array_equal(row[: len(r1)], r1)
            ref = set(np.concatenate([m.one_ring(j) for j in r1]).tolist()) | set(r1.tolist())
            ref.discard(i)
            assert len(row) == len(set(row.tolist())) == len(ref)
            assert set(row.tolist()) == ref
    # icosphere: 2-ring of a valence-6 node has 6 + 12 nodes, of valence 5: 5 + 10
    idx, mask = ico162.padded_rings(2)
    s = mask.sum(axis=1)
    assert set(s[ico162.valence == 5]) == {15} and set(s[ico162.valence == 6]) <= {17, 18}
    with pytest.raises(ValueError):
        ico162.padded_rings(3)


# --------------------------------------------------------------------------- #
# irregular_sphere
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("n", [50, 500, 2000])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_irregular_sphere(n, seed):
    m = irregular_sphere(n, radius=2.0, seed=seed)
    assert m.n_nodes == n
    np.testing.assert_allclose(np.linalg.norm(m.points, axis=1), 2.0, rtol=1e-14)
    v = np.bincount(m.valence)
    assert m.valence.min() >= 4  # no valence 3
    assert v[4] > 0  # valence-4 nodes exist (flipped in deliberately)
    assert m.valence.max() >= 7  # non-uniform
    assert m.edge_stats()["min_angle"] > 15.0
    assert m.n_nodes - len(m.edges) + m.n_faces == 2


def test_irregular_sphere_deterministic():
    a, b = irregular_sphere(300, seed=3), irregular_sphere(300, seed=3)
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.faces, b.faces)
    c = irregular_sphere(300, seed=4)
    assert not np.array_equal(a.points, c.points)


def test_irregular_sphere_converges():
    m = irregular_sphere(2000, seed=0)
    assert m.area == pytest.approx(4 * np.pi, rel=3e-3)
    assert m.volume == pytest.approx(4 / 3 * np.pi, rel=5e-3)


# --------------------------------------------------------------------------- #
# validation: every refusal
# --------------------------------------------------------------------------- #
def _tet():
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    return p, f


def test_valid_tetrahedron():
    m = Mesh(*_tet())
    assert m.volume == pytest.approx(1 / 6)
    assert np.all(m.valence == 3)
    _check_rings(m, smooth=False)


def test_integer_points_accepted():
    p, f = _tet()
    m = Mesh(p.astype(int), f.astype(np.int32))
    assert m.points.dtype == np.float64 and m.faces.dtype == np.int64


@pytest.mark.parametrize(
    "points, faces, words",
    [
        (np.zeros((4, 2)), _tet()[1], ["points", "shape"]),
        (_tet()[0].astype(complex), _tet()[1], ["points", "dtype"]),
        (_tet()[0], _tet()[1].astype(float), ["faces", "integer"]),
        (_tet()[0], np.zeros((4, 4), int), ["faces", "shape"]),
        (_tet()[0], _tet()[1][:2], ["faces"]),
    ],
)
def test_refuse_shapes_dtypes(points, faces, words):
    with pytest.raises(ValueError) as e:
        Mesh(points, faces)
    for w in words:
        assert w in str(e.value)


def test_refuse_nonfinite(ico162):
    p, f = _arrays(ico162)
    p[37, 1] = np.nan
    p[99, 0] = np.inf
    with pytest.raises(ValueError, match=r"non-finite.*37, 99"):
        Mesh(p, f)


@pytest.mark.parametrize("bad", [162, -1, 10**6])
def test_refuse_index_out_of_range(ico162, bad):
    p, f = _arrays(ico162)
    f[123, 2] = bad
    with pytest.raises(ValueError, match=r"out of range.*123"):
        Mesh(p, f)


def test_refuse_repeated_index(ico162):
    p, f = _arrays(ico162)
    f[45, 1] = f[45, 0]
    with pytest.raises(ValueError, match=r"degenerate.*repeated.*45"):
        Mesh(p, f)


def test_refuse_zero_area():
    p, f = _tet()
    p[2] = [0.5, 0, 0]  # nodes 0, 1, 2 collinear: face 0 has zero area
    with pytest.raises(ValueError, match=r"zero area.*: 0"):
        Mesh(p, f)


def test_refuse_duplicate_face(ico162):
    p, f = _arrays(ico162)
    f = np.vstack([f, f[10][[1, 2, 0]]])  # same vertex set as face 10
    with pytest.raises(ValueError, match=r"duplicate faces.*10, 320"):
        Mesh(p, f)
    f[-1] = f[10][::-1]  # also with reversed orientation
    with pytest.raises(ValueError, match=r"duplicate faces.*10, 320"):
        Mesh(p, f)


def test_refuse_unreferenced_node(ico162):
    p, f = _arrays(ico162)
    p = np.vstack([p, [[2.0, 0.0, 0.0]]])
    with pytest.raises(ValueError, match=r"unreferenced.*162"):
        Mesh(p, f)


def test_refuse_open_surface(ico162):
    p, f = _arrays(ico162)
    missing = f[7]
    with pytest.raises(ValueError, match="open surface") as e:
        Mesh(p, np.delete(f, 7, axis=0))
    msg = str(e.value)
    edges = [sorted(missing[[a, b]].tolist()) for a, b in ((0, 1), (1, 2), (2, 0))]
    assert any(str(ed) in msg for ed in edges)


def test_refuse_nonmanifold_edge(ico162):
    # a third face (a fin) on an existing edge, to a new node
    p, f = _arrays(ico162)
    a, b = f[0, 0], f[0, 1]
    p = np.vstack([p, [[3.0, 3.0, 3.0]], [[3.0, -3.0, 3.0]]])
    # a closed pocket (tetrahedron a, b, 162, 163 without its face a-b... but
    # with both faces on a-b) glued to the sphere along edge a-b: every edge
    # is closed, edge a-b is in 4 faces
    fin = np.array([[a, b, 162], [b, a, 163], [a, 162, 163], [b, 163, 162]])
    with pytest.raises(ValueError, match="non-manifold edge") as e:
        Mesh(p, np.vstack([f, fin]))
    assert str(sorted([int(a), int(b)])) in str(e.value)


def test_refuse_flipped_face(ico162):
    p, f = _arrays(ico162)
    f[55] = f[55][::-1]
    with pytest.raises(ValueError, match=r"inconsistent orientation") as e:
        Mesh(p, f)
    assert "likely flipped): 55" in str(e.value)


def test_refuse_two_spheres_sharing_vertex():
    m = icosphere(42)
    p, f = _arrays(m)
    # second sphere = point reflection of the first through its node 0, so
    # the two touch at node 0 only
    p2 = 2 * p[0] - p
    f2 = f[:, ::-1] + len(p)  # reflection reverses orientation: undo it
    f2[f2 == len(p)] = 0  # glue node 0 of copy to node 0
    pts = np.vstack([p, p2])
    fcs = np.vstack([f, f2])
    keep = np.ones(len(pts), bool)
    keep[len(p)] = False  # drop the now unused copy of node 0
    remap = np.cumsum(keep) - 1
    with pytest.raises(ValueError, match=r"non-manifold vertex.*\b0\b"):
        Mesh(pts[keep], remap[fcs])


def test_refuse_two_components():
    a = icosphere(42)
    b = icosphere(42, center=(5.0, 0.0, 0.0))
    p = np.vstack([a.points, b.points])
    f = np.vstack([a.faces, b.faces + 42])
    with pytest.raises(ValueError, match=r"2 connected components"):
        Mesh(p, f)


def test_refuse_inside_out(ico162):
    p, f = _arrays(ico162)
    with pytest.raises(ValueError, match="inside-out") as e:
        Mesh(p, f[:, ::-1])
    assert "flip" in str(e.value)


# --------------------------------------------------------------------------- #
# read_mesh
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("ext", ["vtp", "vtk", "ply", "stl", "obj"])
def test_read_mesh_roundtrip(tmp_path, ext, ico162):
    pytest.importorskip("pyvista")
    fn = tmp_path / f"m.{ext}"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ico162.to_pyvista().save(fn)
    except Exception as e:  # pragma: no cover - depends on pyvista/vtk build
        pytest.skip(f"pyvista cannot write .{ext}: {e}")
    m = read_mesh(fn)
    assert (m.n_nodes, m.n_faces) == (162, 320)
    exact = ext not in ("stl", "ply")  # float32 on disk
    tol = 1e-14 if exact else 1e-6
    assert m.area == pytest.approx(ico162.area, rel=tol)
    assert m.volume == pytest.approx(ico162.volume, rel=tol)
    if ext != "stl":  # STL is re-indexed by the duplicate-point merge
        np.testing.assert_allclose(m.points, ico162.points, atol=tol)
        np.testing.assert_array_equal(m.faces, ico162.faces)


def test_read_mesh_missing(tmp_path):
    fn = tmp_path / "nope.vtp"
    with pytest.raises(FileNotFoundError, match="nope.vtp"):
        read_mesh(fn)


def test_read_mesh_refuses_quads(tmp_path):
    pv = pytest.importorskip("pyvista")
    fn = tmp_path / "cube.vtp"
    pv.Cube().save(fn)
    with pytest.raises(ValueError, match="non-triangle"):
        read_mesh(fn)
    # triangulated, the cube is fine (but may have duplicated corner points
    # per face, so clean it first)
    pv.Cube().triangulate().clean().save(fn)
    m = read_mesh(fn)
    assert m.volume == pytest.approx(1.0)


def test_coincident_nodes_refused():
    m = icosphere(42)
    p = np.array(m.points)
    p[1] = p[0]
    with pytest.raises(ValueError, match=r"duplicate points.*\[0, 1\]"):
        Mesh(p, m.faces)


def test_unreadable_file_is_a_value_error(tmp_path):
    bad = tmp_path / "a.vtk"
    bad.write_text("hello")
    with pytest.raises(ValueError, match="a.vtk"):
        read_mesh(bad)


@pytest.mark.parametrize("call, word", [
    (lambda: icosphere(42, radius=float("inf")), "radius"),
    (lambda: icosphere(42, center=(float("nan"), 0, 0)), "center"),
    (lambda: ellipsoid(42, axes=(float("inf"), 1, 1)), "axes"),
    (lambda: irregular_sphere(50, seed=-1), "seed"),
    (lambda: irregular_sphere(float("nan")), "n_nodes"),
])
def test_constructor_arguments_checked(call, word):
    with pytest.raises(ValueError, match=word):
        call()
