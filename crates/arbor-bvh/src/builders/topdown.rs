//! The driver shared by the top-down builders: recursive partitioning of the primitive order,
//! parallel over subtrees, then compaction into the node array.
//!
//! A split rule decides only where to split a range; the driver guarantees termination and
//! bounded depth: a split that leaves one side empty, a range whose centroids all coincide and
//! anything deeper than [`MEDIAN_DEPTH`] fall back to the object median (which halves the
//! range). The reference tracer looped forever in those cases.
//!
//! Determinism without locks: a subtree over `k` primitives has at most `2k - 1` nodes, so
//! every subtree gets its own slice of a preallocated array (its two children, then the
//! left subtree's slice, then the right's). Parallel tasks write disjoint slices; the result
//! depends only on the input, never on scheduling. A final pass drops the unused slots.

use glam::Vec3;

use crate::bvh::{Node, Nodes};
use crate::{Aabb, BuildInput, Bvh};

/// A primitive as the top-down builders move it around: its box and centroid travel with
/// its index, so every pass over a range reads memory in order instead of jumping through
/// the index into the input arrays.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PrimRef {
    pub bounds: Aabb,
    pub centroid: Vec3,
    pub index: u32,
}

/// Past this depth every split is an object median, so no tree exceeds
/// `MEDIAN_DEPTH + log2(n) < MAX_DEPTH`.
pub(crate) const MEDIAN_DEPTH: usize = 64;

/// Ranges at least this large are built as parallel tasks.
const PARALLEL_THRESHOLD: usize = 2048;

/// What a split rule decides for a range of primitives.
pub(crate) enum Decision {
    Leaf,
    /// The range was reordered; the first `k` primitives go left.
    Split(usize),
}

/// The part of a top-down builder that differs between methods.
pub(crate) trait SplitRule: Sync {
    /// Decide for `prims`, whose boxes' union is `bounds` and whose centroids' union is
    /// `centroid_bounds`. May reorder `prims`.
    fn split(&self, prims: &mut [PrimRef], bounds: &Aabb, centroid_bounds: &Aabb) -> Decision;
}

/// A slot never written: `count == u32::MAX` marks it.
const UNUSED: Node = Node {
    min: [0.0; 3],
    first: 0,
    max: [0.0; 3],
    count: u32::MAX,
};

pub(crate) fn build(input: &BuildInput, rule: &impl SplitRule) -> Bvh {
    let n = input.len();
    if n == 0 {
        return Bvh::default();
    }
    let mut prims: Vec<PrimRef> = (0..n)
        .map(|i| PrimRef {
            bounds: input.boxes[i],
            centroid: input.centroids[i],
            index: i as u32,
        })
        .collect();
    // Slot 0 is the root; slots 1.. hold its descendants, children pairs adjacent.
    let mut slots = vec![UNUSED; 2 * n - 1];
    let (root, rest) = slots.split_first_mut().expect("n > 0");
    build_range(rule, &mut prims, 0, root, 1, rest, 0);
    Bvh {
        nodes: compact(&slots),
        order: prims.iter().map(|p| p.index).collect(),
    }
}

/// Build the subtree over `prims` (which start at `offset` in the order) into `node`, with
/// its descendants in `region`, whose first slot has index `base`.
#[allow(clippy::too_many_arguments)]
fn build_range(
    rule: &impl SplitRule,
    prims: &mut [PrimRef],
    offset: usize,
    node: &mut Node,
    base: usize,
    region: &mut [Node],
    depth: usize,
) {
    let (bounds, cbounds) = range_bounds(prims);
    let n = prims.len();
    let k = if n <= 1 {
        None
    } else if depth >= MEDIAN_DEPTH || cbounds.extent() == glam::Vec3::ZERO {
        Some(median_split(prims, cbounds.longest_axis()))
    } else {
        match rule.split(prims, &bounds, &cbounds) {
            Decision::Leaf => None,
            Decision::Split(k) if k == 0 || k >= n => {
                Some(median_split(prims, cbounds.longest_axis()))
            }
            Decision::Split(k) => Some(k),
        }
    };
    let Some(k) = k else {
        *node = Node::leaf(bounds, offset as u32, n as u32);
        return;
    };
    *node = Node::inner(bounds, base as u32);
    let (children, rest) = region.split_at_mut(2);
    let (left_node, right_node) = children.split_at_mut(1);
    let (left_region, right_region) = rest.split_at_mut(2 * (k - 1));
    let (left, right) = prims.split_at_mut(k);
    let (lbase, rbase) = (base + 2, base + 2 + 2 * (k - 1));
    let mut l = || {
        build_range(
            rule,
            left,
            offset,
            &mut left_node[0],
            lbase,
            left_region,
            depth + 1,
        )
    };
    let mut r = || {
        build_range(
            rule,
            right,
            offset + k,
            &mut right_node[0],
            rbase,
            right_region,
            depth + 1,
        )
    };
    if n >= PARALLEL_THRESHOLD {
        rayon::join(l, r);
    } else {
        l();
        r();
    }
}

/// Drop the unused slots, keeping the order of the used ones (so parents stay before their
/// children and sibling pairs stay adjacent): two sequential passes.
fn compact(slots: &[Node]) -> Nodes {
    let mut rank = Vec::with_capacity(slots.len());
    let mut used = 0u32;
    for s in slots {
        rank.push(used);
        used += u32::from(s.count != u32::MAX);
    }
    slots
        .iter()
        .filter(|s| s.count != u32::MAX)
        .map(|s| {
            let mut n = *s;
            if !n.is_leaf() {
                n.first = rank[n.first as usize];
            }
            n
        })
        .collect()
}

/// The union of the boxes and of the centroids of `prims`.
pub(crate) fn range_bounds(prims: &[PrimRef]) -> (Aabb, Aabb) {
    prims.iter().fold((Aabb::EMPTY, Aabb::EMPTY), |(b, c), p| {
        (b.union(p.bounds), c.union_point(p.centroid))
    })
}

/// Move the primitives satisfying `left` to the front; returns their count.
pub(crate) fn partition(prims: &mut [PrimRef], left: impl Fn(&PrimRef) -> bool) -> usize {
    let mut k = 0;
    for i in 0..prims.len() {
        if left(&prims[i]) {
            prims.swap(i, k);
            k += 1;
        }
    }
    k
}

/// Object median on `axis`: the lower half by centroid (ties by index, so the split is the
/// same on every run) goes left. Returns the left count, `n / 2`.
pub(crate) fn median_split(prims: &mut [PrimRef], axis: usize) -> usize {
    let k = prims.len() / 2;
    prims.select_nth_unstable_by(k, |a, b| by_centroid(a, b, axis));
    k
}

/// Order by centroid on `axis`, ties by index: a total order, the same on every run.
pub(crate) fn by_centroid(a: &PrimRef, b: &PrimRef, axis: usize) -> std::cmp::Ordering {
    a.centroid[axis]
        .total_cmp(&b.centroid[axis])
        .then(a.index.cmp(&b.index))
}

/// The SAH decision shared by the cost-driven builders: split when the split's cost is
/// below the leaf's, or when the range is larger than the largest leaf allowed.
///
/// `split_cost` is `Ct + Ci (A_L N_L + A_R N_R) / A`, the leaf's `Ci N`.
pub(crate) fn sah_prefers_leaf(
    n: usize,
    split_cost: f32,
    costs: crate::SahCosts,
    max_leaf: usize,
) -> bool {
    n <= max_leaf && costs.intersection * n as f32 <= split_cost
}

/// The decision where the SAH has nothing to go on (no surface area, or no plane separates
/// the centroids): a leaf if one is allowed, else the driver's median split.
pub(crate) fn without_sah(n: usize, max_leaf: usize) -> Decision {
    if n <= max_leaf {
        Decision::Leaf
    } else {
        Decision::Split(0)
    }
}
