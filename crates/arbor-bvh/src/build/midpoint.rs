//! The reference method: split at the midpoint of the centroid bounds on their longest axis,
//! with small leaves (the "BVH study" tracer uses at most 3 objects per leaf).

use super::topdown::{Decision, SplitRule};
use crate::{Aabb, BuildInput, BuildOptions};

pub(crate) struct Midpoint<'a> {
    pub options: &'a BuildOptions,
}

impl SplitRule for Midpoint<'_> {
    fn split(
        &self,
        input: &BuildInput,
        prims: &mut [u32],
        _bounds: &Aabb,
        centroid_bounds: &Aabb,
    ) -> Decision {
        if prims.len() <= self.options.max_leaf_size.max(1) {
            return Decision::Leaf;
        }
        let axis = centroid_bounds.longest_axis();
        let mid = (centroid_bounds.min[axis] + centroid_bounds.max[axis]) * 0.5;
        // An empty side (possible when rounding puts `mid` on an extreme) is handled by the
        // driver's median fallback.
        Decision::Split(partition(prims, |p| {
            input.centroids[p as usize][axis] < mid
        }))
    }
}

/// Move the elements satisfying `left` to the front, keeping it deterministic; returns their
/// count.
pub(crate) fn partition(prims: &mut [u32], left: impl Fn(u32) -> bool) -> usize {
    let mut k = 0;
    for i in 0..prims.len() {
        if left(prims[i]) {
            prims.swap(i, k);
            k += 1;
        }
    }
    k
}
