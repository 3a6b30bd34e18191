//! Geometry and rays made to break a ray tracer, every accelerated structure against brute
//! force, ray by ray: rays through the vertices and edges of the shared scenes, rays along
//! faces and axes, origins on surfaces, coordinates near the ends of the float range, needle
//! and sliver triangles, and one tree queried from many threads at once.

use crate::common;

use arbor_bvh::{
    AccelKind, BuildOptions, BuilderKind, Layout, Query, Ray, SplitMix64, Triangle, TriangleMesh,
    Vec3,
};
use arbor_render::Scene;

/// Every structure of every builder named gives brute force's closest hit and any hit for
/// every ray; returns how many rays hit.
fn assert_like_brute(mesh: &TriangleMesh, rays: &[Ray], builders: &[BuilderKind]) -> usize {
    let mut hits = 0;
    for &b in builders {
        let structures = arbor_fuzz::every_structure(mesh, &BuildOptions::new(b)).unwrap();
        hits = arbor_fuzz::assert_like_brute(mesh, &structures, rays);
    }
    hits
}

fn point(rng: &mut SplitMix64, half: f32) -> Vec3 {
    Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * (2.0 * half) - half
}

#[test]
fn rays_through_the_vertices_and_edges_of_real_meshes() {
    let Some(dir) = common::scenes_dir() else {
        return;
    };
    let mut scenes = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "obj") {
            continue;
        }
        let scene = Scene::load(path.to_str().unwrap()).unwrap();
        let mesh = TriangleMesh::new(scene.geometry.triangles);
        let bounds = mesh
            .triangles
            .iter()
            .fold(arbor_bvh::Aabb::EMPTY, |b, t| b.union(t.bounds()));
        let (c, r) = (bounds.center(), bounds.extent().length());
        let mut rng = SplitMix64::new(17);
        let mut rays = Vec::new();
        // 48 triangles, each one's vertices, edge midpoints and a point near a vertex, from
        // origins around the mesh and on the far side of the triangle.
        for _ in 0..48 {
            let t = mesh.triangles[(rng.next_u64() % mesh.triangles.len() as u64) as usize];
            let [a, b, cc] = t.v;
            for target in [a, b, cc, (a + b) * 0.5, (b + cc) * 0.5, (cc + a) * 0.5] {
                let o = c + point(&mut rng, 1.0).normalize_or_zero() * r;
                rays.push(Ray::new(o, target - o));
            }
        }
        let hits = assert_like_brute(&mesh, &rays, &[BuilderKind::Sah]);
        assert!(
            hits > rays.len() / 2,
            "{}: {hits} of {} hit",
            path.display(),
            rays.len()
        );
        scenes += 1;
    }
    assert!(scenes >= 1);
}

/// A 4 x 4 x 4 lattice of unit cubes' faces: axis-aligned faces sharing edges everywhere.
fn lattice() -> TriangleMesh {
    let mut tris = Vec::new();
    for i in 0..4 {
        for j in 0..4 {
            for k in 0..5 {
                let (x, y, z) = (i as f32, j as f32, k as f32);
                for (o, u, v) in [
                    (Vec3::new(x, y, z), Vec3::X, Vec3::Y),
                    (Vec3::new(z, x, y), Vec3::Y, Vec3::Z),
                    (Vec3::new(y, z, x), Vec3::Z, Vec3::X),
                ] {
                    tris.push(Triangle::new(o, o + u, o + u + v));
                    tris.push(Triangle::new(o, o + u + v, o + v));
                }
            }
        }
    }
    TriangleMesh::new(tris)
}

#[test]
fn rays_along_faces_and_axes() {
    let mesh = lattice();
    let mut rays = Vec::new();
    for s in [0.0f32, 1.0, 2.0, 0.5, 1.5, 4.0, 2.25] {
        for t in [0.0f32, 1.0, 3.0, 0.5, 2.75] {
            for d in [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z] {
                // Along the axis, in the plane of faces (s or t on the grid) or between them.
                let o = match d.abs() {
                    v if v == Vec3::X => Vec3::new(-1.0, s, t),
                    v if v == Vec3::Y => Vec3::new(s, -1.0, t),
                    _ => Vec3::new(s, t, -1.0),
                };
                let o = if d.max_element() < 0.0 {
                    o + (-d) * 7.0
                } else {
                    o
                };
                rays.push(Ray::new(o, d));
                // Tilted within the plane of one coordinate held at s or t, a face plane
                // when that is on the grid.
                rays.push(Ray::new(o, d + Vec3::new(d.y, d.z, d.x) * 0.5));
            }
        }
    }
    let hits = assert_like_brute(&mesh, &rays, &[BuilderKind::Sah, BuilderKind::Midpoint]);
    assert!(hits > 0 && hits < rays.len(), "{hits} of {}", rays.len());
}

#[test]
fn origins_on_surfaces() {
    let mesh = lattice();
    let mut rng = SplitMix64::new(5);
    let mut rays = Vec::new();
    for t in mesh.triangles.iter().step_by(7) {
        let [a, b, c] = t.v;
        let (u, v) = (rng.next_f32() * 0.5, rng.next_f32() * 0.5);
        for o in [a, (a + b) * 0.5, a + (b - a) * u + (c - a) * v] {
            rays.push(Ray::new(o, point(&mut rng, 1.0)));
        }
    }
    assert_like_brute(&mesh, &rays, &[BuilderKind::Sah]);
}

/// Random triangles and rays around them, all scaled by `scale`.
fn scaled_soup(scale: f32, seed: u64) -> (TriangleMesh, Vec<Ray>) {
    let mut rng = SplitMix64::new(seed);
    let tris = (0..300)
        .map(|_| {
            let a = point(&mut rng, 1.0);
            Triangle::new(a, a + point(&mut rng, 0.2), a + point(&mut rng, 0.2))
        })
        .map(|t| Triangle {
            v: t.v.map(|p| p * scale),
        })
        .collect();
    let rays = (0..400)
        .map(|_| {
            let o = point(&mut rng, 1.5) * scale;
            let target = point(&mut rng, 1.0) * scale;
            Ray::new(o, target - o)
        })
        .collect();
    (TriangleMesh::new(tris), rays)
}

#[test]
fn coordinates_near_the_ends_of_the_float_range() {
    // 1e-38 is near the smallest normal float (edges and products are denormal or zero);
    // 1e37 is near the largest (areas and squared lengths overflow to infinity). The same
    // soup at every scale is hit by as many rays as at scale 1: before the triangle test
    // redid overflowing edge functions in double precision, and before the slab test kept
    // the near planes of tiny directions finite, no ray hit at these scales.
    let (mesh, rays) = scaled_soup(1.0, 1);
    let at_one = assert_like_brute(&mesh, &rays, &[BuilderKind::Sah]);
    assert!(at_one > 100, "{at_one}");
    for scale in [1e-38f32, 1e-30, 1e30, 1e37] {
        let (mesh, rays) = scaled_soup(scale, scale.to_bits() as u64);
        assert!(mesh
            .triangles
            .iter()
            .all(|t| t.v.iter().all(|v| v.is_finite())));
        let hits = assert_like_brute(&mesh, &rays, &[BuilderKind::Sah, BuilderKind::Lbvh]);
        assert!(
            hits > 100,
            "scale {scale:e}: {hits} of {} rays hit",
            rays.len()
        );
    }
}

#[test]
fn needles_and_slivers() {
    let mut rng = SplitMix64::new(9);
    let mut tris = Vec::new();
    for _ in 0..200 {
        let a = point(&mut rng, 5.0);
        let long = point(&mut rng, 1.0).normalize_or(Vec3::X) * 50.0;
        let thin = point(&mut rng, 1.0) * 1e-5;
        // A needle (two points close together, one far), and a sliver (three nearly
        // collinear points).
        tris.push(Triangle::new(a, a + thin, a + long));
        tris.push(Triangle::new(a, a + long * 0.5 + thin, a + long));
    }
    let mesh = TriangleMesh::new(tris);
    let rays: Vec<Ray> = (0..600)
        .map(|_| {
            let o = point(&mut rng, 30.0);
            Ray::new(o, point(&mut rng, 5.0) - o)
        })
        .collect();
    assert_like_brute(&mesh, &rays, &[BuilderKind::Sah, BuilderKind::Ploc]);
}

#[test]
fn one_tree_from_many_threads_at_once() {
    let (mesh, rays) = scaled_soup(1.0, 3);
    let accel = mesh
        .build_accel(AccelKind::Bvh, &BuildOptions::default(), Layout::default())
        .unwrap();
    let alone: Vec<_> = rays.iter().map(|r| accel.closest_hit(&mesh, r)).collect();
    std::thread::scope(|s| {
        let workers: Vec<_> = (0..8)
            .map(|k| {
                let (accel, mesh, rays) = (&accel, &mesh, &rays);
                s.spawn(move || {
                    // Each thread walks the rays from a different start, many times.
                    let mut out = vec![None; rays.len()];
                    for _ in 0..20 {
                        for i in 0..rays.len() {
                            let j = (i + k * 37) % rays.len();
                            out[j] = accel.closest_hit(mesh, &rays[j]);
                        }
                    }
                    out
                })
            })
            .collect();
        for w in workers {
            assert!(w.join().unwrap() == alone);
        }
    });
}
