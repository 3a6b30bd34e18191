use glam::Vec3;

use super::PreparedRay;

/// An axis-aligned bounding box.
///
/// [`Aabb::EMPTY`] has `min = +inf` and `max = -inf`, so growing it by any point or box gives
/// exactly that point or box, wherever it lies (a box started at the smallest positive float
/// would stretch to the origin).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

/// `1 + 2 * gamma(3)` with `gamma(n) = n * eps / (1 - n * eps)` and `eps = 2^-24`: widening the
/// far slab distance by this keeps the box test conservative under rounding (Ize 2013,
/// "Robust BVH Ray Traversal").
pub(crate) const FAR_SCALE: f32 =
    1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

impl Aabb {
    /// The box that contains nothing.
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    #[inline]
    pub fn new(min: Vec3, max: Vec3) -> Self {
        Self { min, max }
    }

    /// The box of a single point.
    #[inline]
    pub fn from_point(p: Vec3) -> Self {
        Self { min: p, max: p }
    }

    /// The box of a set of points.
    #[inline(always)]
    pub fn from_points(points: impl IntoIterator<Item = Vec3>) -> Self {
        points
            .into_iter()
            .fold(Self::EMPTY, |b, p| b.union_point(p))
    }

    #[inline(always)]
    pub fn union_point(self, p: Vec3) -> Self {
        Self {
            min: min3(self.min, p),
            max: max3(self.max, p),
        }
    }

    #[inline(always)]
    pub fn union(self, o: Aabb) -> Self {
        Self {
            min: min3(self.min, o.min),
            max: max3(self.max, o.max),
        }
    }

    /// Whether the box contains no point.
    #[inline]
    pub fn is_empty(&self) -> bool {
        !(self.min.x <= self.max.x && self.min.y <= self.max.y && self.min.z <= self.max.z)
    }

    /// Whether all six bounds are finite numbers.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.min.is_finite() && self.max.is_finite()
    }

    #[inline]
    pub fn extent(&self) -> Vec3 {
        if self.is_empty() {
            Vec3::ZERO
        } else {
            self.max - self.min
        }
    }

    /// The centre; for a finite box near the largest float, whose corners' sum overflows,
    /// the halves are added instead. Inlined: the build's input takes one per triangle.
    #[inline]
    pub fn center(&self) -> Vec3 {
        let c = (self.min + self.max) * 0.5;
        if c.is_finite() || !self.is_finite() {
            c
        } else {
            self.min * 0.5 + self.max * 0.5
        }
    }

    /// Surface area; 0 for an empty box.
    #[inline]
    pub fn area(&self) -> f32 {
        let e = self.extent();
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }

    /// The index of the longest axis; the first of equal ones (x before y before z), so the
    /// choice is deterministic when two axes tie.
    #[inline]
    pub fn longest_axis(&self) -> usize {
        let e = self.extent();
        if e.x >= e.y && e.x >= e.z {
            0
        } else if e.y >= e.z {
            1
        } else {
            2
        }
    }

    /// The points in both boxes (boundaries included): [`Aabb::EMPTY`] when they do not meet.
    #[inline]
    pub fn intersection(&self, o: &Aabb) -> Aabb {
        let b = Aabb::new(self.min.max(o.min), self.max.min(o.max));
        if b.is_empty() {
            Aabb::EMPTY
        } else {
            b
        }
    }

    /// The parts of the box on either side of the plane `x[axis] = pos` (both include the
    /// plane), each [`Aabb::EMPTY`] where the box does not reach.
    #[inline]
    pub fn split_at(&self, axis: usize, pos: f32) -> (Aabb, Aabb) {
        let (mut left, mut right) = (*self, *self);
        left.max[axis] = left.max[axis].min(pos);
        right.min[axis] = right.min[axis].max(pos);
        let nonempty = |b: Aabb| if b.is_empty() { Aabb::EMPTY } else { b };
        (nonempty(left), nonempty(right))
    }

    /// Whether `o` lies inside this box (boundaries included). An empty `o` is inside any box.
    #[inline]
    pub fn contains(&self, o: &Aabb) -> bool {
        o.is_empty() || (self.min.cmple(o.min).all() && self.max.cmpge(o.max).all())
    }

    /// The slab test: the distance at which the ray segment `[tmin, tmax]` enters the box, or
    /// `None` when the segment misses it. Only the segment counts, not the infinite line: a box
    /// behind the origin or beyond `tmax` is missed.
    ///
    /// Zero direction components give infinite inverse components; a ray parallel to a slab
    /// and inside it gets `-inf..+inf` from that slab, and outside it is rejected. The one
    /// case that yields NaN (origin exactly on the slab plane, direction parallel to it) is
    /// discarded by `f32::min`/`f32::max`, which return the other operand, so such a ray
    /// counts as inside that slab.
    #[inline(always)]
    pub fn intersect(&self, ray: &PreparedRay, tmax: f32) -> Option<f32> {
        let o = ray.ray.origin;
        let inv = ray.inv_dir;
        // Near and far planes by the direction's sign rather than by comparing the two slab
        // distances, so an empty box (min > max) stays empty.
        let slab = |lo: f32, hi: f32, o: f32, inv: f32| {
            let (t0, t1) = ((lo - o) * inv, (hi - o) * inv);
            if inv < 0.0 {
                (t1, t0)
            } else {
                (t0, t1)
            }
        };
        let (nx, fx) = slab(self.min.x, self.max.x, o.x, inv.x);
        let (ny, fy) = slab(self.min.y, self.max.y, o.y, inv.y);
        let (nz, fz) = slab(self.min.z, self.max.z, o.z, inv.z);
        // `x > acc` is false for a NaN `x`, so these skip the NaN of a ray lying in a slab's
        // plane, in one instruction each (f32::max's NaN rules cost three).
        let max = |acc: f32, x: f32| if x > acc { x } else { acc };
        let min = |acc: f32, x: f32| if x < acc { x } else { acc };
        let tnear = max(max(max(ray.ray.tmin, nx), ny), nz);
        let tfar = min(min(min(f32::INFINITY, fx), fy), fz) * FAR_SCALE;
        if tnear <= min(tmax, tfar) {
            Some(tnear)
        } else {
            None
        }
    }
}

/// Component-wise minimum by plain comparison: one instruction per component, where
/// `f32::min`'s NaN rules cost three. Builders only see finite boxes ([`crate::BuildInput`]
/// checks), and a NaN in `b` still propagates.
#[inline(always)]
fn min3(a: Vec3, b: Vec3) -> Vec3 {
    let m = |a: f32, b: f32| if a < b { a } else { b };
    Vec3::new(m(a.x, b.x), m(a.y, b.y), m(a.z, b.z))
}

#[inline(always)]
fn max3(a: Vec3, b: Vec3) -> Vec3 {
    let m = |a: f32, b: f32| if a > b { a } else { b };
    Vec3::new(m(a.x, b.x), m(a.y, b.y), m(a.z, b.z))
}

impl Default for Aabb {
    fn default() -> Self {
        Self::EMPTY
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Ray;

    fn prep(o: Vec3, d: Vec3) -> PreparedRay {
        PreparedRay::new(&Ray::new(o, d)).unwrap()
    }

    #[test]
    fn empty_box_grows_to_exactly_the_point_even_at_negative_coordinates() {
        // The reference tracer started boxes at f32::MIN_POSITIVE, which stretched every box
        // at negative coordinates to the origin.
        let p = Vec3::new(-5.0, -6.0, -7.0);
        let b = Aabb::EMPTY.union_point(p);
        assert_eq!(b.min, p);
        assert_eq!(b.max, p);
        let b = Aabb::from_points([Vec3::new(-3.0, -2.0, -9.0), Vec3::new(-1.0, -1.0, -8.0)]);
        assert_eq!(b.max, Vec3::new(-1.0, -1.0, -8.0));
        assert!(Aabb::EMPTY.is_empty());
        assert_eq!(Aabb::EMPTY.area(), 0.0);
    }

    #[test]
    fn slab_test_handles_zero_direction_components() {
        let b = Aabb::new(Vec3::splat(-1.0), Vec3::splat(1.0));
        // Along +x only, inside the y and z slabs: hit at t = 1 (entering x = -1 from x = -2).
        assert_eq!(
            b.intersect(&prep(Vec3::new(-2.0, 0.0, 0.0), Vec3::X), f32::INFINITY),
            Some(1.0)
        );
        // Along +x only, outside the y slab: miss.
        assert_eq!(
            b.intersect(&prep(Vec3::new(-2.0, 2.0, 0.0), Vec3::X), f32::INFINITY),
            None
        );
        // Negative zero components too.
        let d = Vec3::new(-1.0, -0.0, 0.0);
        assert_eq!(
            b.intersect(&prep(Vec3::new(3.0, 0.5, 0.5), d), f32::INFINITY),
            Some(2.0)
        );
        // Origin exactly on a face plane, moving parallel to it: no NaN escapes.
        let r = b.intersect(&prep(Vec3::new(-2.0, 1.0, 0.0), Vec3::X), f32::INFINITY);
        assert!(r.is_none() || r == Some(1.0));
    }

    #[test]
    fn slab_test_tests_the_segment_not_the_line() {
        let b = Aabb::new(Vec3::splat(-1.0), Vec3::splat(1.0));
        // Box behind the origin: the infinite line crosses it, the ray does not.
        assert_eq!(
            b.intersect(&prep(Vec3::new(5.0, 0.0, 0.0), Vec3::X), f32::INFINITY),
            None
        );
        // Box beyond tmax.
        assert_eq!(
            b.intersect(&prep(Vec3::new(-5.0, 0.0, 0.0), Vec3::X), 3.0),
            None
        );
        // Origin inside: enters at tmin.
        assert_eq!(
            b.intersect(&prep(Vec3::ZERO, Vec3::Y), f32::INFINITY),
            Some(0.0)
        );
    }

    #[test]
    fn flat_and_infinite_boxes() {
        let flat = Aabb::new(Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 0.0, 1.0));
        assert_eq!(
            flat.intersect(&prep(Vec3::new(0.0, 2.0, 0.0), -Vec3::Y), f32::INFINITY),
            Some(2.0)
        );
        let inf = Aabb::new(Vec3::splat(f32::NEG_INFINITY), Vec3::splat(f32::INFINITY));
        assert!(inf
            .intersect(&prep(Vec3::ZERO, Vec3::ONE), f32::INFINITY)
            .is_some());
        assert!(Aabb::EMPTY
            .intersect(&prep(Vec3::ZERO, Vec3::ONE), f32::INFINITY)
            .is_none());
    }

    #[test]
    fn longest_axis_breaks_ties_deterministically() {
        let b = Aabb::new(Vec3::ZERO, Vec3::new(2.0, 2.0, 1.0));
        assert_eq!(b.longest_axis(), 0);
        let b = Aabb::new(Vec3::ZERO, Vec3::new(1.0, 2.0, 2.0));
        assert_eq!(b.longest_axis(), 1);
        assert_eq!(Aabb::from_point(Vec3::ONE).longest_axis(), 0);
    }
}
