//! The driver shared by the top-down builders: recursive partitioning of the primitive order,
//! parallel over subtrees, then flattening into the node array.
//!
//! A split rule decides only where to split a range; the driver guarantees termination and
//! bounded depth: a split that leaves one side empty, a range whose centroids all coincide and
//! anything deeper than [`MEDIAN_DEPTH`] fall back to the object median (which halves the
//! range). The reference tracer looped forever in those cases.

use crate::bvh::Node;
use crate::{Aabb, BuildInput, Bvh};

/// Past this depth every split is an object median, so no tree exceeds
/// `MEDIAN_DEPTH + log2(n) < MAX_DEPTH`.
pub(crate) const MEDIAN_DEPTH: usize = 64;

/// Ranges at least this large are built as parallel tasks.
const PARALLEL_THRESHOLD: usize = 4096;

/// What a split rule decides for a range of primitives.
pub(crate) enum Decision {
    Leaf,
    /// The range was reordered; the first `k` primitives go left.
    Split(usize),
}

/// The part of a top-down builder that differs between methods.
pub(crate) trait SplitRule: Sync {
    /// Decide for `prims` (indices into `input`), whose boxes' union is `bounds` and whose
    /// centroids' union is `centroid_bounds`. May reorder `prims`.
    fn split(
        &self,
        input: &BuildInput,
        prims: &mut [u32],
        bounds: &Aabb,
        centroid_bounds: &Aabb,
    ) -> Decision;
}

enum Tmp {
    Leaf {
        bounds: Aabb,
        first: u32,
        count: u32,
    },
    Inner {
        bounds: Aabb,
        children: Box<[Tmp; 2]>,
    },
}

pub(crate) fn build(input: &BuildInput, rule: &impl SplitRule) -> Bvh {
    let n = input.len();
    let mut order: Vec<u32> = (0..n as u32).collect();
    if n == 0 {
        return Bvh::default();
    }
    let root = build_range(input, rule, &mut order, 0, 0);
    let mut nodes = Vec::with_capacity(2 * n);
    nodes.push(Node::leaf(Aabb::EMPTY, 0, 1));
    flatten(&root, 0, &mut nodes);
    Bvh { nodes, order }
}

fn build_range(
    input: &BuildInput,
    rule: &impl SplitRule,
    prims: &mut [u32],
    offset: usize,
    depth: usize,
) -> Tmp {
    let (bounds, cbounds) = range_bounds(input, prims);
    let n = prims.len();
    let k = if n <= 1 {
        None
    } else if depth >= MEDIAN_DEPTH || cbounds.extent() == glam::Vec3::ZERO {
        Some(median_split(input, prims, cbounds.longest_axis()))
    } else {
        match rule.split(input, prims, &bounds, &cbounds) {
            Decision::Leaf => None,
            Decision::Split(k) if k == 0 || k >= n => {
                Some(median_split(input, prims, cbounds.longest_axis()))
            }
            Decision::Split(k) => Some(k),
        }
    };
    let Some(k) = k else {
        return Tmp::Leaf {
            bounds,
            first: offset as u32,
            count: n as u32,
        };
    };
    let (left, right) = prims.split_at_mut(k);
    let (l, r) = if n >= PARALLEL_THRESHOLD {
        rayon::join(
            || build_range(input, rule, left, offset, depth + 1),
            || build_range(input, rule, right, offset + k, depth + 1),
        )
    } else {
        (
            build_range(input, rule, left, offset, depth + 1),
            build_range(input, rule, right, offset + k, depth + 1),
        )
    };
    Tmp::Inner {
        bounds,
        children: Box::new([l, r]),
    }
}

/// The union of the boxes and of the centroids of `prims`.
pub(crate) fn range_bounds(input: &BuildInput, prims: &[u32]) -> (Aabb, Aabb) {
    prims.iter().fold((Aabb::EMPTY, Aabb::EMPTY), |(b, c), &p| {
        (
            b.union(input.boxes[p as usize]),
            c.union_point(input.centroids[p as usize]),
        )
    })
}

/// Object median on `axis`: the lower half by centroid (ties by index, so the split is the
/// same on every run) goes left. Returns the left count, `n / 2`.
pub(crate) fn median_split(input: &BuildInput, prims: &mut [u32], axis: usize) -> usize {
    let k = prims.len() / 2;
    prims.select_nth_unstable_by(k, |&a, &b| {
        let ca = input.centroids[a as usize][axis];
        let cb = input.centroids[b as usize][axis];
        ca.total_cmp(&cb).then(a.cmp(&b))
    });
    k
}

fn flatten(t: &Tmp, index: usize, nodes: &mut Vec<Node>) {
    match t {
        Tmp::Leaf {
            bounds,
            first,
            count,
        } => nodes[index] = Node::leaf(*bounds, *first, *count),
        Tmp::Inner { bounds, children } => {
            let first = nodes.len();
            nodes[index] = Node::inner(*bounds, first as u32);
            nodes.push(nodes[index]);
            nodes.push(nodes[index]);
            flatten(&children[0], first, nodes);
            flatten(&children[1], first + 1, nodes);
        }
    }
}
