//! LBVH (Lauterbach et al. 2009): primitives sorted along the Morton curve, and the binary
//! radix tree over the sorted codes (Karras 2012, "Maximizing Parallelism in the
//! Construction of BVHs, Octrees, and k-d Trees"), whose leaves are then merged by the SAH.
//!
//! The radix tree splits each range of sorted codes where its highest differing bit changes
//! (found by binary search); equal codes are told apart by their positions, as Karras' index
//! fallback does, which splits a run of equal codes near its middle without any SAH. Built
//! top down, each subtree is a parallel task writing its own slice of the node array (as the
//! top-down builders do), and the same pass computes the boxes and merges leaves on the way
//! back up: a subtree of at most `max_leaf_size` primitives becomes one leaf when testing
//! them all costs less than its nodes (and, in a tree made for a wide one, a subtree of three
//! or fewer always: one triangle block). No arena, no parent links, no sequential pass over the
//! tree; the same tree as the bottom-up construction, laid out depth first.

use super::morton::sorted_codes;
use super::topdown::{compact, unused_slots, MEDIAN_DEPTH, UNUSED};
use crate::bvh::Node;
use crate::{Aabb, BuildInput, BuildOptions, Bvh, SahCosts};

/// Ranges at least this large build their two halves as parallel tasks.
const PARALLEL_THRESHOLD: usize = 4096;

/// What every subtree reads: the codes and boxes in Morton order, and the leaf rule.
struct Radix<'a> {
    codes: &'a [u64],
    boxes: &'a [Aabb],
    costs: SahCosts,
    max_leaf: usize,
    /// Subtrees of at most this many primitives are one leaf whatever they cost
    /// ([`super::Target::whole`]; at most the largest leaf).
    whole: usize,
}

pub(crate) fn build(input: &BuildInput, o: &BuildOptions, whole: usize) -> Bvh {
    use rayon::prelude::*;
    let n = input.len();
    if n == 0 {
        return Bvh::default();
    }
    let (order, codes) = sorted_codes(input);
    // The boxes in Morton order, so each subtree reads a contiguous run.
    let boxes: Vec<Aabb> = order
        .par_iter()
        .with_min_len(1 << 14)
        .map(|&p| input.boxes[p as usize])
        .collect();
    let radix = Radix {
        codes: &codes,
        boxes: &boxes,
        costs: o.costs,
        max_leaf: o.max_leaf_size,
        whole,
    };
    let mut slots = unused_slots(2 * n - 1);
    let (root, rest) = slots.split_first_mut().expect("n > 0");
    radix.subtree(0, n, root, 1, rest, 0);
    Bvh {
        nodes: compact(&slots),
        order,
    }
}

impl Radix<'_> {
    /// Where the range `lo..hi` (at least two keys) splits: the first key of its second
    /// child. Past [`MEDIAN_DEPTH`] (runs of codes too alike for traversal's stack), the
    /// middle.
    fn split(&self, lo: usize, hi: usize, depth: usize) -> usize {
        let last = hi - 1;
        let (a, b) = (self.codes[lo], self.codes[last]);
        if depth >= MEDIAN_DEPTH {
            return lo + (hi - lo) / 2;
        }
        if a == b {
            // Equal codes: by the positions' highest differing bit, as Karras' `delta`
            // extends the key with the index.
            let bit = 63 - ((lo ^ last) as u64).leading_zeros();
            return (last >> bit) << bit;
        }
        let prefix = (a ^ b).leading_zeros();
        // The last key sharing more than `prefix` leading bits with the first.
        let (mut at, mut step) = (lo, last - lo);
        loop {
            step = step.div_ceil(2);
            let probe = at + step;
            if probe < last && (a ^ self.codes[probe]).leading_zeros() > prefix {
                at = probe;
            }
            if step <= 1 {
                break;
            }
        }
        at + 1
    }

    /// Build the subtree over keys `lo..hi` into `node`, its descendants into `region`
    /// (whose first slot is `base`); returns its box and SAH cost (unnormalised).
    fn subtree(
        &self,
        lo: usize,
        hi: usize,
        node: &mut Node,
        base: usize,
        region: &mut [Node],
        depth: usize,
    ) -> (Aabb, f32) {
        let c = self.costs;
        let k = hi - lo;
        if k == 1 {
            let b = self.boxes[lo];
            *node = Node::leaf(b, lo as u32, 1);
            return (b, c.intersection * b.area());
        }
        if k <= self.whole {
            // One leaf whatever its subtree would cost (below), so its subtree is not built:
            // the same box (a union, in any order) and cost.
            let bounds = self.boxes[lo..hi]
                .iter()
                .fold(Aabb::EMPTY, |b, &p| b.union(p));
            *node = Node::leaf(bounds, lo as u32, k as u32);
            region[..2 * (k - 1)].fill(UNUSED);
            return (bounds, c.intersection * k as f32 * bounds.area());
        }
        let mid = self.split(lo, hi, depth);
        let kl = mid - lo;
        let (children, rest) = region.split_at_mut(2);
        let (left_node, right_node) = children.split_at_mut(1);
        let (left_region, right_region) = rest.split_at_mut(2 * (kl - 1));
        let (lbase, rbase) = (base + 2, base + 2 + 2 * (kl - 1));
        let mut left = || self.subtree(lo, mid, &mut left_node[0], lbase, left_region, depth + 1);
        let mut right =
            || self.subtree(mid, hi, &mut right_node[0], rbase, right_region, depth + 1);
        let ((lb, lc), (rb, rc)) = if k >= PARALLEL_THRESHOLD {
            rayon::join(left, right)
        } else {
            (left(), right())
        };
        let bounds = lb.union(rb);
        let area = bounds.area();
        let split_cost = c.traversal * area + lc + rc;
        let leaf_cost = c.intersection * k as f32 * area;
        if k <= self.whole || (k <= self.max_leaf && leaf_cost <= split_cost) {
            // One leaf over the whole range: its nodes below are dropped.
            *node = Node::leaf(bounds, lo as u32, k as u32);
            region[..2 * (k - 1)].fill(UNUSED);
            return (bounds, leaf_cost);
        }
        *node = Node::inner(bounds, base as u32);
        (bounds, split_cost)
    }
}
