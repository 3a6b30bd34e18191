"""The Python API against answers worked out independently: a cube's faces, distances to a
box, and a numpy brute force over a random soup of triangles."""

import math

import numpy as np
import pytest

import arbor


def cube():
    """The cube [-1, 1]^3 as 12 triangles, outward winding."""
    v = np.array(
        [[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=np.float64
    )
    quads = [
        (0, 1, 3, 2),  # x = -1
        (4, 6, 7, 5),  # x = +1
        (0, 4, 5, 1),  # y = -1
        (2, 3, 7, 6),  # y = +1
        (0, 2, 6, 4),  # z = -1
        (1, 5, 7, 3),  # z = +1
    ]
    f = []
    for a, b, c, d in quads:
        f += [(a, b, c), (a, c, d)]
    return v, np.array(f, dtype=np.int32)


def soup(n=300, seed=1):
    rng = np.random.default_rng(seed)
    centers = rng.uniform(-5, 5, (n, 1, 3))
    tris = centers + rng.uniform(-0.6, 0.6, (n, 3, 3))
    return tris.reshape(-1, 3), np.arange(3 * n).reshape(n, 3)


def brute_closest_hits(v, f, o, d):
    """Moller-Trumbore in float64 over every triangle: (t, prim) per ray."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    e1, e2 = b - a, c - a
    t_best = np.full(len(o), np.inf)
    p_best = np.full(len(o), -1)
    for i in range(len(o)):
        p = np.cross(d[i], e2)
        det = np.einsum("ij,ij->i", e1, p)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            s = o[i] - a
            u = np.einsum("ij,ij->i", s, p) * inv
            q = np.cross(s, e1)
            w = (q @ d[i]) * inv
            t = np.einsum("ij,ij->i", e2, q) * inv
        ok = (np.abs(det) > 1e-12) & (u >= 0) & (w >= 0) & (u + w <= 1) & (t >= 0)
        if ok.any():
            k = np.where(ok)[0][np.argmin(t[ok])]
            t_best[i], p_best[i] = t[k], k
    return t_best, p_best


def test_rays_hit_the_cube_where_its_faces_are():
    v, f = cube()
    mesh = arbor.Mesh(v, f)
    assert len(mesh) == 12
    o = np.array([[0.2, 0.3, -5.0], [0.2, 0.3, 5.0], [7.0, 0.1, -0.4], [0.0, 9.0, 9.0]])
    d = np.array([[0, 0, 1.0], [0, 0, -2.0], [-1.0, 0, 0], [0, 1.0, 0]])
    hits = mesh.intersect(o, d)
    np.testing.assert_allclose(hits.t[:3], [4.0, 2.0, 6.0], rtol=1e-6)
    assert hits.t.dtype == np.float32 and hits.prim.dtype == np.int64
    assert math.isinf(hits.t[3]) and hits.prim[3] == -1
    assert list(hits.hit) == [True, True, True, False]
    # The z = -1 face is triangles 8 and 9, the z = +1 face 10 and 11, x = +1 is 2 and 3.
    assert hits.prim[0] in (8, 9) and hits.prim[1] in (10, 11) and hits.prim[2] in (2, 3)
    # The barycentrics put the hit where it is.
    a, b, c = (v[f[hits.prim[0], k]] for k in range(3))
    u, w = hits.uv[0]
    np.testing.assert_allclose(a + (b - a) * u + (c - a) * w, [0.2, 0.3, -1.0], atol=1e-6)
    assert list(mesh.occluded(o, d)) == [True, True, True, False]
    # A segment that stops short of the cube hits nothing.
    assert not mesh.occluded(o[:1], d[:1], tmax=3.9)[0]
    assert mesh.intersect(o[:1], d[:1], tmin=4.5).t[0] == pytest.approx(6.0)


def test_closest_hits_equal_a_numpy_brute_force():
    v, f = soup()
    mesh = arbor.Mesh(v, f)
    rng = np.random.default_rng(7)
    o = rng.uniform(-8, 8, (400, 3))
    # Aimed near the triangles' centres, so most rays hit something.
    centres = v.reshape(-1, 3, 3).mean(1)
    d = centres[rng.integers(0, len(centres), 400)] + rng.normal(scale=0.2, size=(400, 3)) - o
    hits = mesh.intersect(o, d)
    t, prim = brute_closest_hits(v.astype(np.float32).astype(np.float64), f, o.astype(np.float32), d.astype(np.float32))
    assert (hits.prim >= 0).sum() > 100, "the rays should hit something"
    # Same triangle (a float64 test can differ from arbor's float32 one only at edges,
    # which random rays do not graze) and the same distance to float32 precision.
    assert (hits.prim == prim).mean() > 0.99
    same = hits.prim == prim
    np.testing.assert_allclose(hits.t[same & (prim >= 0)], t[same & (prim >= 0)], rtol=1e-4)
    assert list(mesh.occluded(o, d)) == list(hits.prim >= 0)


def test_any_leading_shape_and_thread_count_give_the_same_answers():
    v, f = soup(100, 3)
    mesh = arbor.Mesh(v, f, builder="lbvh")
    rng = np.random.default_rng(2)
    o = rng.uniform(-8, 8, (4, 5, 3)).astype(np.float32)
    d = rng.normal(size=(4, 5, 3))
    hits = mesh.intersect(o, d)
    assert hits.t.shape == (4, 5) and hits.uv.shape == (4, 5, 2)
    flat = mesh.intersect(o.reshape(-1, 3), d.reshape(-1, 3), threads=1)
    np.testing.assert_array_equal(hits.t.ravel(), flat.t)
    np.testing.assert_array_equal(hits.prim.ravel(), flat.prim)
    # One origin for many directions broadcasts.
    one = mesh.intersect(o[0, 0], d)
    assert one.t.shape == (4, 5)
    np.testing.assert_array_equal(one.t, mesh.intersect(np.broadcast_to(o[0, 0], d.shape), d).t)


def test_every_builder_answers_alike():
    v, f = soup(200, 5)
    rng = np.random.default_rng(3)
    o = rng.uniform(-8, 8, (300, 3))
    d = rng.normal(size=(300, 3))
    answers = [arbor.Mesh(v, f, builder=b).intersect(o, d) for b in arbor.builders()]
    assert len(answers) >= 6
    for a in answers[1:]:
        np.testing.assert_array_equal(a.t, answers[0].t)
        np.testing.assert_array_equal(a.prim, answers[0].prim)


def test_all_hits_enter_and_leave_the_cube():
    v, f = cube()
    mesh = arbor.Mesh(v, f)
    o = np.array([[0.3, -0.2, -5.0], [4.0, 0.1, 0.2], [0.0, 9.0, 9.0]])
    d = np.array([[0, 0, 1.0], [-1.0, 0, 0], [0, 1.0, 0]])
    every = mesh.intersect_all(o, d)
    assert list(every.ray) == [0, 0, 1, 1]
    np.testing.assert_allclose(every.t, [4.0, 6.0, 3.0, 5.0], rtol=1e-6)
    first = mesh.intersect(o, d)
    assert every.prim[0] == first.prim[0] and every.prim[2] == first.prim[1]
    capped = mesh.intersect_all(o, d, max_hits=1)
    assert list(capped.ray) == [0, 1]
    # Through the diagonal two triangles share: both, once each.
    diag = mesh.intersect_all([[0.5, 0.5, -3.0]], [[0, 0, 1.0]])
    assert len(diag.t) == 4 and len(set(diag.prim)) == 4
    with pytest.raises(ValueError):
        mesh.intersect_all(o, d, max_hits=-1)


def test_closest_points_of_the_cube():
    v, f = cube()
    mesh = arbor.Mesh(v, f)
    p = np.array([[3.0, 0.0, 0.0], [2.0, 2.0, 2.0], [0.0, 0.0, 0.5], [0.5, -3.0, 0.0]])
    near = mesh.closest_point(p)
    np.testing.assert_allclose(near.distance, [2.0, math.sqrt(3), 0.5, 2.0], rtol=1e-6)
    np.testing.assert_allclose(
        near.point, [[1, 0, 0], [1, 1, 1], [0, 0, 1], [0.5, -1, 0]], atol=1e-6
    )
    assert all(near.prim >= 0)
    far = mesh.closest_point(p, max_distance=1.0)
    assert list(far.prim) == [-1, -1, 2, -1] or list(far.prim >= 0) == [False, False, True, False]
    assert math.isinf(far.distance[0]) and np.isnan(far.point[0]).all()
    # Any leading shape.
    grid = mesh.closest_point(np.zeros((2, 3, 3)))
    assert grid.distance.shape == (2, 3) and grid.point.shape == (2, 3, 3)
    np.testing.assert_allclose(grid.distance, 1.0)


def test_closest_points_equal_a_numpy_brute_force():
    v, f = soup(150, 9)
    mesh = arbor.Mesh(v, f)
    rng = np.random.default_rng(4)
    p = rng.uniform(-7, 7, (200, 3)).astype(np.float32)
    near = mesh.closest_point(p)
    # Brute force by dense sampling of every triangle: never nearer than the exact answer,
    # and close to it.
    w = np.array([(i / 30, j / 30) for i in range(31) for j in range(31 - i)])
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    samples = (a[:, None] + (b - a)[:, None] * w[None, :, :1] + (c - a)[:, None] * w[None, :, 1:]).reshape(-1, 3)
    dist = np.sqrt(((p[:, None, :] - samples[None]) ** 2).sum(-1)).min(1)
    assert (near.distance <= dist + 1e-5).all()
    assert (dist - near.distance < 0.05).all()
    # The point lies on its triangle: its barycentrics rebuild it.
    tri = f[near.prim]
    u, w2 = near.uv[:, :1], near.uv[:, 1:]
    rebuilt = v[tri[:, 0]] + (v[tri[:, 1]] - v[tri[:, 0]]) * u + (v[tri[:, 2]] - v[tri[:, 0]]) * w2
    np.testing.assert_allclose(rebuilt, near.point, atol=1e-4)


def test_bad_meshes_and_arguments_are_value_errors():
    v, f = cube()
    with pytest.raises(ValueError, match="shape"):
        arbor.Mesh(v[:, :2], f)
    with pytest.raises(ValueError, match="shape"):
        arbor.Mesh(v, f[:, :2])
    with pytest.raises(ValueError, match="vertex 8"):
        arbor.Mesh(v, np.vstack([f, [[0, 1, 8]]]))
    with pytest.raises(ValueError, match="vertex -1"):
        arbor.Mesh(v, np.vstack([f, [[0, 1, -1]]]))
    bad = v.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="vertex 3 is not finite"):
        arbor.Mesh(bad, f)
    with pytest.raises(ValueError, match="integers"):
        arbor.Mesh(v, f.astype(np.float64))
    with pytest.raises(ValueError):
        arbor.Mesh(v, f, builder="nope")
    mesh = arbor.Mesh(v.astype(np.float32), f.astype(np.uint16))
    with pytest.raises(ValueError, match="origins"):
        mesh.intersect(np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="broadcast"):
        mesh.intersect(np.zeros((3, 3)), np.ones((4, 3)))
    with pytest.raises(ValueError, match="threads"):
        mesh.intersect(np.zeros((3, 3)), np.ones((3, 3)), threads=0)
    # Rays that cannot hit anything (zero or NaN direction) hit nothing, without an error.
    h = mesh.intersect([[0, 0, -5.0], [0, 0, -5.0]], [[0, 0, 0.0], [np.nan, 0, 1.0]])
    assert list(h.prim) == [-1, -1]


def test_an_empty_mesh_answers_nothing():
    mesh = arbor.Mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
    assert len(mesh) == 0
    assert list(mesh.intersect([[0, 0, 0]], [[0, 0, 1]]).prim) == [-1]
    assert list(mesh.occluded([[0, 0, 0]], [[0, 0, 1]])) == [False]
    assert list(mesh.closest_point([[0, 0, 0]]).prim) == [-1]
