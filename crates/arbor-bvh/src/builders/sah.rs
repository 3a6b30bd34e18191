//! Binned SAH (Wald 2007, "On fast Construction of SAH-based Bounding Volume Hierarchies"):
//! centroids are sorted into equal-width bins along each axis, and the split planes between
//! bins are scored by the surface area heuristic; the best plane of the three axes wins, and
//! a leaf is made when no split is cheaper than testing every primitive.
//!
//! Small ranges are binned too, with fewer bins: `8 + n / 8` for `n` primitives (up to the
//! limit, and no more than `n`). Sweeping ranges of 32 or fewer exactly, as this builder
//! once did, took a fifth of its time for SAH costs within 0.6 % either way on the shared
//! scenes (better on dabrovic-sponza, worse on conference).

use glam::{Vec3, Vec3A};
use rayon::prelude::*;

use super::topdown::{
    half_area, partition, sah_prefers_leaf, without_sah, Decision, PrimRef, SplitRule,
};
use crate::{Aabb, BuildOptions};

/// Ranges at least this large are binned in parallel.
const PARALLEL_BINNING: usize = 1 << 15;

/// The most bins a build may use (the bins live on the stack).
pub const MAX_BINS: usize = 64;

pub(crate) struct BinnedSah<'a> {
    pub options: &'a BuildOptions,
    /// Bins per axis.
    pub bins: usize,
    /// Ranges of at most this many primitives are leaves, without a search for a split
    /// ([`super::Target::whole`]; at most the largest leaf).
    pub whole: usize,
}

/// A bin's box in SIMD registers: a union is two instructions.
#[derive(Clone, Copy)]
struct Bin {
    min: Vec3A,
    max: Vec3A,
}

const EMPTY_BIN: Bin = Bin {
    min: Vec3A::INFINITY,
    max: Vec3A::NEG_INFINITY,
};

impl Bin {
    #[inline(always)]
    fn grow(&mut self, min: Vec3A, max: Vec3A) {
        self.min = self.min.min(min);
        self.max = self.max.max(max);
    }
}

/// Which bin a centroid falls in on each axis: the same expression for binning and for the
/// final partition, so both agree exactly. All three axes at once in SIMD registers.
#[derive(Clone, Copy)]
struct Binner {
    min: Vec3A,
    scale: Vec3A,
    last: Vec3A,
}

impl Binner {
    #[inline(always)]
    fn bins(&self, c: Vec3) -> [usize; 3] {
        // Clamped as floats (`max` makes a NaN 0), the conversion needs none of the
        // saturating `as`'s fix-ups, which had been an eighth of the build's instructions.
        let f = ((Vec3A::from(c) - self.min) * self.scale)
            .min(self.last)
            .max(Vec3A::ZERO);
        truncate(f)
    }
}

/// The integer parts of three floats in `[0, last]`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) fn truncate(f: Vec3A) -> [usize; 3] {
    use std::arch::x86_64::{_mm_cvttps_epi32, _mm_storeu_si128};
    let mut out = [0i32; 4];
    // SAFETY: SSE2 is part of x86-64, so the instruction is always there; `out` is 16
    // writable bytes.
    unsafe { _mm_storeu_si128(out.as_mut_ptr().cast(), _mm_cvttps_epi32(f.into())) };
    [out[0] as usize, out[1] as usize, out[2] as usize]
}

#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
pub(crate) fn truncate(f: Vec3A) -> [usize; 3] {
    [f.x as usize, f.y as usize, f.z as usize]
}

impl SplitRule for BinnedSah<'_> {
    fn split(&self, prims: &mut [PrimRef], bounds: &Aabb, cb: &Aabb) -> Decision {
        let o = self.options;
        let n = prims.len();
        let area = bounds.area();
        if n <= self.whole {
            return Decision::Leaf;
        }
        if area <= 0.0 {
            return without_sah(n, o.max_leaf_size);
        }
        let Some(best) = self.best_object_split(prims, cb) else {
            // Every centroid in one bin on every axis.
            return without_sah(n, o.max_leaf_size);
        };
        let c = o.costs;
        let cost = c.traversal + c.intersection * best.score / (0.5 * area);
        if sah_prefers_leaf(n, cost, c, o.max_leaf_size) {
            return Decision::Leaf;
        }
        Decision::Partitioned(partition(prims, |p| best.goes_left(p)))
    }
}

/// The best plane between bins of one axis, as [`BinnedSah::best_object_split`] finds it.
#[derive(Clone, Copy)]
pub(crate) struct ObjectSplit {
    /// `A_L N_L + A_R N_R`, with half areas.
    pub score: f32,
    axis: usize,
    /// The first bin going right.
    plane: usize,
    binner: Binner,
    /// The boxes of the two sides.
    pub left: Aabb,
    pub right: Aabb,
}

impl ObjectSplit {
    /// Whether `p` goes left: by its centroid's bin, as the binning counted it.
    #[inline(always)]
    pub fn goes_left(&self, p: &PrimRef) -> bool {
        self.binner.bins(p.centroid)[self.axis] < self.plane
    }
}

impl BinnedSah<'_> {
    /// The best split plane between centroid bins over the three axes, or `None` when no
    /// plane separates the centroids (or no split has a finite score).
    pub(crate) fn best_object_split(&self, prims: &[PrimRef], cb: &Aabb) -> Option<ObjectSplit> {
        // A small range gains nothing from more bins than primitives, and hardly anything
        // from one per primitive: `8 + n / 8` bins (all of them from 192 primitives on) cost
        // 6 to 7 % less build time than `n` did (conference, igea; 1 thread) for 8-wide
        // trees within 0.6 % of their SAH cost either way, better on conference (-5 %) and
        // dabrovic-sponza (-2 %). Embree takes `4 + n / 20`, which cost up to 10 % here
        // (suzanne). The bin arrays are sized at compile time to the next power of two, so
        // small ranges do not pay for clearing (and moving) 64 bins per axis.
        let n = prims.len();
        let bins = self.bins.clamp(2, MAX_BINS).min((8 + n / 8).min(n).max(4));
        if let [a, b] = prims {
            return best_of_two(a, b, cb, bins);
        }
        match bins {
            0..=4 => best_with::<4>(prims, cb, bins),
            5..=8 => best_with::<8>(prims, cb, bins),
            9..=16 => best_with::<16>(prims, cb, bins),
            17..=32 => best_with::<32>(prims, cb, bins),
            _ => best_with::<MAX_BINS>(prims, cb, bins),
        }
    }
}

/// [`best_with`]'s answer for a range of two, without the bins. The binning would put each primitive alone in its bin on an axis that
/// separates their centroids, and every plane between the two bins, on every such axis,
/// scores the same sum of the two boxes' half areas; the first (the lowest axis, the plane
/// right after the lower bin) wins, as the sweep's strict comparison keeps it.
fn best_of_two(a: &PrimRef, b: &PrimRef, cb: &Aabb, bins: usize) -> Option<ObjectSplit> {
    let binner = Binner::new(cb, bins);
    let (ba, bb) = (binner.bins(a.centroid), binner.bins(b.centroid));
    let ext = cb.extent();
    let axis = (0..3).find(|&k| ext[k] > 0.0 && ba[k] != bb[k])?;
    let (left, right, plane) = if ba[axis] < bb[axis] {
        (a, b, ba[axis] + 1)
    } else {
        (b, a, bb[axis] + 1)
    };
    let half = |p: &PrimRef| half_area(p.bounds.min.into(), p.bounds.max.into());
    let score = half(left) + half(right);
    // The sweep keeps a plane only if its score is below infinity.
    (score < f32::INFINITY).then_some(ObjectSplit {
        score,
        axis,
        plane,
        binner,
        left: left.bounds,
        right: right.bounds,
    })
}

impl Binner {
    /// `bins` bins an axis over the centroid bounds `cb` (none on an axis they do not span).
    #[inline(always)]
    fn new(cb: &Aabb, bins: usize) -> Binner {
        let ext = cb.extent();
        let scale = [0, 1, 2].map(|a| {
            if ext[a] > 0.0 {
                bins as f32 / ext[a]
            } else {
                0.0
            }
        });
        Binner {
            min: cb.min.into(),
            scale: Vec3A::from_array(scale),
            last: Vec3A::splat((bins - 1) as f32),
        }
    }
}

fn best_with<const B: usize>(prims: &[PrimRef], cb: &Aabb, bins: usize) -> Option<ObjectSplit> {
    let n = prims.len();
    let ext = cb.extent();
    let binner = Binner::new(cb, bins);
    let bin_into = |b: &mut Binned<B>, chunk: &[PrimRef]| {
        for p in chunk {
            let (min, max) = (Vec3A::from(p.bounds.min), Vec3A::from(p.bounds.max));
            for ((axis, counts), i) in b
                .boxes
                .iter_mut()
                .zip(&mut b.counts)
                .zip(binner.bins(p.centroid))
            {
                axis[i].grow(min, max);
                counts[i] += 1;
            }
        }
    };
    // Unions and sums do not depend on the order they are taken in, so the parallel
    // result is exactly the sequential one.
    let mut binned = Binned::<B>::EMPTY;
    if n >= PARALLEL_BINNING {
        binned = prims
            .par_chunks(PARALLEL_BINNING / 4)
            .map(|chunk| {
                let mut b = Binned::<B>::EMPTY;
                bin_into(&mut b, chunk);
                b
            })
            .reduce(
                || Binned::<B>::EMPTY,
                |mut x, y| {
                    for a in 0..3 {
                        for i in 0..bins {
                            x.boxes[a][i].grow(y.boxes[a][i].min, y.boxes[a][i].max);
                            x.counts[a][i] += y.counts[a][i];
                        }
                    }
                    x
                },
            );
    } else {
        // Binned in place: returning the bins from a closure had copied them.
        bin_into(&mut binned, prims);
    }
    // Score planes by `A_L N_L + A_R N_R` (half areas); normalise only the winner. The
    // sweep from the right keeps only each plane's area and count; the winner's two boxes
    // are taken again at the end (unions, so the same boxes).
    let mut best: Option<(f32, usize, usize)> = None;
    let mut right_area = [0.0f32; B];
    let mut right_count = [0u32; B];
    for (a, (boxes, counts)) in binned.boxes.iter().zip(&binned.counts).enumerate() {
        if ext[a] <= 0.0 {
            continue;
        }
        let mut acc = EMPTY_BIN;
        let mut count = 0;
        for i in (1..bins).rev() {
            acc.grow(boxes[i].min, boxes[i].max);
            count += counts[i];
            right_area[i] = half_area(acc.min, acc.max);
            right_count[i] = count;
        }
        let mut left = EMPTY_BIN;
        let mut count = 0;
        for i in 1..bins {
            left.grow(boxes[i - 1].min, boxes[i - 1].max);
            count += counts[i - 1];
            if count == 0 || count as usize == n {
                continue;
            }
            let score = half_area(left.min, left.max) * count as f32
                + right_area[i] * right_count[i] as f32;
            if score < best.map_or(f32::INFINITY, |b| b.0) {
                best = Some((score, a, i));
            }
        }
    }
    let (score, axis, plane) = best?;
    let union = |bins: &[Bin]| {
        let mut u = EMPTY_BIN;
        for b in bins {
            u.grow(b.min, b.max);
        }
        Aabb::new(u.min.into(), u.max.into())
    };
    let boxes = &binned.boxes[axis][..bins];
    Some(ObjectSplit {
        score,
        axis,
        plane,
        binner,
        left: union(&boxes[..plane]),
        right: union(&boxes[plane..]),
    })
}

/// The bins of all three axes: each bin's box, and apart from the boxes its count (a box is
/// two SIMD registers; clearing and moving the bins costs less without a count beside it).
struct Binned<const B: usize> {
    boxes: [[Bin; B]; 3],
    counts: [[u32; B]; 3],
}

impl<const B: usize> Binned<B> {
    const EMPTY: Self = Self {
        boxes: [[EMPTY_BIN; B]; 3],
        counts: [[0; B]; 3],
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{SplitMix64, Vec3};

    /// A coordinate from a small set, so that centroids often share a plane (an axis that
    /// does not separate them) and boxes are often flat.
    fn coordinate(rng: &mut SplitMix64) -> f32 {
        match rng.next_u64() % 5 {
            0 => 0.0,
            1 => 1.0,
            2 => (rng.next_f32() - 0.5) * 1e-30,
            _ => (rng.next_f32() - 0.5) * 10.0,
        }
    }

    #[test]
    fn a_range_of_two_splits_as_the_bins_would_split_it() {
        let mut rng = SplitMix64::new(2);
        let mut split = 0;
        for _ in 0..20_000 {
            let mut corner = || {
                Vec3::new(
                    coordinate(&mut rng),
                    coordinate(&mut rng),
                    coordinate(&mut rng),
                )
            };
            let mut prim = |index| {
                let (a, b) = (corner(), corner());
                let bounds = Aabb::new(a.min(b), a.max(b));
                PrimRef {
                    bounds,
                    centroid: bounds.center(),
                    index,
                }
            };
            let pair = [prim(0), prim(1)];
            let cb = Aabb::from_points(pair.iter().map(|p| p.centroid));
            let fast = best_of_two(&pair[0], &pair[1], &cb, 4);
            let binned = best_with::<4>(&pair, &cb, 4);
            match (fast, binned) {
                (None, None) => {}
                (Some(f), Some(b)) => {
                    split += 1;
                    assert_eq!(f.score.to_bits(), b.score.to_bits());
                    assert_eq!((f.axis, f.plane), (b.axis, b.plane));
                    assert_eq!((f.left, f.right), (b.left, b.right));
                    for p in &pair {
                        assert_eq!(f.goes_left(p), b.goes_left(p));
                    }
                }
                (f, b) => panic!(
                    "{pair:?}: the pair's split {:?}, the bins' {:?}",
                    f.map(|s| (s.axis, s.plane)),
                    b.map(|s| (s.axis, s.plane))
                ),
            }
        }
        assert!(split > 10_000, "most pairs should split: {split}");
    }
}
