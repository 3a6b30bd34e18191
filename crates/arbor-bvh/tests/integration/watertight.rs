//! Rays aimed exactly at shared edges and vertices of a closed mesh, from inside it, must
//! always hit: a watertight test lets none slip between neighbouring triangles.

use crate::common;

use arbor_bvh::{Brute, BuildOptions, Bvh, Query, Ray, Vec3};

#[test]
fn no_ray_slips_through_shared_edges_or_vertices() {
    let mesh = common::closed_sphere(4);
    let bvh = Bvh::build_primitives(&mesh, &BuildOptions::default()).unwrap();
    // Several origins inside, none at a symmetric point, so rays hit edges at odd angles.
    let origins = [
        Vec3::ZERO,
        Vec3::new(0.1, -0.2, 0.05),
        Vec3::new(-0.37, 0.21, 0.4),
    ];
    let mut rays = 0;
    for o in origins {
        for t in &mesh.triangles {
            for i in 0..3 {
                let (a, b) = (t.v[i], t.v[(i + 1) % 3]);
                // The vertex itself and points along the edge.
                for s in [0.0f32, 0.5, 0.25, 1.0 / 3.0, 0.9] {
                    let target = a + (b - a) * s;
                    let ray = Ray::new(o, target - o);
                    rays += 1;
                    assert!(
                        Brute.closest_hit(&mesh, &ray).is_some(),
                        "brute force: ray from {o} to {target} slipped through"
                    );
                    assert!(
                        bvh.any_hit(&mesh, &ray),
                        "bvh: ray from {o} to {target} slipped through"
                    );
                }
            }
        }
    }
    assert!(rays > 10_000);
}
