//! The interface between a tree and the geometry it indexes.

use glam::Vec3;

use crate::{Aabb, Hit, PreparedRay, Triangle};

/// A set of primitives a tree can be built over and queried against.
///
/// The tree never owns geometry: it stores indices `0..len()` into the caller's set, and a
/// query calls [`Primitives::intersect`] for each candidate.
pub trait Primitives: Sync {
    /// Number of primitives.
    fn len(&self) -> usize;

    /// Whether there are no primitives.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The box of primitive `i`. A primitive with a non-finite coordinate must report a
    /// non-finite box so that building refuses it.
    fn bounds(&self, i: usize) -> Aabb;

    /// The point builders sort and split primitive `i` by; the box centre unless overridden.
    fn centroid(&self, i: usize) -> Vec3 {
        self.bounds(i).center()
    }

    /// Intersect primitive `i` with the ray up to `hit.t`; when the hit is accepted by
    /// [`Hit::accepts`], write it (with `prim = i`) and return `true`.
    fn intersect(&self, i: u32, ray: &PreparedRay, hit: &mut Hit) -> bool;
}

/// Triangles by their corners, indexed in the order given (file order for a loaded mesh).
#[derive(Clone, Debug, Default)]
pub struct TriangleMesh {
    pub triangles: Vec<Triangle>,
}

impl TriangleMesh {
    pub fn new(triangles: Vec<Triangle>) -> Self {
        Self { triangles }
    }
}

/// The box of a triangle, or a NaN box when a corner is not finite (so that builders refuse
/// it rather than silently dropping the bad corner, as `min`/`max` would).
pub fn triangle_bounds(t: &Triangle) -> Aabb {
    if t.v.iter().all(|p| p.is_finite()) {
        t.bounds()
    } else {
        Aabb::new(Vec3::NAN, Vec3::NAN)
    }
}

impl Primitives for TriangleMesh {
    fn len(&self) -> usize {
        self.triangles.len()
    }

    fn bounds(&self, i: usize) -> Aabb {
        triangle_bounds(&self.triangles[i])
    }

    fn centroid(&self, i: usize) -> Vec3 {
        self.triangles[i].centroid()
    }

    #[inline(always)]
    fn intersect(&self, i: u32, ray: &PreparedRay, hit: &mut Hit) -> bool {
        self.triangles[i as usize].intersect_hit(ray, i, hit)
    }
}
