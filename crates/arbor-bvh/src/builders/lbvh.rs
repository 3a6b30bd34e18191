//! LBVH (Lauterbach et al. 2009): primitives sorted along the Morton curve, and the binary
//! radix tree over the sorted codes (Karras 2012, "Maximizing Parallelism in the
//! Construction of BVHs, Octrees, and k-d Trees"), whose leaves are then merged by the SAH.
//!
//! The radix tree splits each range of sorted codes where its highest differing bit changes
//! (found by binary search); equal codes are told apart by their positions, as Karras' index
//! fallback does, which splits a run of equal codes near its middle without any SAH. Built
//! top down, large subtrees as parallel tasks, each small one by one task appending its
//! nodes to a vector of its own ([`super::assemble`]), and the same pass computes the boxes
//! and merges leaves on the way back up: a subtree of at most `max_leaf_size` primitives
//! becomes one leaf when testing them all costs less than its nodes (and, in a tree made for
//! a wide one, a subtree of four or fewer always: one triangle block). No arena, no parent
//! links, no sequential pass over the tree; the same tree as the bottom-up construction,
//! laid out depth first.

use super::assemble::{assemble, Below};
use super::morton::sorted_codes;
use super::topdown::{MEDIAN_DEPTH, UNUSED};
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
    build_from(
        input.len(),
        |i| input.boxes[i],
        |i| input.centroids[i],
        o,
        whole,
    )
    .expect("checked input")
}

/// The tree over primitives `0..n`, read through `bounds` and `centroid` (twice each: for
/// the codes, and for the boxes in Morton order), or `None` where a box is not finite or
/// empty, or a centroid not finite, as [`BuildInput::new`] checks. Reading the primitives
/// themselves saves writing the input's arrays of boxes and centroids (36 bytes a primitive)
/// and reading them back three times (to check them, for the codes, for the boxes in order).
pub(crate) fn build_from(
    n: usize,
    bounds: impl Fn(usize) -> Aabb + Sync,
    centroid: impl Fn(usize) -> glam::Vec3 + Sync,
    o: &BuildOptions,
    whole: usize,
) -> Option<Bvh> {
    use rayon::prelude::*;
    if n == 0 {
        return Some(Bvh::default());
    }
    let (order, codes) = sorted_codes(n, centroid)?;
    // The boxes in Morton order, so each subtree reads a contiguous run.
    let boxes: Vec<Aabb> = order
        .par_iter()
        .with_min_len(1 << 14)
        .map(|&p| bounds(p as usize))
        .collect();
    if !boxes
        .par_iter()
        .with_min_len(1 << 14)
        .all(|b| b.is_finite() && !b.is_empty())
    {
        return None;
    }
    let radix = Radix {
        codes: &codes,
        boxes: &boxes,
        costs: o.costs,
        max_leaf: o.max_leaf_size,
        whole,
    };
    let (root, _, _, below) = radix.tree(0, n, 0);
    Some(Bvh {
        nodes: assemble(root, &below),
        order,
    })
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

    /// The subtree over keys `lo..hi`: its root (an inner root's children numbered from
    /// the start of its descendants), box, SAH cost (unnormalised) and descendants. Ranges
    /// of at least [`PARALLEL_THRESHOLD`] keys build their halves as parallel tasks, smaller
    /// ones as one ([`Radix::run`]).
    fn tree(&self, lo: usize, hi: usize, depth: usize) -> (Node, Aabb, f32, Below) {
        let k = hi - lo;
        if k < PARALLEL_THRESHOLD {
            // A subtree of `k` keys has at most `2 (k - 1)` descendants.
            let mut below = Vec::with_capacity(2 * (k - 1));
            let (root, cost) = self.run(lo, hi, depth, &mut below);
            return (root, root.bounds(), cost, Below::Run(below));
        }
        let mid = self.split(lo, hi, depth);
        let ((l, lb, lc, left), (r, rb, rc, right)) = rayon::join(
            || self.tree(lo, mid, depth + 1),
            || self.tree(mid, hi, depth + 1),
        );
        let bounds = lb.union(rb);
        match self.merged(k, bounds.area(), lc + rc) {
            (true, cost) => (
                Node::leaf(bounds, lo as u32, k as u32),
                bounds,
                cost,
                Below::NONE,
            ),
            (false, cost) => (
                Node::inner(bounds, 0),
                bounds,
                cost,
                Below::split([l, r], left, right),
            ),
        }
    }

    /// The subtree over keys `lo..hi` by one task, its descendants appended to `out` in the
    /// builders' order: its two children, then the left one's descendants, then the right
    /// one's (so a subtree merged into a leaf is cut off the end). Returns its root (an inner
    /// root's children numbered as their place in `out`, its box the subtree's) and SAH cost.
    #[inline(always)]
    fn run(&self, lo: usize, hi: usize, depth: usize, out: &mut Vec<Node>) -> (Node, f32) {
        let c = self.costs;
        let k = hi - lo;
        if k == 1 {
            let b = self.boxes[lo];
            return (Node::leaf(b, lo as u32, 1), c.intersection * b.area());
        }
        if k <= self.whole {
            // One leaf whatever its subtree would cost (as `merged` decides), so its subtree
            // is not built: the same box (a union, in any order) and cost.
            let bounds = self.boxes[lo..hi]
                .iter()
                .fold(Aabb::EMPTY, |b, &p| b.union(p));
            let cost = c.intersection * k as f32 * bounds.area();
            return (Node::leaf(bounds, lo as u32, k as u32), cost);
        }
        let mid = self.split(lo, hi, depth);
        let at = out.len();
        out.extend([UNUSED; 2]);
        let lc = self.child(lo, mid, depth + 1, out, at);
        let rc = self.child(mid, hi, depth + 1, out, at + 1);
        let bounds = out[at].bounds().union(out[at + 1].bounds());
        let (leaf, cost) = self.merged(k, bounds.area(), lc + rc);
        if leaf {
            out.truncate(at);
            return (Node::leaf(bounds, lo as u32, k as u32), cost);
        }
        (Node::inner(bounds, at as u32), cost)
    }

    /// [`Radix::run`] for a child, its root written to `out[slot]`; returns its cost. The
    /// parent reads the two children's boxes from `out`: returned by value, a child's node
    /// and box went through the stack in narrow stores read back at once by wide loads, a
    /// stall on every node (a third of the radix tree's time, conference, 1 thread).
    fn child(&self, lo: usize, hi: usize, depth: usize, out: &mut Vec<Node>, slot: usize) -> f32 {
        let (node, cost) = self.run(lo, hi, depth, out);
        out[slot] = node;
        cost
    }

    /// Whether a subtree of `k` keys, whose box has area `area` and whose two children cost
    /// `children` together, is one leaf, and its cost either way: a subtree of at most
    /// `max_leaf_size` primitives becomes one when testing them all costs less than its
    /// nodes (and one of at most `whole` always).
    fn merged(&self, k: usize, area: f32, children: f32) -> (bool, f32) {
        let c = self.costs;
        let split_cost = c.traversal * area + children;
        let leaf_cost = c.intersection * k as f32 * area;
        if k <= self.whole || (k <= self.max_leaf && leaf_cost <= split_cost) {
            (true, leaf_cost)
        } else {
            (false, split_cost)
        }
    }
}
