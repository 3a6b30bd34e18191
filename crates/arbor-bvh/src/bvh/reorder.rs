use super::Bvh;
use crate::{Hit, PreparedRay, Primitives, Triangle};

/// Triangles copied into the order the tree's leaves hold them, each with its original index.
///
/// A leaf's triangles then lie next to each other in memory, and a query reads them in
/// sequence instead of jumping through the tree's primitive order into the caller's array.
/// Hits still report the original index, and ties still go to the lower original index, so
/// the answers are exactly those of the tree over the original triangles.
#[derive(Clone, Debug)]
pub struct LeafOrderedTriangles {
    triangles: Vec<Triangle>,
    ids: Vec<u32>,
}

impl LeafOrderedTriangles {
    /// The triangles of `bvh` in leaf order, and the same tree turned to index them directly
    /// (its primitive order becomes the identity).
    pub fn new(mut bvh: Bvh, triangles: &[Triangle]) -> (Bvh, LeafOrderedTriangles) {
        let ordered = LeafOrderedTriangles {
            triangles: bvh.order.iter().map(|&i| triangles[i as usize]).collect(),
            ids: bvh.order.clone(),
        };
        for (slot, i) in bvh.order.iter_mut().enumerate() {
            *i = slot as u32;
        }
        (bvh, ordered)
    }

    /// The original index of the triangle in slot `i`.
    pub fn original_index(&self, i: usize) -> u32 {
        self.ids[i]
    }

    /// Bytes of the copy (triangles and indices).
    pub fn bytes(&self) -> usize {
        self.triangles.len() * std::mem::size_of::<Triangle>() + self.ids.len() * 4
    }
}

impl Primitives for LeafOrderedTriangles {
    fn len(&self) -> usize {
        self.triangles.len()
    }

    fn bounds(&self, i: usize) -> crate::Aabb {
        crate::primitives::triangle_bounds(&self.triangles[i])
    }

    fn centroid(&self, i: usize) -> glam::Vec3 {
        self.triangles[i].centroid()
    }

    #[inline(always)]
    fn intersect(&self, i: u32, ray: &PreparedRay, hit: &mut Hit) -> bool {
        self.triangles[i as usize].intersect_hit(ray, self.ids[i as usize], hit)
    }
}
