//! Object median: split the range in half by centroid on the longest axis of the centroid
//! bounds. Balanced by construction (depth `log2 n`), blind to empty space; the leaf size is
//! decided by the SAH.

use super::topdown::{median_split, range_bounds, sah_prefers_leaf, Decision, PrimRef, SplitRule};
use crate::{Aabb, BuildOptions};

pub(crate) struct Median<'a> {
    pub options: &'a BuildOptions,
}

impl SplitRule for Median<'_> {
    fn split(&self, prims: &mut [PrimRef], bounds: &Aabb, centroid_bounds: &Aabb) -> Decision {
        let n = prims.len();
        let k = median_split(prims, centroid_bounds.longest_axis());
        let o = self.options;
        if n <= o.max_leaf_size {
            let area = bounds.area();
            let l = range_bounds(&prims[..k]).bounds();
            let r = range_bounds(&prims[k..]).bounds();
            let c = o.costs;
            let cost = c.traversal
                + c.intersection * (l.area() * k as f32 + r.area() * (n - k) as f32) / area;
            if area > 0.0 && sah_prefers_leaf(n, cost, c, o.max_leaf_size) {
                return Decision::Leaf;
            }
        }
        Decision::Split(k)
    }
}
