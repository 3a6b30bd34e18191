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
    /// Where a centroid falls on each axis, in bins from the first bin's lower side (not
    /// yet clamped to the bins).
    #[inline(always)]
    fn position(&self, c: impl Into<Vec3A>) -> Vec3A {
        (c.into() - self.min) * self.scale
    }

    #[inline(always)]
    fn bins(&self, c: impl Into<Vec3A>) -> [usize; 3] {
        // Clamped as floats (`max` makes a NaN 0), the conversion needs none of the
        // saturating `as`'s fix-ups, which had been an eighth of the build's instructions.
        truncate(self.position(c).min(self.last).max(Vec3A::ZERO))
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
        // `bins(c)[axis] < plane` without the clamps and the conversion: for `f >= 0` the
        // integer part is below `plane` exactly when `f` is, a clamp to the last bin
        // (`>= plane`) or to 0 (`< plane`) never moves `f` across the plane, and a NaN goes
        // right both ways. All three lanes are compared; the axis's bit is the answer.
        let f = self.binner.position(p.lanes().2);
        f.cmplt(Vec3A::splat(self.plane as f32)).bitmask() & (1 << self.axis) != 0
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
            let (min, max, centroid) = p.lanes();
            for ((axis, counts), i) in b
                .boxes
                .iter_mut()
                .zip(&mut b.counts)
                .zip(binner.bins(centroid))
            {
                // `i < bins <= B`, a power of two: the mask tells the compiler so, and
                // drops the three bounds checks a primitive.
                axis[i & (B - 1)].grow(min, max);
                counts[i & (B - 1)] += 1;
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
    let (score, axis, plane) = sweep(&binned, bins, n, ext)?;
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

/// The best plane of the three axes: `(score, axis, plane)`, scoring each plane by
/// `A_L N_L + A_R N_R` (half areas; normalised only for the winner), or `None` when no plane
/// of an axis the centroids span has a finite score.
///
/// The three axes are swept at once, one per SIMD lane (as Embree's binning does): each
/// lane computes exactly what a sweep of its axis alone would (the same operations in the
/// same order), and the winner is the one that sweep would keep: the lowest score, the
/// lowest axis among equal scores, the first plane within an axis. The sweep from the right
/// keeps only each plane's areas and counts; the winner's two boxes are taken again after.
fn sweep<const B: usize>(
    binned: &Binned<B>,
    bins: usize,
    n: usize,
    ext: Vec3,
) -> Option<(f32, usize, usize)> {
    let [bx, by, bz] = &binned.boxes;
    let [cx, cy, cz] = &binned.counts;
    // Half areas of the three axes' boxes at once: the extents transposed, so lane `a`
    // holds `e.x * e.y + e.y * e.z + e.z * e.x` of axis `a`'s box.
    let half_areas = |x: &Bin, y: &Bin, z: &Bin| {
        let (ex, ey, ez) = (x.max - x.min, y.max - y.min, z.max - z.min);
        let (a, b, c) = (
            Vec3A::new(ex.x, ey.x, ez.x),
            Vec3A::new(ex.y, ey.y, ez.y),
            Vec3A::new(ex.z, ey.z, ez.z),
        );
        a * b + b * c + c * a
    };
    let counts = |c: [u32; 3]| Vec3A::new(c[0] as f32, c[1] as f32, c[2] as f32);
    let mut right_area = [Vec3A::ZERO; B];
    let mut right_count = [[0u32; 3]; B];
    let (mut ax, mut ay, mut az) = (EMPTY_BIN, EMPTY_BIN, EMPTY_BIN);
    let mut count = [0u32; 3];
    for i in (1..bins).rev() {
        ax.grow(bx[i].min, bx[i].max);
        ay.grow(by[i].min, by[i].max);
        az.grow(bz[i].min, bz[i].max);
        count = [count[0] + cx[i], count[1] + cy[i], count[2] + cz[i]];
        right_area[i] = half_areas(&ax, &ay, &az);
        right_count[i] = count;
    }
    // Lanes of axes the centroids do not span never score.
    let spans = Vec3A::from(ext).cmpgt(Vec3A::ZERO);
    let mut best_score = Vec3A::INFINITY;
    let mut best_plane = [0usize; 3];
    let (mut lx, mut ly, mut lz) = (EMPTY_BIN, EMPTY_BIN, EMPTY_BIN);
    let mut count = [0u32; 3];
    for i in 1..bins {
        lx.grow(bx[i - 1].min, bx[i - 1].max);
        ly.grow(by[i - 1].min, by[i - 1].max);
        lz.grow(bz[i - 1].min, bz[i - 1].max);
        count = [
            count[0] + cx[i - 1],
            count[1] + cy[i - 1],
            count[2] + cz[i - 1],
        ];
        let splits = |c: u32| c != 0 && c as usize != n;
        let valid = glam::BVec3A::new(splits(count[0]), splits(count[1]), splits(count[2]));
        let score =
            half_areas(&lx, &ly, &lz) * counts(count) + right_area[i] * counts(right_count[i]);
        let better = score.cmplt(best_score) & valid & spans;
        best_score = Vec3A::select(better, score, best_score);
        let better = better.bitmask();
        for (a, plane) in best_plane.iter_mut().enumerate() {
            if better & (1 << a) != 0 {
                *plane = i;
            }
        }
    }
    // The lowest score; the lowest axis among equal ones (a strict comparison).
    let mut best: Option<(f32, usize, usize)> = None;
    for a in 0..3 {
        if best_score[a] < best.map_or(f32::INFINITY, |b| b.0) {
            best = Some((best_score[a], a, best_plane[a]));
        }
    }
    best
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

    /// The decision [`sweep`] makes, in its plainest form: one axis after another, every
    /// plane scored from the bins on its two sides, to compare with.
    fn sweep_axis_by_axis<const B: usize>(
        binned: &Binned<B>,
        bins: usize,
        n: usize,
        ext: Vec3,
    ) -> Option<(f32, usize, usize)> {
        let mut best: Option<(f32, usize, usize)> = None;
        for (a, (boxes, counts)) in binned.boxes.iter().zip(&binned.counts).enumerate() {
            if ext[a] <= 0.0 {
                continue;
            }
            for plane in 1..bins {
                let (mut left, mut right) = (EMPTY_BIN, EMPTY_BIN);
                let (mut nl, mut nr) = (0u32, 0u32);
                for i in 0..bins {
                    if i < plane {
                        left.grow(boxes[i].min, boxes[i].max);
                        nl += counts[i];
                    } else {
                        right.grow(boxes[i].min, boxes[i].max);
                        nr += counts[i];
                    }
                }
                if nl == 0 || nl as usize == n {
                    continue;
                }
                let score = half_area(left.min, left.max) * nl as f32
                    + half_area(right.min, right.max) * nr as f32;
                if score < best.map_or(f32::INFINITY, |b| b.0) {
                    best = Some((score, a, plane));
                }
            }
        }
        best
    }

    #[test]
    fn the_three_axes_swept_at_once_choose_as_one_axis_at_a_time() {
        let mut rng = SplitMix64::new(11);
        let mut chosen = 0;
        for round in 0..20_000 {
            let bins = 2 + (rng.next_u64() % 15) as usize;
            let n = 1 + (rng.next_u64() % 40) as usize;
            let mut binned = Binned::<16>::EMPTY;
            let corner = |rng: &mut SplitMix64| {
                Vec3A::new(coordinate(rng), coordinate(rng), coordinate(rng))
            };
            for _ in 0..n {
                let (a, b) = (corner(&mut rng), corner(&mut rng));
                for axis in 0..3 {
                    let i = (rng.next_u64() % bins as u64) as usize;
                    binned.boxes[axis][i].grow(a.min(b), a.max(b));
                    binned.counts[axis][i] += 1;
                }
            }
            // Some axes the centroids do not span; equal scores are common with flat boxes.
            let ext = Vec3::new(
                [0.0, 1.0, 2.0][round % 3],
                [1.0, 0.0, 1.0][round % 3],
                [1.0, 1.0, 0.0][(round / 3) % 3],
            );
            let simd = sweep(&binned, bins, n, ext);
            let plain = sweep_axis_by_axis(&binned, bins, n, ext);
            assert_eq!(
                simd.map(|(s, a, p)| (s.to_bits(), a, p)),
                plain.map(|(s, a, p)| (s.to_bits(), a, p)),
                "round {round}: {bins} bins, {n} primitives"
            );
            chosen += usize::from(plain.is_some());
        }
        assert!(chosen > 10_000, "most rounds should find a plane: {chosen}");
    }

    #[test]
    fn a_primitive_goes_left_exactly_when_its_bin_is_left_of_the_plane() {
        let mut rng = SplitMix64::new(5);
        let mut left = 0;
        for _ in 0..20_000 {
            let (a, b) = (
                Vec3::new(
                    coordinate(&mut rng),
                    coordinate(&mut rng),
                    coordinate(&mut rng),
                ),
                Vec3::new(
                    coordinate(&mut rng),
                    coordinate(&mut rng),
                    coordinate(&mut rng),
                ),
            );
            let mut cb = Aabb::new(a.min(b), a.max(b));
            let bins = 2 + (rng.next_u64() % 63) as usize;
            let axis = (rng.next_u64() % 3) as usize;
            let on_planes = rng.next_u64().is_multiple_of(4);
            if on_planes {
                // Bins one unit wide, so centroids fall exactly on the planes between them.
                (cb.min[axis], cb.max[axis]) = (0.0, bins as f32);
            }
            let binner = Binner::new(&cb, bins);
            let split = ObjectSplit {
                score: 0.0,
                axis,
                plane: 1 + (rng.next_u64() % (bins as u64 - 1)) as usize,
                binner,
                left: cb,
                right: cb,
            };
            // Centroids inside the bounds, on their faces, and outside them.
            let t = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 1.4 - 0.2;
            let mut c = cb.min + (cb.max - cb.min) * t;
            if on_planes {
                c[axis] = (rng.next_u64() % (bins as u64 + 1)) as f32;
            } else if rng.next_u64().is_multiple_of(4) {
                c[axis] = [cb.min[axis], cb.max[axis]][(rng.next_u64() % 2) as usize];
            }
            let p = PrimRef {
                bounds: Aabb::new(c, c),
                centroid: c,
                index: 0,
            };
            let by_bin = binner.bins(c)[axis] < split.plane;
            assert_eq!(split.goes_left(&p), by_bin, "{c:?} in {cb:?}, {bins} bins");
            left += usize::from(by_bin);
        }
        assert!(
            left > 5_000 && left < 15_000,
            "both sides should occur: {left}"
        );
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
