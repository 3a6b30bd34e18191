use glam::Vec3;

use super::{Aabb, Hit, PreparedRay};

/// A sphere by centre and radius.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    pub center: Vec3,
    pub radius: f32,
}

impl Sphere {
    pub fn new(center: Vec3, radius: f32) -> Self {
        Self { center, radius }
    }

    pub fn bounds(&self) -> Aabb {
        Aabb::new(self.center - self.radius, self.center + self.radius)
    }

    /// Ray-sphere intersection with the numerically careful form of Haines et al., "Precision
    /// Improvements for Ray/Sphere Intersection" (Ray Tracing Gems, 2019): the discriminant is
    /// computed from the distance of the centre to the ray line, which loses no precision for
    /// small spheres far away. Returns the nearest `t` in `[tmin, tmax]` (the far side when
    /// the origin is inside).
    #[inline]
    pub fn intersect(&self, r: &PreparedRay, tmax: f32) -> Option<f32> {
        let d = r.ray.dir;
        let f = r.ray.origin - self.center;
        let a = d.dot(d);
        let b = -f.dot(d);
        let l = f + d * (b / a);
        let disc = self.radius * self.radius - l.dot(l);
        if disc.is_nan() || disc < 0.0 {
            return None;
        }
        let c = f.dot(f) - self.radius * self.radius;
        let q = b + b.signum() * (a * disc).sqrt();
        let (mut t0, mut t1) = (c / q, q / a);
        if q == 0.0 {
            // The origin is at the centre of a zero-radius sphere, or worse: nothing to hit.
            return None;
        }
        if t0 > t1 {
            std::mem::swap(&mut t0, &mut t1);
        }
        [t0, t1].into_iter().find(|&t| t >= r.ray.tmin && t <= tmax)
    }

    /// [`Sphere::intersect`] as a [`Hit`] update for primitive `prim` (of the ray's
    /// instance).
    #[inline]
    pub fn intersect_hit(&self, r: &PreparedRay, prim: u32, hit: &mut Hit) -> bool {
        match self.intersect(r, hit.t) {
            Some(t) if hit.accepts(t, r.instance, prim) => {
                hit.set(t, r.instance, prim, 0.0, 0.0);
                true
            }
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Ray;

    #[test]
    fn hits_near_and_far_sides() {
        let s = Sphere::new(Vec3::new(0.0, 0.0, -5.0), 1.0);
        let r = PreparedRay::new(&Ray::new(Vec3::ZERO, -Vec3::Z)).unwrap();
        assert!((s.intersect(&r, f32::INFINITY).unwrap() - 4.0).abs() < 1e-6);
        let inside = PreparedRay::new(&Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::X)).unwrap();
        assert!((s.intersect(&inside, f32::INFINITY).unwrap() - 1.0).abs() < 1e-6);
        let miss = PreparedRay::new(&Ray::new(Vec3::new(0.0, 2.0, 0.0), -Vec3::Z)).unwrap();
        assert!(s.intersect(&miss, f32::INFINITY).is_none());
        let behind = PreparedRay::new(&Ray::new(Vec3::ZERO, Vec3::Z)).unwrap();
        assert!(s.intersect(&behind, f32::INFINITY).is_none());
    }

    #[test]
    fn small_far_sphere_keeps_precision() {
        let s = Sphere::new(Vec3::new(0.0, 0.0, -1.0e4), 0.01);
        let r = PreparedRay::new(&Ray::new(Vec3::ZERO, -Vec3::Z)).unwrap();
        let t = s.intersect(&r, f32::INFINITY).unwrap();
        assert!((t - (1.0e4 - 0.01)).abs() < 1e-2);
    }
}
