//! Full-sweep SAH (MacDonald and Booth 1990; Wald, Boulos and Shirley 2007): on each axis the
//! primitives are sorted by centroid and every split between neighbours is scored by the
//! surface area heuristic. The best tree a greedy top-down SAH build can make, at the price of
//! sorting at every node.

use super::topdown::{by_centroid, sah_prefers_leaf, without_sah, Decision, PrimRef, SplitRule};
use crate::{Aabb, BuildOptions};

pub(crate) struct Sweep<'a> {
    pub options: &'a BuildOptions,
}

impl SplitRule for Sweep<'_> {
    fn split(&self, prims: &mut [PrimRef], bounds: &Aabb, _cb: &Aabb) -> Decision {
        let o = self.options;
        let n = prims.len();
        let area = bounds.area();
        if area <= 0.0 {
            return without_sah(n, o.max_leaf_size);
        }
        let c = o.costs;
        let mut best = (f32::INFINITY, 0usize, 0usize);
        let mut best_order: Vec<PrimRef> = Vec::new();
        let mut sorted = prims.to_vec();
        let mut right_area = vec![0f32; n];
        for a in 0..3 {
            sorted.sort_unstable_by(|x, y| by_centroid(x, y, a));
            let mut acc = Aabb::EMPTY;
            for i in (1..n).rev() {
                acc = acc.union(sorted[i].bounds);
                right_area[i] = acc.area();
            }
            let mut left = Aabb::EMPTY;
            let mut improved = false;
            for i in 1..n {
                left = left.union(sorted[i - 1].bounds);
                let cost = c.traversal
                    + c.intersection * (left.area() * i as f32 + right_area[i] * (n - i) as f32)
                        / area;
                if cost < best.0 {
                    best = (cost, a, i);
                    improved = true;
                }
            }
            if improved {
                best_order.clone_from(&sorted);
            }
        }
        // No split had a finite cost: the boxes' areas overflow a float (coordinates near
        // 1e38), so the SAH cannot rank them; split without it.
        if best_order.is_empty() {
            return without_sah(n, o.max_leaf_size);
        }
        if sah_prefers_leaf(n, best.0, c, o.max_leaf_size) {
            return Decision::Leaf;
        }
        prims.copy_from_slice(&best_order);
        Decision::Split(best.2)
    }
}
