"""Inside/outside, winding numbers and signed distances, against shapes whose answers are known:
a cube (closed), the cube with a face missing (open), and a sphere; and the trimesh drop-in's
interface on a plain object (trimesh itself is tested by scripts/test-trimesh)."""

import numpy as np
import pytest

import arbor
import arbor.trimesh
from test_mesh import cube


def sphere(n=32):
    """A closed polyhedral sphere of radius 1 with outward winding."""
    th = np.linspace(0, np.pi, n + 1)
    ph = np.linspace(0, 2 * np.pi, n, endpoint=False)
    v = [[0, 0, 1]]
    for t in th[1:-1]:
        v += [[np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)] for p in ph]
    v += [[0, 0, -1]]
    v = np.array(v)
    ring = lambda i, j: 1 + (i - 1) * n + (j % n)
    f = [(0, ring(1, j), ring(1, j + 1)) for j in range(n)]
    for i in range(1, n - 1):
        for j in range(n):
            a, b, c, d = ring(i, j), ring(i + 1, j), ring(i + 1, j + 1), ring(i, j + 1)
            f += [(a, b, c), (a, c, d)]
    last = len(v) - 1
    f += [(ring(n - 1, j), last, ring(n - 1, j + 1)) for j in range(n)]
    return v, np.array(f)


def test_winding_numbers_of_a_closed_cube():
    v, f = cube()
    m = arbor.Mesh(v, f)
    inside = np.array([[0, 0, 0], [0.9, -0.9, 0.5], [-0.99, 0.2, 0.99]])
    outside = np.array([[1.1, 0, 0], [5, 5, 5], [0, -1.01, 0]])
    assert np.allclose(m.winding_number(inside), 1.0, atol=1e-6)
    assert np.allclose(m.winding_number(outside), 0.0, atol=1e-6)
    assert m.contains(inside).all() and not m.contains(outside).any()
    # The same cube wound inside out winds -1 inside: outside by the > 1/2 rule.
    flipped = arbor.Mesh(v, f[:, ::-1])
    assert np.allclose(flipped.winding_number(inside), -1.0, atol=1e-6)


def test_signed_distance_is_negative_inside_and_exact_on_a_cube():
    v, f = cube()
    m = arbor.Mesh(v, f)
    p = np.array([[0, 0, 0], [0.5, 0, 0], [3, 0, 0], [2, 2, 1]])
    want = np.array([-1.0, -0.5, 2.0, np.sqrt(2)])
    assert np.allclose(m.signed_distance(p), want, atol=1e-6)
    # Any leading shape, and NaN for a point that is not finite.
    grid = np.zeros((2, 3, 3))
    assert m.signed_distance(grid).shape == (2, 3)
    assert np.isnan(m.signed_distance([[np.nan, 0, 0]]))[0]
    assert not m.contains([[np.nan, 0, 0]])[0]


def test_a_missing_face_changes_the_answer_only_near_the_hole():
    v, f = cube()
    open_cube = arbor.Mesh(v, f[2:])  # no x = -1 face
    w = open_cube.winding_number([[0.9, 0, 0], [0, 0, 0]])
    # Deep inside on the far side the hole subtends little; at the centre it is a sixth.
    assert w[0] > 0.9 and abs(w[1] - 5 / 6) < 1e-3
    assert open_cube.contains([[0.9, 0, 0], [0, 0, 0]]).all()
    # Right at the hole the missing face subtends nearly a hemisphere: the number is about
    # one half (just above inside the cube, just below outside it).
    w = open_cube.winding_number([[-0.99, 0, 0], [-1.01, 0, 0]])
    assert 0.5 < w[0] < 0.52 and 0.48 < w[1] < 0.5


def test_sphere_inside_outside_against_the_radius():
    v, f = sphere()
    m = arbor.Mesh(v, f)
    rng = np.random.default_rng(3)
    p = rng.uniform(-1.5, 1.5, (4000, 3))
    r = np.linalg.norm(p, axis=1)
    got = m.contains(p, threads=2)
    assert got[r < 0.98].all() and not got[r > 1.0001].any()
    sd = m.signed_distance(p)
    far = (r < 0.95) | (r > 1.05)
    assert np.allclose(sd[far], (r - 1)[far], atol=0.01)


class Plain:
    """A mesh that is not trimesh's: vertices and faces are all the intersector needs."""

    def __init__(self, v, f):
        self.vertices, self.faces, self.scale = v, f, 2.0

    def __hash__(self):
        return 0


def test_the_trimesh_intersector_interface_on_a_cube():
    v, f = cube()
    ray = arbor.trimesh.RayMeshIntersector(Plain(v + 1000.0, f))
    o = np.array([[1000.0, 1000.0, 990.0], [1000.5, 1000.5, 990.0], [1005.0, 1000.0, 990.0]])
    d = np.array([[0, 0, 2.0], [0, 0, 1.0], [0, 0, 1.0]])
    # The first ray runs through the edge both z faces' triangles share: one crossing each.
    tri, idx = ray.intersects_id(o, d, multiple_hits=True)
    assert np.bincount(idx, minlength=3).tolist() == [2, 2, 0]
    loc, idx, tri = ray.intersects_location(o, d, multiple_hits=False)
    assert idx.tolist() == [0, 1]
    assert np.allclose(loc, [[1000, 1000, 999], [1000.5, 1000.5, 999]], atol=1e-9)
    assert ray.intersects_any(o, d).tolist() == [True, True, False]
    first = ray.intersects_first(o, d)
    assert first[2] == -1 and (first[:2] >= 0).all()
    tri, idx = ray.intersects_id(o, d, multiple_hits=True, max_hits=1)
    assert idx.tolist() == [0, 1]
    assert ray.contains_points([[1000, 1000, 1000], [1003, 1000, 1000]]).tolist() == [True, False]
    with pytest.raises(ValueError):
        ray.intersects_any(o, d[:2])


def test_an_empty_mesh_contains_nothing_and_is_nowhere():
    m = arbor.Mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
    p = np.array([[0.0, 0, 0], [1, 2, 3]])
    assert not m.contains(p).any()
    assert np.isnan(m.signed_distance(p)).all()
    assert (m.winding_number(p) == 0).all()
    assert (m.closest_point(p).prim == -1).all()
