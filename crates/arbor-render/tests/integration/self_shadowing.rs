//! Shadow rays leaving a surface must not hit that surface (the reference tracer's fixed
//! epsilon was below float precision far from the origin: self-shadowing speckle).

use arbor_bvh::SplitMix64;
use arbor_bvh::{Brute, Query, Ray, Triangle, TriangleMesh, Vec3};
use arbor_render::integrator::offset_ray_origin;

/// Fraction of shadow rays, towards random directions above the surface, that hit the
/// triangle they start on, when origins are moved off it by `offset`.
fn self_hits(scale: f32, offset: impl Fn(Vec3, Vec3) -> Vec3) -> f64 {
    let mut rng = SplitMix64::new(3);
    let c = Vec3::new(1.0, 0.7, -0.4) * scale;
    // A tilted triangle, so no coordinate is exactly representable.
    let tri = Triangle::new(
        c,
        c + Vec3::new(3.1, 0.2, 0.7) * (scale * 1e-2),
        c + Vec3::new(0.3, 2.9, -0.6) * (scale * 1e-2),
    );
    let n = tri.normal().normalize();
    let mesh = TriangleMesh::new(vec![tri]);
    let mut hits = 0;
    let trials = 20_000;
    for _ in 0..trials {
        let (mut u, mut v) = (rng.next_f32(), rng.next_f32());
        if u + v > 1.0 {
            (u, v) = (1.0 - u, 1.0 - v);
        }
        let [a, b, cc] = tri.v;
        let p = a * (1.0 - u - v) + b * u + cc * v;
        // A direction just above the surface: grazing rays are where speckle shows.
        let t = (b - a).normalize();
        let dir = (t * (rng.next_f32() - 0.5) + n * 0.02 * rng.next_f32().max(0.01)).normalize();
        if Brute.any_hit(&mesh, &Ray::new(offset(p, n), dir)) {
            hits += 1;
        }
    }
    hits as f64 / trials as f64
}

#[test]
fn offset_origins_never_self_intersect_near_or_far_from_the_origin() {
    for scale in [1e-3, 1.0, 1e3, 1e5] {
        let f = self_hits(scale, offset_ray_origin);
        assert_eq!(
            f, 0.0,
            "scale {scale}: {f} of shadow rays hit their own surface"
        );
    }
}

#[test]
fn a_fixed_tiny_epsilon_does_self_intersect_far_away() {
    // The fault this guards against, shown to be real: with the reference's fixed epsilon,
    // rays far from the origin hit the surface they leave.
    let f = self_hits(1e5, |p, n| p + n * 1e-6);
    assert!(f > 0.01, "expected self-hits with a fixed epsilon, got {f}");
}
