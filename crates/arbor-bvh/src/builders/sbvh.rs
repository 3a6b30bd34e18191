//! Spatial splits (Stich, Friedrich and Dietrich 2009, "Spatial Splits in Bounding Volume
//! Hierarchies"): at each node the best object split (binned SAH over the references'
//! centroids, as `sah`) competes with the best spatial split, a plane that cuts the
//! references crossing it in two, each part bounded by the box of the primitive's piece on
//! its side ([`crate::Primitives::split_bounds`]: triangles are clipped against the plane),
//! or keeps one whole on a side where the SAH prefers that (the paper's reference
//! unsplitting).
//! Long thin triangles whose boxes overlap, which no partition of whole triangles can
//! separate, are so divided between the children.
//!
//! A primitive may then sit in several leaves (each of its references in one). The number of
//! extra references is bounded: a subtree may add at most its share of the budget (a
//! fraction of the primitives, 30 % by default), handed down in proportion to the children's
//! sizes, so the tree depends only on the input, never on scheduling. Spatial splits are
//! tried only where the object split's children overlap by more than a small fraction of the
//! root's area (the paper's alpha), which keeps the build fast where they cannot help.

use glam::Vec3A;

use super::sah::BinnedSah;
use super::topdown::{
    half_area, median_split, partition, range_bounds, sah_prefers_leaf, Partitioned, PrimRef,
    RangeBounds, MEDIAN_DEPTH, UNUSED,
};
use crate::bvh::Node;
use crate::{Aabb, BuildInput, BuildOptions, Bvh};

/// How a primitive's part within a box splits at a plane: `split(prim, axis, pos, within)`
/// gives the boxes of the pieces on either side, or `None` for a primitive kept whole.
pub(crate) type SplitFn<'a> = dyn Fn(u32, usize, f32, &Aabb) -> Option<(Aabb, Aabb)> + Sync + 'a;

/// Bins per axis of the spatial split search.
const SPATIAL_BINS: usize = 32;

/// Spatial splits are searched only where the best object split's two boxes overlap by more
/// than this fraction of the root's surface area: Stich et al.'s alpha, whose value they
/// found to keep nearly all of the gain.
const MIN_OVERLAP: f32 = 1e-5;

/// Nodes with at least this many references build their children as parallel tasks.
const PARALLEL_THRESHOLD: usize = 4096;

/// A subtree as it is built: its nodes are numbered when the whole tree is done.
enum Sub {
    Leaf {
        bounds: Aabb,
        prims: Vec<u32>,
    },
    Inner {
        bounds: Aabb,
        children: Box<[Sub; 2]>,
    },
}

/// The parts of the build every node reads.
struct Context<'a> {
    options: &'a BuildOptions,
    object: BinnedSah<'a>,
    split: &'a SplitFn<'a>,
    /// The root's surface area, which the overlap test compares against.
    root_area: f32,
}

/// Build a tree with spatial splits, adding at most `duplication` percent more references
/// than primitives.
pub(crate) fn build(
    input: &BuildInput,
    options: &BuildOptions,
    bins: usize,
    duplication: u32,
    split: &SplitFn,
) -> Bvh {
    let n = input.len();
    if n == 0 {
        return Bvh::default();
    }
    let refs: Vec<PrimRef> = (0..n)
        .map(|i| PrimRef {
            bounds: input.boxes[i],
            centroid: input.centroids[i],
            index: i as u32,
        })
        .collect();
    let range = range_bounds(&refs);
    let ctx = Context {
        options,
        object: BinnedSah {
            options,
            bins,
            whole: 1,
        },
        split,
        root_area: range.bounds().area(),
    };
    let budget = n * duplication as usize / 100;
    let root = ctx.node(refs, range, budget, 0);
    let mut nodes = vec![UNUSED];
    let mut order = Vec::with_capacity(n + budget);
    flatten(root, 0, &mut nodes, &mut order);
    Bvh {
        nodes: nodes.into(),
        order,
    }
}

/// Number the nodes depth first, each pair of children side by side after its parent, and
/// lay the leaves' references out in the same order (so every subtree's slots are
/// contiguous, as the wide collapse expects).
fn flatten(sub: Sub, at: usize, nodes: &mut Vec<Node>, order: &mut Vec<u32>) {
    match sub {
        Sub::Leaf { bounds, prims } => {
            nodes[at] = Node::leaf(bounds, order.len() as u32, prims.len() as u32);
            order.extend(prims);
        }
        Sub::Inner { bounds, children } => {
            let first = nodes.len();
            nodes[at] = Node::inner(bounds, first as u32);
            nodes.extend([UNUSED; 2]);
            let [left, right] = *children;
            flatten(left, first, nodes, order);
            flatten(right, first + 1, nodes, order);
        }
    }
}

/// The best spatial split of a node: its score (`A_L N_L + A_R N_R`, half areas), the axis
/// and the bin boundary, of the node's box cut into [`SPATIAL_BINS`] equal slabs.
#[derive(Clone, Copy)]
struct SpatialSplit {
    score: f32,
    axis: usize,
    plane: usize,
}

/// The slabs of one axis of a node's box: the same bin and plane arithmetic for the search
/// and for the partition, so both agree.
#[derive(Clone, Copy)]
struct Slabs {
    lo: f32,
    extent: f32,
}

impl Slabs {
    /// The bin of a coordinate.
    fn bin(&self, x: f32) -> usize {
        let f = ((x - self.lo) / self.extent * SPATIAL_BINS as f32).max(0.0);
        (f as usize).min(SPATIAL_BINS - 1)
    }

    /// The plane between bins `i - 1` and `i`.
    fn plane(&self, i: usize) -> f32 {
        self.lo + self.extent * (i as f32 / SPATIAL_BINS as f32)
    }
}

/// A spatial bin: the box of the pieces in its slab, and the references entering and
/// leaving the node's box there.
#[derive(Clone, Copy)]
struct SpatialBin {
    min: Vec3A,
    max: Vec3A,
    entries: u32,
    exits: u32,
}

impl SpatialBin {
    const EMPTY: SpatialBin = SpatialBin {
        min: Vec3A::INFINITY,
        max: Vec3A::NEG_INFINITY,
        entries: 0,
        exits: 0,
    };

    fn grow(&mut self, b: &Aabb) {
        self.min = self.min.min(b.min.into());
        self.max = self.max.max(b.max.into());
    }

    fn half_area(&self) -> f32 {
        half_area(self.min, self.max)
    }
}

impl Context<'_> {
    fn leaf(refs: &[PrimRef], range: &RangeBounds) -> Sub {
        Sub::Leaf {
            bounds: range.bounds(),
            prims: refs.iter().map(|r| r.index).collect(),
        }
    }

    fn node(&self, mut refs: Vec<PrimRef>, range: RangeBounds, budget: usize, depth: usize) -> Sub {
        let n = refs.len();
        let (bounds, cb) = (range.bounds(), range.centroids());
        let o = self.options;
        if n <= 1 {
            return Self::leaf(&refs, &range);
        }
        let area = bounds.area();
        if depth >= MEDIAN_DEPTH || cb.extent() == glam::Vec3::ZERO || area <= 0.0 {
            if n <= o.max_leaf_size && area <= 0.0 {
                return Self::leaf(&refs, &range);
            }
            return self.median(refs, &cb, budget, depth);
        }
        let object = self.object.best_object_split(&refs, &cb);
        let overlap = object.map_or(0.0, |s| s.left.intersection(&s.right).area());
        let spatial = if budget > 0 && overlap > MIN_OVERLAP * self.root_area {
            self.best_spatial(&refs, &bounds)
        } else {
            None
        };
        let object_score = object.map_or(f32::INFINITY, |s| s.score);
        let best = spatial.map_or(object_score, |s| s.score.min(object_score));
        if !best.is_finite() {
            if n <= o.max_leaf_size {
                return Self::leaf(&refs, &range);
            }
            return self.median(refs, &cb, budget, depth);
        }
        let c = o.costs;
        let cost = c.traversal + c.intersection * best / (0.5 * area);
        if sah_prefers_leaf(n, cost, c, o.max_leaf_size) {
            return Self::leaf(&refs, &range);
        }
        if let Some(s) = spatial.filter(|s| s.score < object_score) {
            if let Some((left, right)) = self.split_spatially(&refs, &bounds, s) {
                let added = left.len() + right.len() - n;
                if added <= budget && left.len() < n && right.len() < n {
                    let (lr, rr) = (range_bounds(&left), range_bounds(&right));
                    return self.pair(left, lr, right, rr, budget - added, depth);
                }
            }
        }
        let Some(s) = object else {
            return self.median(refs, &cb, budget, depth);
        };
        let p = partition(&mut refs, |r| s.goes_left(r));
        if p.k == 0 || p.k >= n {
            return self.median(refs, &cb, budget, depth);
        }
        self.children(refs, p, budget, depth)
    }

    /// The object median on the longest axis of the centroids: the fallback that always
    /// halves the references.
    fn median(&self, mut refs: Vec<PrimRef>, cb: &Aabb, budget: usize, depth: usize) -> Sub {
        let k = median_split(&mut refs, cb.longest_axis());
        let p = Partitioned::at(&refs, k);
        self.children(refs, p, budget, depth)
    }

    /// The children of a node whose references were partitioned as `p` says.
    fn children(&self, mut refs: Vec<PrimRef>, p: Partitioned, budget: usize, depth: usize) -> Sub {
        let right = refs.split_off(p.k);
        self.pair(refs, p.left, right, p.right, budget, depth)
    }

    /// Build both children, sharing the budget in proportion to their sizes.
    fn pair(
        &self,
        left: Vec<PrimRef>,
        lr: RangeBounds,
        right: Vec<PrimRef>,
        rr: RangeBounds,
        budget: usize,
        depth: usize,
    ) -> Sub {
        let total = left.len() + right.len();
        let left_budget = budget * left.len() / total;
        let right_budget = budget - left_budget;
        let bounds = lr.bounds().union(rr.bounds());
        let build_left = || self.node(left, lr, left_budget, depth + 1);
        let build_right = || self.node(right, rr, right_budget, depth + 1);
        let (l, r) = if total >= PARALLEL_THRESHOLD {
            rayon::join(build_left, build_right)
        } else {
            (build_left(), build_right())
        };
        Sub::Inner {
            bounds,
            children: Box::new([l, r]),
        }
    }

    /// The slabs of `axis` of the node's box, or `None` for a flat axis.
    fn slabs(bounds: &Aabb, axis: usize) -> Option<Slabs> {
        let extent = bounds.max[axis] - bounds.min[axis];
        (extent > 0.0).then_some(Slabs {
            lo: bounds.min[axis],
            extent,
        })
    }

    /// The best plane between spatial bins over the three axes (Stich et al., section 4.2):
    /// each reference's pieces grow the bins it spans; it enters at its first and leaves at
    /// its last. A reference that is not split sits whole in the bin of its centroid.
    fn best_spatial(&self, refs: &[PrimRef], bounds: &Aabb) -> Option<SpatialSplit> {
        let mut best: Option<SpatialSplit> = None;
        for axis in 0..3 {
            let Some(slabs) = Self::slabs(bounds, axis) else {
                continue;
            };
            let mut bins = [SpatialBin::EMPTY; SPATIAL_BINS];
            for r in refs {
                let (first, last) = (slabs.bin(r.bounds.min[axis]), slabs.bin(r.bounds.max[axis]));
                if first >= last {
                    let b = &mut bins[first];
                    b.grow(&r.bounds);
                    b.entries += 1;
                    b.exits += 1;
                    continue;
                }
                let mut rest = r.bounds;
                let mut whole = false;
                for (b, bin) in bins.iter_mut().enumerate().take(last).skip(first) {
                    match (self.split)(r.index, axis, slabs.plane(b + 1), &rest) {
                        Some((piece, beyond)) => {
                            bin.grow(&piece);
                            rest = beyond;
                        }
                        None => {
                            whole = true;
                            break;
                        }
                    }
                }
                if whole {
                    let b = &mut bins[slabs.bin(r.centroid[axis])];
                    b.grow(&r.bounds);
                    b.entries += 1;
                    b.exits += 1;
                } else {
                    bins[last].grow(&rest);
                    bins[first].entries += 1;
                    bins[last].exits += 1;
                }
            }
            let mut right = [SpatialBin::EMPTY; SPATIAL_BINS];
            let mut acc = SpatialBin::EMPTY;
            for i in (1..SPATIAL_BINS).rev() {
                acc.min = acc.min.min(bins[i].min);
                acc.max = acc.max.max(bins[i].max);
                acc.exits += bins[i].exits;
                right[i] = acc;
            }
            let mut left = SpatialBin::EMPTY;
            for i in 1..SPATIAL_BINS {
                left.min = left.min.min(bins[i - 1].min);
                left.max = left.max.max(bins[i - 1].max);
                left.entries += bins[i - 1].entries;
                let r = &right[i];
                if left.entries == 0 || r.exits == 0 {
                    continue;
                }
                let score = left.half_area() * left.entries as f32 + r.half_area() * r.exits as f32;
                if score < best.map_or(f32::INFINITY, |b| b.score) {
                    best = Some(SpatialSplit {
                        score,
                        axis,
                        plane: i,
                    });
                }
            }
        }
        best
    }

    /// The references of each side of a spatial split: those wholly on one side go there;
    /// those crossing the plane are cut, each piece going to its side (a piece the
    /// primitive does not reach is dropped), unless the SAH prefers the whole reference on
    /// one side. A reference that is not split goes by its centroid. `None` if the split
    /// sends nothing to one side.
    ///
    /// Reference unsplitting (Stich et al., section 4.3): with the boxes and counts of the
    /// two sides as the cut leaves them (`A_L, N_L`, `A_R, N_R`), a crossing reference stays
    /// whole on the left where `area(A_L + box) N_L + A_R (N_R - 1)` is below the cut's
    /// `A_L N_L + A_R N_R`, likewise on the right, and is cut otherwise. A reference that
    /// barely reaches over the plane so costs no duplicate: on long thin triangles, whose
    /// cuts would otherwise spend the budget high in the tree, the budget goes further.
    fn split_spatially(
        &self,
        refs: &[PrimRef],
        bounds: &Aabb,
        s: SpatialSplit,
    ) -> Option<(Vec<PrimRef>, Vec<PrimRef>)> {
        let axis = s.axis;
        let slabs = Self::slabs(bounds, axis)?;
        let pos = slabs.plane(s.plane);
        let (mut left, mut right) = (Vec::new(), Vec::new());
        // The crossing references that were cut: the reference and its two pieces.
        let mut cut = Vec::new();
        for r in refs {
            let (first, last) = (slabs.bin(r.bounds.min[axis]), slabs.bin(r.bounds.max[axis]));
            if last < s.plane {
                left.push(*r);
            } else if first >= s.plane {
                right.push(*r);
            } else {
                match (self.split)(r.index, axis, pos, &r.bounds) {
                    // Rounding cannot empty both sides of a primitive that is there, but
                    // if it did, the reference would stay whole rather than be lost.
                    Some((l, rr)) if l.is_empty() && rr.is_empty() => left.push(*r),
                    Some((l, rr)) => cut.push((*r, l, rr)),
                    None if slabs.bin(r.centroid[axis]) < s.plane => left.push(*r),
                    None => right.push(*r),
                }
            }
        }
        // The two sides as the cut leaves them: their whole references, then the pieces.
        let whole = |refs: &[PrimRef]| {
            let b = refs.iter().fold(Aabb::EMPTY, |b, r| b.union(r.bounds));
            (b, refs.len() as f32)
        };
        let ((mut left_box, mut n_left), (mut right_box, mut n_right)) =
            (whole(&left), whole(&right));
        for &(_, l, rr) in &cut {
            for (piece, b, n) in [
                (l, &mut left_box, &mut n_left),
                (rr, &mut right_box, &mut n_right),
            ] {
                if !piece.is_empty() {
                    *b = b.union(piece);
                    *n += 1.0;
                }
            }
        }
        let (a_left, a_right) = (left_box.area(), right_box.area());
        let split_cost = a_left * n_left + a_right * n_right;
        for (r, l, rr) in cut {
            // A piece the primitive does not reach leaves nothing to unsplit.
            if !l.is_empty() && !rr.is_empty() {
                let whole_left =
                    left_box.union(r.bounds).area() * n_left + a_right * (n_right - 1.0);
                let whole_right =
                    a_left * (n_left - 1.0) + right_box.union(r.bounds).area() * n_right;
                if whole_left < split_cost && whole_left <= whole_right {
                    left.push(r);
                    continue;
                }
                if whole_right < split_cost {
                    right.push(r);
                    continue;
                }
            }
            for (piece, side) in [(l, &mut left), (rr, &mut right)] {
                if !piece.is_empty() {
                    side.push(PrimRef {
                        bounds: piece,
                        centroid: piece.center(),
                        index: r.index,
                    });
                }
            }
        }
        (!left.is_empty() && !right.is_empty()).then_some((left, right))
    }
}
