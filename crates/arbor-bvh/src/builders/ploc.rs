//! PLOC, parallel locally-ordered clustering (Meister and Bittner 2018, "Parallel
//! Locally-Ordered Clustering for Bounding Volume Hierarchy Construction").
//!
//! Clusters start as the primitives in Morton order. Each round, every cluster finds its
//! nearest neighbour among the `radius` clusters on either side (distance: the surface area
//! of their union), every pair that chose each other merges, and the survivors are compacted
//! in order. Rounds repeat until one cluster is left. The neighbour search is parallel.
//!
//! Ties are broken by position, which makes the choice a strict order on pairs: the best
//! pair of a round always chooses each other, so every round merges at least once, and the
//! result is the same on any number of threads. Among equally distant neighbours the nearer
//! position wins, then the pair starting at an even position, so a run of identical boxes
//! pairs up as (0, 1), (2, 3), ... and merges in log2 rounds rather than one pair a round.

use rayon::prelude::*;

use super::arena::{Arena, ArenaNode, NONE};
use crate::{BuildInput, BuildOptions, Bvh};

pub(crate) fn build(input: &BuildInput, o: &BuildOptions, radius: usize) -> Bvh {
    let n = input.len();
    if n == 0 {
        return Bvh::default();
    }
    let (order, _) = super::morton::sorted_codes(n, |i| input.centroids[i]).expect("checked input");
    let mut arena = Arena {
        nodes: order
            .iter()
            .enumerate()
            .map(|(k, &p)| ArenaNode::leaf(input.boxes[p as usize], k as u32, 1))
            .collect(),
        order,
        root: NONE,
    };
    arena.nodes.reserve(n);
    let radius = radius.max(1);
    let mut clusters: Vec<u32> = (0..n as u32).collect();
    while clusters.len() > 1 {
        let boxes: Vec<_> = clusters
            .iter()
            .map(|&c| arena.nodes[c as usize].bounds)
            .collect();
        let m = clusters.len();
        let nearest: Vec<usize> = (0..m)
            .into_par_iter()
            .map(|i| {
                let lo = i.saturating_sub(radius);
                let hi = (i + radius).min(m - 1);
                let mut best = (f32::INFINITY, usize::MAX);
                for j in (lo..=hi).filter(|&j| j != i) {
                    let d = boxes[i].union(boxes[j]).area();
                    // A strict order on pairs (see the module comment).
                    if d < best.0 || (d == best.0 && pair_key(i, j) < pair_key(i, best.1)) {
                        best = (d, j);
                    }
                }
                best.1
            })
            .collect();
        let mut next = Vec::with_capacity(m);
        for i in 0..m {
            let j = nearest[i];
            if nearest[j] == i {
                if i < j {
                    let (a, b) = (clusters[i], clusters[j]);
                    let id = arena.nodes.len() as u32;
                    arena
                        .nodes
                        .push(ArenaNode::inner(boxes[i].union(boxes[j]), a, b));
                    arena.link(id, a, b);
                    next.push(id);
                }
            } else {
                next.push(clusters[i]);
            }
        }
        clusters = next;
    }
    arena.root = clusters[0];
    arena.to_bvh(Some((o.costs, o.max_leaf_size)))
}

/// The tie-breaking key of the pair `(i, j)`: their gap, whether the pair starts at an odd
/// position, and where it starts. Unique per pair.
fn pair_key(i: usize, j: usize) -> (usize, bool, usize) {
    let lo = i.min(j);
    (i.abs_diff(j), lo % 2 == 1, lo)
}
