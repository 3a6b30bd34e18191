use glam::{BVec3A, Vec3, Vec3A};

use super::{Aabb, Hit, PreparedRay};
use crate::bvh::traverse::cull_limit;

/// A triangle by its three corners.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    pub v: [Vec3; 3],
}

impl Triangle {
    pub fn new(a: Vec3, b: Vec3, c: Vec3) -> Self {
        Self { v: [a, b, c] }
    }

    // Inlined: the SIMD leaves call it for every lane that passes the edge test, inside the
    // traversal loop, where the compiler had left it an out-of-line call (bunny, bvh8 on
    // AVX-512, 1 thread, interleaved runs: 3 to 4 % faster inlined).
    #[inline(always)]
    pub fn bounds(&self) -> Aabb {
        Aabb::from_points(self.v)
    }

    /// The boxes of the triangle's parts on either side of the plane `x[axis] = pos`, each
    /// within `within` (the box of the part already cut out, for a triangle split before):
    /// the spatial splits of `sbvh` (Stich, Friedrich and Dietrich 2009). A side the triangle
    /// does not reach gets [`Aabb::EMPTY`]. `None` for a degenerate triangle: it is never
    /// hit, so cutting it would only spend the reference budget.
    ///
    /// Conservative: a point of the triangle on one side lies in that side's box. The points
    /// where edges cross the plane are rounded, so each is widened by a few units in the last
    /// place of the edge's coordinates before the boxes are grown by it.
    ///
    /// The corners are in SIMD registers and the axis's coordinates read once, with the axis
    /// set by a lane mask: indexing glam's vectors by a run-time axis had been a branch per
    /// read, about 500 instructions a call (callgrind, `sbvh` on fandisk), four fifths of the
    /// whole build. The operations on each coordinate are those of the plain version, so the
    /// boxes are the same, bit for bit.
    pub fn split_bounds(&self, axis: usize, pos: f32, within: &Aabb) -> Option<(Aabb, Aabb)> {
        if self.is_degenerate() {
            return None;
        }
        assert!(axis < 3, "axis {axis} of a 3D box");
        let corner = self.v.map(Vec3A::from);
        let coord = self.v.map(|p| p.to_array()[axis]);
        let on_axis = BVec3A::new(axis == 0, axis == 1, axis == 2);
        let plane = Vec3A::splat(pos);
        let (mut left_min, mut left_max) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY);
        let (mut right_min, mut right_max) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY);
        for k in 0..3 {
            let next = if k == 2 { 0 } else { k + 1 };
            let (p, q) = (corner[k], corner[next]);
            let (pa, qa) = (coord[k], coord[next]);
            if pa <= pos {
                (left_min, left_max) = (left_min.min(p), left_max.max(p));
            }
            if pa >= pos {
                (right_min, right_max) = (right_min.min(p), right_max.max(p));
            }
            if (pa < pos && pos < qa) || (qa < pos && pos < pa) {
                let t = (pos - pa) / (qa - pa);
                let x = p + (q - p) * t;
                let slack = p.abs().max(q.abs()) * (8.0 * f32::EPSILON);
                let lo = Vec3A::select(on_axis, plane, x - slack);
                let hi = Vec3A::select(on_axis, plane, x + slack);
                (left_min, left_max) = (left_min.min(lo), left_max.max(hi));
                (right_min, right_max) = (right_min.min(lo), right_max.max(hi));
            }
        }
        // Each side within its part of `within` (`Aabb::split_at` then `Aabb::intersection`,
        // in lanes): the plane bounds the left part's max and the right part's min on the
        // axis. A part that is empty leaves the side's box empty either way.
        let (within_min, within_max) = (Vec3A::from(within.min), Vec3A::from(within.max));
        let left_part_max = Vec3A::select(on_axis, within_max.min(plane), within_max);
        let right_part_min = Vec3A::select(on_axis, within_min.max(plane), within_min);
        let boxed = |min: Vec3A, max: Vec3A| {
            let b = Aabb::new(min.into(), max.into());
            if b.is_empty() {
                Aabb::EMPTY
            } else {
                b
            }
        };
        Some((
            boxed(left_min.max(within_min), left_max.min(left_part_max)),
            boxed(right_min.max(right_part_min), right_max.min(within_max)),
        ))
    }

    /// The mean of the corners. Corners near the largest float, whose sum overflows, get the
    /// mean in double precision (fuzzing found one), so a finite triangle has a finite centroid.
    #[inline]
    pub fn centroid(&self) -> Vec3 {
        let c = (self.v[0] + self.v[1] + self.v[2]) / 3.0;
        if c.is_finite() || !self.v.iter().all(|p| p.is_finite()) {
            c
        } else {
            let [a, b, c] = self.v.map(|p| p.as_dvec3());
            ((a + b + c) / 3.0).as_vec3()
        }
    }

    /// The geometric normal (not normalised), by the winding `v0, v1, v2`.
    pub fn normal(&self) -> Vec3 {
        (self.v[1] - self.v[0]).cross(self.v[2] - self.v[0])
    }

    /// Whether the triangle has zero area (repeated or collinear corners). Such triangles are
    /// kept, as the user gave them, and are never hit.
    ///
    /// Decided in double precision, where the products of single-precision edges are exact,
    /// so a tiny triangle (near 1e-38, whose single-precision cross product underflows) is not
    /// taken for a degenerate one.
    #[inline(always)] // in the traversal's loop: see `edges_f64`
    pub fn is_degenerate(&self) -> bool {
        let [a, b, c] = self.v.map(|p| p.as_dvec3());
        (b - a).cross(c - a) == glam::DVec3::ZERO
    }

    /// Watertight ray-triangle intersection (Woop, Benthin and Wald 2013, "Watertight
    /// Ray/Triangle Intersection"). The corners are translated to the ray origin, sheared so the
    /// ray runs along +z, and tested by 2D edge functions; when an edge function is exactly zero
    /// they are recomputed in double precision, so a ray through a shared edge or vertex is
    /// never missed by both neighbours, and so they are when their sum is not finite (products
    /// beyond single precision, for coordinates near 1e30), where the single-precision signs
    /// mean nothing.
    ///
    /// The distance of a hit is then computed in double precision, from the triangle's plane
    /// ([`Triangle::hit_distance`]). Only rays that pass the edge test pay.
    ///
    /// Returns `(t, u, v)` with `u`, `v` the barycentric weights of `v1` and `v2`, when the hit
    /// lies within `[tmin, tmax]` of the ray.
    #[inline(always)]
    pub fn intersect(&self, r: &PreparedRay, tmax: f32) -> Option<(f32, f32, f32)> {
        let o = r.ray.origin;
        let a = self.v[0] - o;
        let b = self.v[1] - o;
        let c = self.v[2] - o;
        let (kx, ky, kz) = (r.kx, r.ky, r.kz);
        let ax = a[kx] - r.sx * a[kz];
        let ay = a[ky] - r.sy * a[kz];
        let bx = b[kx] - r.sx * b[kz];
        let by = b[ky] - r.sy * b[kz];
        let cx = c[kx] - r.sx * c[kz];
        let cy = c[ky] - r.sy * c[kz];
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        if u == 0.0 || v == 0.0 || w == 0.0 || !(u + v + w).is_finite() {
            (u, v, w) = edges_f64([ax, ay, bx, by, cx, cy])?;
        }
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        // A degenerate triangle (its corners collinear or repeated) is never hit: in the
        // ray's view all three edge functions are rounding noise. Checked only here, where a
        // hit is about to be reported.
        if det == 0.0 || det.is_nan() || self.is_degenerate() {
            return None;
        }
        self.hit_distance(r, u, v, w, tmax)
    }

    /// The distance of a hit the edge test passed, where the ray meets the triangle's plane,
    /// in double precision, and its barycentrics from the edge functions `u`, `v`, `w` (all
    /// of one sign, their sum `det` not zero); `None` when that distance is outside
    /// `[tmin, tmax]`, when the ray does not reach the triangle's box by that distance, so
    /// the edge test's verdict was rounding noise (below), or when it runs in the plane. The
    /// range is checked before the box, which then only hits that count pay for.
    ///
    /// In double precision the corners' differences are exact and the normal's products
    /// nearly so, so the distance is right to about 1e-16 of its size times the secant of the
    /// angle to the plane, on any triangle: large ones seen from close by (in single
    /// precision the conference room's 1,500-unit floor panels, 1 unit away, were off by 3e-4
    /// relative, more than a box test's rounding) and slivers narrower than any precision
    /// resolves in the ray's view (fuzzing found one 1e-38 wide, whose edge functions are
    /// rounding noise) alike. The SIMD triangle blocks call this with their lanes' edge
    /// functions, so their answers are this function's, bit for bit.
    #[inline(always)]
    pub(crate) fn hit_distance(
        &self,
        r: &PreparedRay,
        u: f32,
        v: f32,
        w: f32,
        tmax: f32,
    ) -> Option<(f32, f32, f32)> {
        let det = u + v + w;
        let (p0, n) = self.plane_f64();
        let o = r.ray.origin.as_dvec3();
        let t = (n.dot(p0 - o) / n.dot(r.ray.dir.as_dvec3())) as f32;
        // False for NaN (a ray in the plane), as wanted.
        if !(t >= r.ray.tmin && t <= tmax) {
            return None;
        }
        // A hit must be one the triangle's own box lets through, by the test a tree culls
        // with: its slab test up to the hit's distance (with the tree's slack). Far from a
        // huge triangle's corners the edge functions' products are beyond any precision
        // (fuzzing found rays 0.25, 6e-8 and 4e-39 beside boxes of triangles with corners
        // near 1e21 to 4e34), and the edge test may pass a ray that misses: brute force then
        // reported a hit where a tree, culling by the box, did not. A box test this exact
        // and a tree's test of every box above it (each of which holds this box, and which a
        // tree tests up to a distance no nearer than this hit) agree, so both now refuse it.
        // A true hit passes: the ray reaches the box by then. A ray through a shared edge,
        // hit by the watertight rule a rounding outside one triangle, passes too, since it
        // enters that triangle's box within the slack.
        self.bounds().intersect(r, cull_limit(t))?;
        Some((t, v / det, w / det))
    }

    /// The first corner and the (unnormalised) normal in double precision: the plane
    /// [`Triangle::hit_distance`] measures a hit's distance to. Packets compute it once for
    /// all their rays, and each ray's distance from it by the same operations.
    #[inline(always)]
    pub(crate) fn plane_f64(&self) -> (glam::DVec3, glam::DVec3) {
        let [p0, p1, p2] = self.v.map(|p| p.as_dvec3());
        (p0, (p1 - p0).cross(p2 - p0))
    }

    /// [`Triangle::intersect`] as a [`Hit`] update for primitive `prim` (of the ray's
    /// instance): returns whether `hit` was replaced.
    #[inline(always)]
    pub fn intersect_hit(&self, r: &PreparedRay, prim: u32, hit: &mut Hit) -> bool {
        self.intersect_hit_lazy(r, || prim, hit)
    }

    /// [`Triangle::intersect_hit`] with the primitive index read only when the ray hits: a
    /// leaf-ordered copy keeps its original indices in an array of their own, which most
    /// tests then never touch.
    #[inline(always)]
    pub fn intersect_hit_lazy(
        &self,
        r: &PreparedRay,
        prim: impl FnOnce() -> u32,
        hit: &mut Hit,
    ) -> bool {
        let Some((t, u, v)) = self.intersect(r, hit.t) else {
            return false;
        };
        let prim = prim();
        if hit.accepts(t, r.instance, prim) {
            hit.set(t, r.instance, prim, u, v);
            true
        } else {
            false
        }
    }
}

/// The edge functions of [`Triangle::intersect`] redone in double precision, for a ray on an
/// edge or products below or beyond single precision (coordinates near 1e-30 or 1e30), and
/// brought back to single precision divided by the largest, which keeps their signs; `None`
/// when all are zero (the triangle is degenerate in the ray's view) or NaN.
///
/// Inlined, though rarely run, as is [`Triangle::is_degenerate`]: a call inside the
/// traversal's loop clobbers every vector register (all are the caller's to save), so the
/// compiler kept the ray's lanes on the stack for the whole loop and reloaded them at every
/// node test. Inlined, the 8-wide AVX-512 node test reads them from registers (its stack
/// references 500 -> 295); callgrind, bvh8 AVX2 (16 registers, still spilled), the bunny,
/// instructions a ray: primary -1.5 %, incoherent -1.6 %, shadow +0.6 %.
#[inline(always)]
fn edges_f64(sheared: [f32; 6]) -> Option<(f32, f32, f32)> {
    let [ax, ay, bx, by, cx, cy] = sheared.map(f64::from);
    let (u, v, w) = (cx * by - cy * bx, ax * cy - ay * cx, bx * ay - by * ax);
    let largest = u.abs().max(v.abs()).max(w.abs());
    if largest > 0.0 {
        Some((
            (u / largest) as f32,
            (v / largest) as f32,
            (w / largest) as f32,
        ))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Ray;

    /// `(t, u, v)` in the units of the ray given (a prepared ray may scale its direction).
    fn hit(tri: &Triangle, o: Vec3, d: Vec3) -> Option<(f32, f32, f32)> {
        let r = PreparedRay::new(&Ray::new(o, d)).unwrap();
        tri.intersect(&r, f32::INFINITY)
            .map(|(t, u, v)| (t * r.t_unit, u, v))
    }

    #[test]
    fn the_centroid_of_corners_near_the_largest_float_is_finite() {
        // Found by fuzzing (fuzz/regressions/query/centroid-overflows.bin): the build
        // refused a finite triangle whose corners' sum overflowed.
        let t = Triangle::new(
            Vec3::new(-4.286385e-34, 2.0555553e25, -3.1307986e38),
            Vec3::new(-4.046114e-34, 8.42124e28, -3.1307986e38),
            Vec3::new(-4.1e-34, 1e26, -1.9401035e37),
        );
        let c = t.centroid();
        assert!(c.is_finite(), "{c}");
        assert!(t.bounds().min.cmple(c).all() && c.cmple(t.bounds().max).all());
        let nan = Triangle::new(Vec3::NAN, Vec3::ZERO, Vec3::ONE);
        assert!(!nan.centroid().is_finite());
    }

    #[test]
    fn a_ray_outside_a_huge_triangles_box_is_not_hit() {
        // Found by fuzzing (fuzz/regressions/query/origin-on-surface-hit-at-minus-zero.bin):
        // the corners lie near 1e21 and 4e34, and the ray starts 0.25 above the triangle's box
        // and leaves it. Its edge functions' products are beyond any precision, the edge test
        // passed it, and brute force reported a hit at t = -0.0 that a tree did not.
        let tri = Triangle::new(
            Vec3::new(-8.78065e21, -8.780711e21, -8.780711e21),
            Vec3::new(-8.780711e21, 9e-44, 6.8697e-41),
            Vec3::new(3.8333437e34, 3.4681e-41, 1.8435796e-38),
        );
        let o = Vec3::new(-1.0, 0.0, 0.25);
        assert!(o.z > tri.bounds().max.z);
        assert_eq!(hit(&tri, o, Vec3::new(-1.0, 0.0, 2.0)), None);
        // (...origin-4e-39-beside-a-huge-triangles-box.bin) A ray whose origin lies 4e-39
        // beside the box, its subnormal direction leading away.
        let o = Vec3::new(-1.0, 4.316268e-39, -0.0);
        assert!(o.y > tri.bounds().max.y);
        assert_eq!(hit(&tri, o, Vec3::new(-8.7e-44, 2.68e-43, 0.0)), None);
        // (...ray-6e-8-beside-a-deep-triangles-box.bin) A triangle 1e37 deep and 1e-17 wide,
        // and a ray that crosses the plane of its width 6e-8 before that of its height.
        let deep = Triangle::new(
            Vec3::new(-7.7014525e-28, 2.342306e-28, 4.6138596e31),
            Vec3::new(-1.3340692e-17, -9.476153e-34, 3.2896418e26),
            Vec3::new(3.57e-43, 0.0, -1.940118e37),
        );
        let (o, d) = (
            Vec3::new(0.13107777, 3.5692315, 2.7977724),
            Vec3::new(-0.13107783, -3.5692315, 8.421482e28),
        );
        let r = PreparedRay::new(&Ray::new(o, d)).unwrap();
        assert_eq!(deep.bounds().intersect(&r, f32::INFINITY), None);
        assert_eq!(hit(&deep, o, d), None);
        // (...origin-behind-a-plane-hit-at-zero.bin) A ray 3.6 below a 2e27-wide triangle in
        // the plane z = 0, leading away from it with a direction of 1.7e38: its projection
        // falls inside the triangle, even in double precision, and the distance rounded to
        // t = 0. Only the box says no (so the box is checked at every hit).
        let flat = Triangle::new(
            Vec3::new(2.2044007e27, 0.0, 8.8e-44),
            Vec3::new(-0.0, 2.2044289e27, 9.403955e-38),
            Vec3::new(-6.189804e26, 8.878436e-39, 1.7586498e-38),
        );
        let o = Vec3::new(-2.5894527, 3.4118204, -3.5765915);
        assert_eq!(hit(&flat, o, Vec3::splat(-1.6947395e38)), None);
        // The same triangle is still hit where a ray does cross it, at its first corner.
        let corner = tri.v[0];
        let (t, _, _) = hit(&tri, corner + Vec3::new(0.0, 0.0, 1e21), Vec3::NEG_Z).unwrap();
        assert!((t - 1e21).abs() <= 1e21 * 1e-6, "{t}");
    }

    #[test]
    fn a_degenerate_triangle_is_never_hit_even_through_its_line() {
        // Found by fuzzing (fuzz/regressions/query/): three collinear corners on the z axis,
        // a ray crossing that line at (0, 0, 4). The edge functions were rounding noise,
        // passed as a hit at t = 0.203 (a point off the triangle), and brute force found it
        // where a tree, culling by the triangle's box, did not.
        let t = Triangle::new(
            Vec3::ZERO,
            Vec3::new(0.0, 0.0, 8.0),
            Vec3::new(0.0, 0.0, -16.0),
        );
        assert!(t.is_degenerate());
        let o = Vec3::new(0.8565211, -2.2450466, -1.0207505);
        assert_eq!(
            hit(&t, o, Vec3::new(-0.8565211, 2.2450466, 5.0207505)),
            None
        );
        // Tiny but not degenerate: not taken for degenerate where f32 products underflow.
        let tiny = Triangle::new(Vec3::ZERO, Vec3::X * 1e-38, Vec3::Y * 1e-38);
        assert!(!tiny.is_degenerate());
    }

    #[test]
    fn hits_at_every_scale_of_the_float_range() {
        // The edge functions' products underflow to zero near 1e-30 and overflow near 1e30;
        // the single-precision test then missed every triangle there.
        for scale in [1e-38f32, 1e-30, 1.0, 1e30, 1e37] {
            let t = Triangle::new(
                Vec3::new(-1.0, -1.0, 0.0) * scale,
                Vec3::new(1.0, -1.0, 0.0) * scale,
                Vec3::new(0.0, 1.0, 0.0) * scale,
            );
            let o = Vec3::new(0.1, 0.2, 2.0) * scale;
            let (t, u, v) = hit(&t, o, Vec3::new(0.0, 0.0, -1.0) * scale).expect("a hit");
            assert!((t - 2.0).abs() < 1e-5, "scale {scale:e}: t = {t}");
            assert!(
                u > 0.0 && v > 0.0 && u + v < 1.0,
                "scale {scale:e}: {u} {v}"
            );
        }
    }

    #[test]
    fn hits_the_inside_and_misses_the_outside() {
        let t = Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y);
        let (t0, u, v) = hit(&t, Vec3::new(0.25, 0.25, 1.0), -Vec3::Z).unwrap();
        assert!((t0 - 1.0).abs() < 1e-6);
        assert!((u - 0.25).abs() < 1e-6 && (v - 0.25).abs() < 1e-6);
        // Both windings are hit (no back-face culling).
        assert!(hit(&t, Vec3::new(0.25, 0.25, -1.0), Vec3::Z).is_some());
        assert!(hit(&t, Vec3::new(0.75, 0.75, 1.0), -Vec3::Z).is_none());
        // Behind the origin: the segment starts at t = 0.
        assert!(hit(&t, Vec3::new(0.25, 0.25, -1.0), -Vec3::Z).is_none());
    }

    #[test]
    fn degenerate_and_nan_triangles_are_never_hit() {
        let line = Triangle::new(Vec3::ZERO, Vec3::X, Vec3::X * 2.0);
        assert!(line.is_degenerate());
        assert!(hit(&line, Vec3::new(1.0, 0.0, 1.0), -Vec3::Z).is_none());
        let point = Triangle::new(Vec3::ONE, Vec3::ONE, Vec3::ONE);
        assert!(hit(&point, Vec3::new(1.0, 1.0, 2.0), -Vec3::Z).is_none());
        let nan = Triangle::new(Vec3::new(f32::NAN, 0.0, 0.0), Vec3::X, Vec3::Y);
        assert!(hit(&nan, Vec3::new(0.2, 0.2, 1.0), -Vec3::Z).is_none());
    }

    #[test]
    fn shared_edge_of_two_triangles_is_hit_by_one() {
        // Two triangles sharing the diagonal of the unit square; rays exactly on the diagonal.
        let a = Triangle::new(Vec3::ZERO, Vec3::X, Vec3::ONE.with_z(0.0));
        let b = Triangle::new(Vec3::ZERO, Vec3::ONE.with_z(0.0), Vec3::Y);
        for i in 1..100 {
            let s = i as f32 / 100.0;
            let target = Vec3::new(s, s, 0.0);
            let d = Vec3::new(0.001 * i as f32, -0.0007, -1.0);
            let o = target - d * 3.0; // aim so that the ray crosses the diagonal
            assert!(
                hit(&a, o, d).is_some() || hit(&b, o, d).is_some(),
                "ray {i} slipped through the shared edge"
            );
        }
    }
}
