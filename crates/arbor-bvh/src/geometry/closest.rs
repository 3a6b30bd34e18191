//! The closest point of a triangle to a point, in double precision.
//!
//! By the triangle's Voronoi regions (Ericson 2005, "Real-Time Collision Detection", 5.1.5):
//! the point's projections onto the edges decide whether the answer is a corner, a point on an
//! edge, or the projection onto the face. A degenerate triangle (collinear or repeated corners)
//! has no face region; its closest point is the nearest of its three edges' closest points.

use glam::DVec3;

use super::Triangle;

/// The closest point of a triangle to a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosestPoint {
    pub point: DVec3,
    /// The squared distance from the query point.
    pub distance_squared: f64,
    /// Barycentric weights of corners 1 and 2 (as a [`crate::Hit`]'s `u` and `v`).
    pub u: f64,
    pub v: f64,
}

impl Triangle {
    /// The point of the triangle nearest to `p`.
    pub fn closest_point(&self, p: DVec3) -> ClosestPoint {
        let [a, b, c] = self.v.map(|x| x.as_dvec3());
        let (u, v) = if self.is_degenerate() {
            degenerate(a, b, c, p)
        } else {
            regions(a, b, c, p)
        };
        // Rounding can put the point a hair outside the triangle; on a triangle 1e34 units
        // long it put it 0.018 outside its box, nearer than the box is (found by fuzzing),
        // which a tree that skips boxes farther than the best could not match. The triangle
        // lies in its box, so moving the point into the box only brings it nearer the true
        // closest point, and no distance is below its box's.
        let point = (a + (b - a) * u + (c - a) * v).clamp(a.min(b).min(c), a.max(b).max(c));
        ClosestPoint {
            point,
            distance_squared: (point - p).length_squared(),
            u,
            v,
        }
    }
}

/// Ericson's region test: the barycentric weights `(u, v)` of corners `b` and `c`.
fn regions(a: DVec3, b: DVec3, c: DVec3, p: DVec3) -> (f64, f64) {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (0.0, 0.0); // corner a
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (1.0, 0.0); // corner b
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (d1 / (d1 - d3), 0.0); // edge ab
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (0.0, 1.0); // corner c
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (0.0, d2 / (d2 - d6)); // edge ac
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (1.0 - w, w); // edge bc
    }
    let denom = va + vb + vc;
    if denom.is_nan() || denom <= 0.0 {
        // Nearly degenerate beyond what the region test resolves: the edges decide.
        return degenerate(a, b, c, p);
    }
    (vb / denom, vc / denom)
}

/// The nearest of the closest points on the three edges, as weights of `b` and `c`.
fn degenerate(a: DVec3, b: DVec3, c: DVec3, p: DVec3) -> (f64, f64) {
    let on_segment = |s: DVec3, e: DVec3| {
        let d = e - s;
        let len2 = d.length_squared();
        let f = if len2 > 0.0 {
            ((p - s).dot(d) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (f, (s + d * f - p).length_squared())
    };
    let (fab, dab) = on_segment(a, b);
    let (fbc, dbc) = on_segment(b, c);
    let (fca, dca) = on_segment(c, a);
    // Ties go to the first edge, so the answer does not depend on rounding order.
    if dab <= dbc && dab <= dca {
        (fab, 0.0)
    } else if dbc <= dca {
        (1.0 - fbc, fbc)
    } else {
        (0.0, 1.0 - fca)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// The closest point by sampling the triangle densely: an independent check.
    fn sampled(t: &Triangle, p: DVec3) -> f64 {
        let [a, b, c] = t.v.map(|x| x.as_dvec3());
        let n = 200;
        let mut best = f64::INFINITY;
        for i in 0..=n {
            for j in 0..=(n - i) {
                let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                let q = a + (b - a) * u + (c - a) * v;
                best = best.min((q - p).length_squared());
            }
        }
        best
    }

    #[test]
    fn every_region_of_a_triangle() {
        let t = Triangle::new(
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
        );
        let cases = [
            (DVec3::new(0.5, 0.5, 1.0), DVec3::new(0.5, 0.5, 0.0)), // face
            (DVec3::new(-1.0, -1.0, 0.0), DVec3::ZERO),             // corner a
            (DVec3::new(3.0, -1.0, 0.5), DVec3::new(2.0, 0.0, 0.0)), // corner b
            (DVec3::new(-1.0, 3.0, 0.0), DVec3::new(0.0, 2.0, 0.0)), // corner c
            (DVec3::new(1.0, -1.0, 0.0), DVec3::new(1.0, 0.0, 0.0)), // edge ab
            (DVec3::new(-1.0, 1.0, 0.0), DVec3::new(0.0, 1.0, 0.0)), // edge ac
            (DVec3::new(2.0, 2.0, 0.0), DVec3::new(1.0, 1.0, 0.0)), // edge bc
        ];
        for (p, want) in cases {
            let c = t.closest_point(p);
            assert!(
                (c.point - want).length() < 1e-12,
                "{p}: {} not {want}",
                c.point
            );
            assert!((c.distance_squared - (want - p).length_squared()).abs() < 1e-12);
            let from_weights = DVec3::new(2.0, 0.0, 0.0) * c.u + DVec3::new(0.0, 2.0, 0.0) * c.v;
            assert!((from_weights - c.point).length() < 1e-12);
        }
    }

    #[test]
    fn agrees_with_dense_sampling_on_random_triangles() {
        let mut rng = crate::SplitMix64::new(3);
        let mut f = || rng.next_f32() * 4.0 - 2.0;
        for _ in 0..200 {
            let t = Triangle::new(
                Vec3::new(f(), f(), f()),
                Vec3::new(f(), f(), f()),
                Vec3::new(f(), f(), f()),
            );
            let p = DVec3::new(f() as f64, f() as f64, f() as f64) * 2.0;
            let exact = t.closest_point(p).distance_squared;
            let approx = sampled(&t, p);
            // Sampling can only find points at least as far; on a 200-step grid, not much more.
            assert!(exact <= approx + 1e-12, "{exact} > {approx}");
            assert!(approx.sqrt() - exact.sqrt() < 0.05, "{exact} vs {approx}");
        }
    }

    #[test]
    fn degenerate_triangles_have_a_closest_point_on_their_edges() {
        let line = Triangle::new(
            Vec3::ZERO,
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(3.0, 0.0, 0.0),
        );
        let c = line.closest_point(DVec3::new(2.0, 1.0, 0.0));
        assert!(
            (c.point - DVec3::new(2.0, 0.0, 0.0)).length() < 1e-12,
            "{}",
            c.point
        );
        assert!((c.distance_squared - 1.0).abs() < 1e-12);
        let dot = Triangle::new(Vec3::ONE, Vec3::ONE, Vec3::ONE);
        let c = dot.closest_point(DVec3::ZERO);
        assert_eq!(c.point, DVec3::ONE);
        assert!(c.u.is_finite() && c.v.is_finite());
    }

    #[test]
    fn the_point_stays_in_the_triangles_box_on_a_huge_triangle() {
        // From the fuzzer: double-precision rounding put the point 0.018 below the box.
        let t = Triangle::new(
            Vec3::new(988382660.0, -8.7521036e-18, 6.499565e30),
            Vec3::new(1.13460765e-32, -2.5186405e-29, 0.017940596),
            Vec3::new(-1.5219095e34, -6.190642e-27, 75.986824),
        );
        let p = DVec3::new(-0.18817663, -2.3453817, -1.1290812);
        let c = t.closest_point(p);
        let b = t.bounds();
        let (lo, hi) = (b.min.as_dvec3(), b.max.as_dvec3());
        assert!(
            c.point.cmpge(lo).all() && c.point.cmple(hi).all(),
            "{:?}",
            c.point
        );
        let to_box = (lo - p).max(p - hi).max(DVec3::ZERO).length_squared();
        assert!(c.distance_squared >= to_box);
    }
}
