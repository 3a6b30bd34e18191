//! The reference method: split at the midpoint of the centroid bounds on their longest axis,
//! with small leaves (the "BVH study" tracer uses at most 3 objects per leaf).

use super::topdown::{partition, Decision, PrimRef, SplitRule};
use crate::{Aabb, BuildOptions};

pub(crate) struct Midpoint<'a> {
    pub options: &'a BuildOptions,
}

impl SplitRule for Midpoint<'_> {
    fn split(&self, prims: &mut [PrimRef], _bounds: &Aabb, centroid_bounds: &Aabb) -> Decision {
        if prims.len() <= self.options.max_leaf_size.max(1) {
            return Decision::Leaf;
        }
        let axis = centroid_bounds.longest_axis();
        let mid = (centroid_bounds.min[axis] + centroid_bounds.max[axis]) * 0.5;
        // An empty side (possible when rounding puts `mid` on an extreme) is handled by the
        // driver's median fallback.
        Decision::Partitioned(partition(prims, |p| p.centroid[axis] < mid))
    }
}
