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

use glam::{Vec3, Vec3A};
use rayon::prelude::*;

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

/// The chunk of the whole-array passes (input copy, bounds, compaction) a task takes.
const PARALLEL_PASS: usize = 1 << 14;

/// The box of a range's primitives and the box of their centroids: what every split rule
/// starts from. Grown in SIMD registers: the partition grows two of them per primitive.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RangeBounds {
    min: Vec3A,
    max: Vec3A,
    centroid_min: Vec3A,
    centroid_max: Vec3A,
}

impl RangeBounds {
    pub const EMPTY: RangeBounds = RangeBounds {
        min: Vec3A::INFINITY,
        max: Vec3A::NEG_INFINITY,
        centroid_min: Vec3A::INFINITY,
        centroid_max: Vec3A::NEG_INFINITY,
    };

    /// The union of the primitives' boxes.
    pub fn bounds(&self) -> Aabb {
        Aabb::new(self.min.into(), self.max.into())
    }

    /// The union of the primitives' centroids.
    pub fn centroids(&self) -> Aabb {
        Aabb::new(self.centroid_min.into(), self.centroid_max.into())
    }

    pub fn union(self, o: RangeBounds) -> RangeBounds {
        RangeBounds {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
            centroid_min: self.centroid_min.min(o.centroid_min),
            centroid_max: self.centroid_max.max(o.centroid_max),
        }
    }

    #[inline(always)]
    fn grow(&mut self, p: &PrimRef) {
        let c = Vec3A::from(p.centroid);
        self.min = self.min.min(p.bounds.min.into());
        self.max = self.max.max(p.bounds.max.into());
        self.centroid_min = self.centroid_min.min(c);
        self.centroid_max = self.centroid_max.max(c);
    }
}

/// What a split rule decides for a range of primitives.
pub(crate) enum Decision {
    Leaf,
    /// The range was reordered; the first `k` primitives go left.
    Split(usize),
    /// As `Split`, with the bounds of both sides already known (from the partition pass),
    /// so the driver need not read the range again.
    Partitioned(Partitioned),
}

/// A range split in two, with the bounds of each side.
pub(crate) struct Partitioned {
    pub k: usize,
    pub left: RangeBounds,
    pub right: RangeBounds,
}

impl Partitioned {
    /// `prims` split at `k`, the bounds of each side read from them.
    pub fn at(prims: &[PrimRef], k: usize) -> Self {
        Self {
            k,
            left: range_bounds(&prims[..k]),
            right: range_bounds(&prims[k..]),
        }
    }
}

/// Half the surface area of the box `min..max`, for a box known to be non-empty: what the
/// SAH sweeps over bins compare.
#[inline(always)]
pub(crate) fn half_area(min: Vec3A, max: Vec3A) -> f32 {
    let e = max - min;
    e.x * e.y + e.y * e.z + e.z * e.x
}

/// The part of a top-down builder that differs between methods.
pub(crate) trait SplitRule: Sync {
    /// Decide for `prims`, whose boxes' union is `bounds` and whose centroids' union is
    /// `centroid_bounds`. May reorder `prims`.
    fn split(&self, prims: &mut [PrimRef], bounds: &Aabb, centroid_bounds: &Aabb) -> Decision;
}

impl PrimRef {
    /// A placeholder for scratch arrays.
    pub const NONE: PrimRef = PrimRef {
        bounds: Aabb::EMPTY,
        centroid: Vec3::ZERO,
        index: u32::MAX,
    };
}

/// A slot never written: `count == u32::MAX` marks it.
pub(crate) const UNUSED: Node = Node {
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
    // The passes over the whole input run in parallel too: at two threads, done one after
    // another they had been a sixth of conference's build.
    let mut prims: Vec<PrimRef> = (0..n)
        .into_par_iter()
        .with_min_len(PARALLEL_PASS)
        .map(|i| PrimRef {
            bounds: input.boxes[i],
            centroid: input.centroids[i],
            index: i as u32,
        })
        .collect();
    let bounds = prims
        .par_chunks(PARALLEL_PASS)
        .map(range_bounds)
        .reduce(|| RangeBounds::EMPTY, RangeBounds::union);
    // Slot 0 is the root; slots 1.. hold its descendants, children pairs adjacent.
    let mut slots = unused_slots(2 * n - 1);
    let (root, rest) = slots.split_first_mut().expect("n > 0");
    build_range(rule, &mut prims, bounds, 0, root, 1, rest, 0);
    Bvh {
        nodes: compact(&slots),
        order: prims
            .par_iter()
            .with_min_len(PARALLEL_PASS)
            .map(|p| p.index)
            .collect(),
    }
}

/// Build the subtree over `prims` (which start at `offset` in the order) into `node`, with
/// its descendants in `region`, whose first slot has index `base`.
#[allow(clippy::too_many_arguments)]
fn build_range(
    rule: &impl SplitRule,
    prims: &mut [PrimRef],
    range: RangeBounds,
    offset: usize,
    node: &mut Node,
    base: usize,
    region: &mut [Node],
    depth: usize,
) {
    let (bounds, cbounds) = (range.bounds(), range.centroids());
    let n = prims.len();
    let median = |prims: &mut [PrimRef]| {
        let k = median_split(prims, cbounds.longest_axis());
        Partitioned::at(prims, k)
    };
    let split = if n <= 1 {
        None
    } else if depth >= MEDIAN_DEPTH || cbounds.extent() == glam::Vec3::ZERO {
        Some(median(prims))
    } else {
        match rule.split(prims, &bounds, &cbounds) {
            Decision::Leaf => None,
            Decision::Split(k) | Decision::Partitioned(Partitioned { k, .. })
                if k == 0 || k >= n =>
            {
                Some(median(prims))
            }
            Decision::Split(k) => Some(Partitioned::at(prims, k)),
            Decision::Partitioned(p) => Some(p),
        }
    };
    let Some(Partitioned {
        k,
        left: left_range,
        right: right_range,
    }) = split
    else {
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
            left_range,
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
            right_range,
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

/// `len` slots marked unused, written in parallel.
pub(crate) fn unused_slots(len: usize) -> Vec<Node> {
    let mut slots = Vec::with_capacity(len);
    slots.par_extend(rayon::iter::repeat_n(UNUSED, len).with_min_len(PARALLEL_PASS));
    slots
}

/// Drop the unused slots, keeping the order of the used ones (so parents stay before their
/// children and sibling pairs stay adjacent): a count per chunk, then each chunk's ranks and
/// nodes in parallel.
pub(crate) fn compact(slots: &[Node]) -> Nodes {
    let used = |s: &Node| s.count != u32::MAX;
    let counts: Vec<usize> = slots
        .par_chunks(PARALLEL_PASS)
        .map(|c| c.iter().filter(|s| used(s)).count())
        .collect();
    let mut rank = vec![0u32; slots.len()];
    let mut first_rank = 0;
    let starts: Vec<usize> = counts
        .iter()
        .map(|c| {
            first_rank += c;
            first_rank - c
        })
        .collect();
    rank.par_chunks_mut(PARALLEL_PASS)
        .zip(slots.par_chunks(PARALLEL_PASS))
        .zip(&starts)
        .for_each(|((ranks, chunk), &start)| {
            let mut r = start as u32;
            for (rank, s) in ranks.iter_mut().zip(chunk) {
                *rank = r;
                r += u32::from(used(s));
            }
        });
    let mut nodes = Nodes::filled(first_rank, UNUSED);
    let mut rest: &mut [Node] = &mut nodes;
    let mut outs = Vec::with_capacity(counts.len());
    for &c in &counts {
        let (out, tail) = rest.split_at_mut(c);
        outs.push(out);
        rest = tail;
    }
    outs.into_par_iter()
        .zip(slots.par_chunks(PARALLEL_PASS))
        .for_each(|(out, chunk)| {
            for (o, s) in out.iter_mut().zip(chunk.iter().filter(|s| used(s))) {
                *o = *s;
                if !o.is_leaf() {
                    o.first = rank[o.first as usize];
                }
            }
        });
    nodes
}

/// The union of the boxes and of the centroids of `prims`.
pub(crate) fn range_bounds(prims: &[PrimRef]) -> RangeBounds {
    let mut r = RangeBounds::EMPTY;
    for p in prims {
        r.grow(p);
    }
    r
}

/// Move the primitives satisfying `left` to the front, and take the bounds of both sides on
/// the way, so the children's passes need not read the range again (as Embree's builders
/// do). Hoare's scheme from both ends: each misplaced pair costs one swap.
pub(crate) fn partition(prims: &mut [PrimRef], left: impl Fn(&PrimRef) -> bool) -> Partitioned {
    let (mut l, mut r) = (RangeBounds::EMPTY, RangeBounds::EMPTY);
    let (mut i, mut j) = (0, prims.len());
    loop {
        while i < j && left(&prims[i]) {
            l.grow(&prims[i]);
            i += 1;
        }
        while i < j && !left(&prims[j - 1]) {
            r.grow(&prims[j - 1]);
            j -= 1;
        }
        if i >= j {
            break;
        }
        // Grown from the copies in registers, not read back from the slots just written
        // (a load that overlaps a wider store in flight stalls: a fifth of the partition).
        let (goes_right, goes_left) = (prims[i], prims[j - 1]);
        prims[i] = goes_left;
        prims[j - 1] = goes_right;
        l.grow(&goes_left);
        r.grow(&goes_right);
        i += 1;
        j -= 1;
    }
    Partitioned {
        k: i,
        left: l,
        right: r,
    }
}

/// Object median on `axis`: the lower half by centroid (ties by index, so the split is the
/// same on every run) goes left. Returns the left count, `n / 2`.
pub(crate) fn median_split(prims: &mut [PrimRef], axis: usize) -> usize {
    let k = prims.len() / 2;
    prims.select_nth_unstable_by(k, |a, b| by_centroid(a, b, axis));
    k
}

/// Order by centroid on `axis`, ties by index: a total order, the same on every run.
fn by_centroid(a: &PrimRef, b: &PrimRef, axis: usize) -> std::cmp::Ordering {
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
