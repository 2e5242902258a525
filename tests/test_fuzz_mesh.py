"""Fuzzing the mesh input (issue 12): random mutations of valid meshes, random files.

The only outcome besides a valid :class:`cortex.Mesh` is ``ValueError`` with a one-line message —
never another exception, never a hang.  hypothesis runs without a per-example deadline; each test
has a bounded number of examples (the whole file runs in well under a minute).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import cortex
from cortex.mesh import Mesh, icosphere, read_mesh

BASE = icosphere(42)
FUZZ = settings(deadline=None, max_examples=150, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _mutate(points, faces, kind, i, j, value):
    p, f = np.array(points, dtype=float), np.array(faces)
    nf, n = len(f), len(p)
    if nf == 0 or n == 0:  # an earlier mutation left nothing to mutate
        return p, f
    i, j = i % nf, j % nf
    if kind == "flip":
        f[i] = f[i, ::-1]
    elif kind == "drop":
        f = np.delete(f, i, axis=0)
    elif kind == "duplicate":
        f = np.concatenate([f, f[i:i + 1]])
    elif kind == "index":
        f[i, j % 3] = int(value * 3 * n) - n  # in range, negative or too large
    elif kind == "repeat":
        f[i, 1] = f[i, 0]
    elif kind == "nan":
        p[i % n, j % p.shape[1]] = np.nan if value < 0.5 else np.inf
    elif kind == "coincide":
        p[i % n] = p[j % n]
    elif kind == "collapse":
        # the face's own nodes, wrapped into range (an earlier "index" mutation may have moved them out)
        p[int(f[i, 1]) % n] = p[int(f[i, 0]) % n] + value * 1e-14
    elif kind == "scale":
        p = p * (value - 0.5) * 1e6
    elif kind == "swap":
        f[[i, j]] = f[[j, i]]
    elif kind == "extra_node":
        p = np.concatenate([p, np.full((1, p.shape[1]), value)])
    elif kind == "inside_out":
        f = f[:, ::-1]
    elif kind == "split":
        f = f[: nf // 2]
    elif kind == "dtype":
        f = f.astype(float) + (value if value > 0.5 else 0.0)
    elif kind == "shape":
        p = p[:, :2]
    return p, f


KINDS = ["flip", "drop", "duplicate", "index", "repeat", "nan", "coincide", "collapse", "scale", "swap",
         "extra_node", "inside_out", "split", "dtype", "shape"]


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(KINDS), st.integers(0, 10**6), st.integers(0, 10**6),
                          st.floats(0, 1)), min_size=1, max_size=3))
def test_mutated_meshes_are_valid_or_refused_in_one_line(mutations):
    points, faces = BASE.points, BASE.faces
    # mutations of the array types and shapes last: the others index into valid arrays
    for kind, i, j, value in sorted(mutations, key=lambda m: m[0] in ("dtype", "shape")):
        points, faces = _mutate(points, faces, kind, i, j, value)
    try:
        mesh = Mesh(points, faces)
    except ValueError as exc:
        message = str(exc)
        assert message and "\n" not in message
        return
    assert mesh.volume > 0 and np.all(mesh.face_areas > 0)


@FUZZ
@given(st.binary(min_size=0, max_size=400), st.sampled_from([".vtp", ".stl", ".ply", ".obj", ".vtk", ".off"]))
def test_random_mesh_files_are_refused_in_one_line(tmp_path, data, suffix):
    path = tmp_path / f"random{suffix}"
    path.write_bytes(data)
    with pytest.raises(ValueError) as info:
        read_mesh(path)
    assert str(info.value) and "\n" not in str(info.value)


@settings(deadline=None, max_examples=60)
@given(st.integers(0, 2**31), st.floats(0.0, 0.3))
def test_jittered_meshes_solve_or_are_refused(seed, jitter):
    """A valid but jittered mesh either solves (finite velocities) or is refused with ValueError."""
    rng = np.random.default_rng(seed)
    points = BASE.points + jitter * BASE.mean_edge_length * rng.normal(size=BASE.points.shape)
    try:
        mesh = Mesh(points, BASE.faces)
        flow = cortex.solve_flow(mesh, 1.0 + points[:, 2] ** 2, eta_cb=1e-3)
    except ValueError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    assert np.all(np.isfinite(flow.velocity))

