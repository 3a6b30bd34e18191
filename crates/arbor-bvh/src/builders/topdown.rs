//! The driver shared by the top-down builders: recursive partitioning of the primitive order,
//! parallel over subtrees, then put together into the node array.
//!
//! A split rule decides only where to split a range; the driver guarantees termination and
//! bounded depth: a split that leaves one side empty, a range whose centroids all coincide and
//! anything deeper than [`MEDIAN_DEPTH`] fall back to the object median (which halves the
//! range). The reference tracer looped forever in those cases.
//!
//! Determinism without locks: each subtree below the parallel ranges is built by one task
//! into a vector of its own (its two children, then the left subtree's nodes, then the
//! right's), and [`super::assemble`] puts them together in that order; the result depends
//! only on the input, never on scheduling.

use glam::{Vec3, Vec3A};
use rayon::prelude::*;

use super::assemble::{assemble, Below};
use crate::bvh::Node;
use crate::{Aabb, BuildInput, Bvh};

/// A primitive as the top-down builders move it around: its box and centroid travel with
/// its index, so every pass over a range reads memory in order instead of jumping through
/// the index into the input arrays.
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub(crate) struct PrimRef {
    pub bounds: Aabb,
    pub centroid: Vec3,
    pub index: u32,
}

/// Where [`PrimRef::lanes`] loads its three vectors, 16 bytes each, inside the reference.
const MIN_AT: usize = std::mem::offset_of!(PrimRef, bounds) + std::mem::offset_of!(Aabb, min);
const MAX_AT: usize = std::mem::offset_of!(PrimRef, bounds) + std::mem::offset_of!(Aabb, max);
const CENTROID_AT: usize = std::mem::offset_of!(PrimRef, centroid);
const _: () = assert!(
    MIN_AT + 16 <= std::mem::size_of::<PrimRef>()
        && MAX_AT + 16 <= std::mem::size_of::<PrimRef>()
        && CENTROID_AT + 16 <= std::mem::size_of::<PrimRef>()
);

impl PrimRef {
    /// The box's corners and the centroid in SIMD registers, as the binning and the
    /// partition read them for every primitive at every level. Each is one unaligned
    /// 16-byte load of the reference (the fourth lane holds the next field: unspecified for
    /// the corners, whose fourth lanes nothing reads, and cleared for the centroid, which
    /// goes into arithmetic), where building a vector from three floats took four
    /// instructions (a quarter of the binning loop's).
    #[inline(always)]
    pub fn lanes(&self) -> (Vec3A, Vec3A, Vec3A) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_and_ps, _mm_castsi128_ps, _mm_loadu_ps, _mm_set_epi32};
            let at = (self as *const PrimRef).cast::<u8>();
            // SAFETY: SSE2 is part of x86-64; each load reads 16 bytes inside `*self`
            // (asserted above), all of them plain `f32`/`u32` fields, so initialised.
            unsafe {
                let xyz = _mm_castsi128_ps(_mm_set_epi32(0, -1, -1, -1));
                (
                    _mm_loadu_ps(at.add(MIN_AT).cast()).into(),
                    _mm_loadu_ps(at.add(MAX_AT).cast()).into(),
                    _mm_and_ps(_mm_loadu_ps(at.add(CENTROID_AT).cast()), xyz).into(),
                )
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            (
                self.bounds.min.into(),
                self.bounds.max.into(),
                self.centroid.into(),
            )
        }
    }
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
        let (min, max, c) = p.lanes();
        self.min = self.min.min(min);
        self.max = self.max.max(max);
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

/// A child's place before it is built (always overwritten; `count == u32::MAX` marks it).
pub(crate) const UNUSED: Node = Node {
    min: [0.0; 3],
    first: 0,
    max: [0.0; 3],
    count: u32::MAX,
};

pub(crate) fn build(input: &BuildInput, rule: &(impl SplitRule + ?Sized)) -> Bvh {
    // Checked already.
    let (prims, bounds, _) = references(input.len(), |i| (input.boxes[i], input.centroids[i]));
    build_from(prims, bounds, rule)
}

/// The references of primitives `0..n` (`of(i)` gives one's box and centroid) and their
/// bounds; and whether every box is finite and not empty and every centroid finite, as
/// [`BuildInput::new`] checks. One pass over the primitives and one over the references,
/// each in parallel: at two threads, done one after another they had been a sixth of
/// conference's build.
pub(crate) fn references(
    n: usize,
    of: impl Fn(usize) -> (Aabb, Vec3) + Sync,
) -> (Vec<PrimRef>, RangeBounds, bool) {
    let prims: Vec<PrimRef> = (0..n)
        .into_par_iter()
        .with_min_len(PARALLEL_PASS)
        .map(|i| {
            let (bounds, centroid) = of(i);
            PrimRef {
                bounds,
                centroid,
                index: i as u32,
            }
        })
        .collect();
    let valid =
        |p: &PrimRef| p.bounds.is_finite() && p.centroid.is_finite() && !p.bounds.is_empty();
    let (bounds, all_valid) = prims
        .par_chunks(PARALLEL_PASS)
        .map(|chunk| {
            let (mut r, mut ok) = (RangeBounds::EMPTY, true);
            for p in chunk {
                r.grow(p);
                ok &= valid(p);
            }
            (r, ok)
        })
        .reduce(
            || (RangeBounds::EMPTY, true),
            |(a, x), (b, y)| (a.union(b), x && y),
        );
    (prims, bounds, all_valid)
}

/// The tree over checked references `prims`, whose bounds are `bounds`.
pub(crate) fn build_from(
    mut prims: Vec<PrimRef>,
    bounds: RangeBounds,
    rule: &(impl SplitRule + ?Sized),
) -> Bvh {
    if prims.is_empty() {
        return Bvh::default();
    }
    let (root, below) = tree(rule, &mut prims, bounds, 0, 0);
    Bvh {
        nodes: assemble(root, &below),
        order: prims
            .par_iter()
            .with_min_len(PARALLEL_PASS)
            .map(|p| p.index)
            .collect(),
    }
}

/// How the range `prims` (whose bounds are `range`) splits, or `None` for a leaf: by the
/// rule, or by the object median where the rule cannot split it (past [`MEDIAN_DEPTH`], all
/// centroids in one point, or a split with an empty side).
fn decide(
    rule: &(impl SplitRule + ?Sized),
    prims: &mut [PrimRef],
    range: &RangeBounds,
    depth: usize,
) -> Option<Partitioned> {
    let (bounds, cbounds) = (range.bounds(), range.centroids());
    let n = prims.len();
    let median = |prims: &mut [PrimRef]| {
        let k = median_split(prims, cbounds.longest_axis());
        Partitioned::at(prims, k)
    };
    if n <= 1 {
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
    }
}

/// The subtree over `prims` (which start at `offset` in the order): its root (an inner
/// root's children numbered from the start of its descendants) and descendants
/// ([`super::assemble`]). Ranges of at least [`PARALLEL_THRESHOLD`] build their two sides
/// as parallel tasks, smaller ones as one ([`run`]).
fn tree(
    rule: &(impl SplitRule + ?Sized),
    prims: &mut [PrimRef],
    range: RangeBounds,
    offset: usize,
    depth: usize,
) -> (Node, Below) {
    let n = prims.len();
    if n < PARALLEL_THRESHOLD {
        // A subtree of `n` primitives has at most `2 (n - 1)` descendants.
        let mut below = Vec::with_capacity(2 * n.saturating_sub(1));
        let root = run(rule, prims, range, offset, depth, &mut below);
        return (root, Below::Run(below));
    }
    let Some(Partitioned { k, left, right }) = decide(rule, prims, &range, depth) else {
        return (
            Node::leaf(range.bounds(), offset as u32, n as u32),
            Below::NONE,
        );
    };
    let (lp, rp) = prims.split_at_mut(k);
    let ((l, left), (r, right)) = rayon::join(
        || tree(rule, lp, left, offset, depth + 1),
        || tree(rule, rp, right, offset + k, depth + 1),
    );
    (
        Node::inner(range.bounds(), 0),
        Below::split([l, r], left, right),
    )
}

/// The subtree over `prims` by one task, its descendants appended to `out`: its two
/// children, then the left one's descendants, then the right one's. Returns its root (an
/// inner root's children numbered as their place in `out`).
fn run(
    rule: &(impl SplitRule + ?Sized),
    prims: &mut [PrimRef],
    range: RangeBounds,
    offset: usize,
    depth: usize,
    out: &mut Vec<Node>,
) -> Node {
    let Some(Partitioned { k, left, right }) = decide(rule, prims, &range, depth) else {
        return Node::leaf(range.bounds(), offset as u32, prims.len() as u32);
    };
    let at = out.len();
    out.extend([UNUSED; 2]);
    let (lp, rp) = prims.split_at_mut(k);
    out[at] = run(rule, lp, left, offset, depth + 1, out);
    out[at + 1] = run(rule, rp, right, offset + k, depth + 1, out);
    Node::inner(range.bounds(), at as u32)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SplitMix64;

    #[test]
    fn a_references_lanes_hold_its_corners_and_centroid() {
        let mut rng = SplitMix64::new(3);
        let mut f = || f32::from_bits(rng.next_u64() as u32);
        for index in 0..10_000u32 {
            let p = PrimRef {
                bounds: Aabb {
                    min: Vec3::new(f(), f(), f()),
                    max: Vec3::new(f(), f(), f()),
                },
                centroid: Vec3::new(f(), f(), f()),
                index: index.wrapping_mul(2_654_435_761),
            };
            let (min, max, c) = p.lanes();
            let bits = |v: Vec3| v.to_array().map(f32::to_bits);
            assert_eq!(bits(min.into()), bits(p.bounds.min));
            assert_eq!(bits(max.into()), bits(p.bounds.max));
            assert_eq!(bits(c.into()), bits(p.centroid));
            // The centroid's fourth lane goes into arithmetic: it must be 0, not the index.
            #[cfg(target_arch = "x86_64")]
            {
                let lanes = glam::Vec4::from(std::arch::x86_64::__m128::from(c)).to_array();
                assert_eq!(lanes[3].to_bits(), 0, "index {}", p.index);
            }
        }
    }
}
