//! Binned SAH (Wald 2007, "On fast Construction of SAH-based Bounding Volume Hierarchies"):
//! centroids are sorted into equal-width bins along each axis, and the split planes between
//! bins are scored by the surface area heuristic; the best plane of the three axes wins, and
//! a leaf is made when no split is cheaper than testing every primitive. Small ranges are
//! swept exactly.

use glam::Vec3A;
use rayon::prelude::*;

use super::topdown::{partition, sah_prefers_leaf, without_sah, Decision, PrimRef, SplitRule};
use crate::{Aabb, BuildOptions};

/// Ranges at least this large are binned in parallel.
const PARALLEL_BINNING: usize = 1 << 15;

/// The most bins a build may use (the bins live on the stack).
pub const MAX_BINS: usize = 64;

pub(crate) struct BinnedSah<'a> {
    pub options: &'a BuildOptions,
    /// Bins per axis.
    pub bins: usize,
}

/// A bin's box in SIMD registers: a union is two instructions.
#[derive(Clone, Copy)]
struct Bin {
    min: Vec3A,
    max: Vec3A,
    count: u32,
}

const EMPTY_BIN: Bin = Bin {
    min: Vec3A::INFINITY,
    max: Vec3A::NEG_INFINITY,
    count: 0,
};

impl Bin {
    #[inline(always)]
    fn grow(&mut self, min: Vec3A, max: Vec3A) {
        self.min = self.min.min(min);
        self.max = self.max.max(max);
    }

    /// Half the surface area, for a box known to be non-empty.
    #[inline(always)]
    fn half_area(min: Vec3A, max: Vec3A) -> f32 {
        let e = max - min;
        e.x * e.y + e.y * e.z + e.z * e.x
    }
}

/// Which bin a centroid coordinate falls in: the same expression for binning and for the
/// final partition, so both agree exactly.
#[inline(always)]
fn bin_of(c: f32, min: f32, scale: f32, last: usize) -> usize {
    (((c - min) * scale) as usize).min(last)
}

/// Ranges this small are split by the full sweep instead: exact where equal-width bins would
/// lump clustered centroids together, and no slower.
const SWEEP_BELOW: usize = 32;

impl SplitRule for BinnedSah<'_> {
    fn split(&self, prims: &mut [PrimRef], bounds: &Aabb, cb: &Aabb) -> Decision {
        if prims.len() <= SWEEP_BELOW {
            return super::sweep::Sweep {
                options: self.options,
            }
            .split(prims, bounds, cb);
        }
        // A small range gains nothing from more bins than primitives. The bin arrays are
        // sized at compile time to the next power of two, so small ranges do not pay for
        // clearing (and moving) 64 bins per axis.
        let bins = self.bins.clamp(2, MAX_BINS).min(prims.len().max(4));
        match bins {
            0..=4 => self.split_with::<4>(prims, bounds, cb, bins),
            5..=8 => self.split_with::<8>(prims, bounds, cb, bins),
            9..=16 => self.split_with::<16>(prims, bounds, cb, bins),
            17..=32 => self.split_with::<32>(prims, bounds, cb, bins),
            _ => self.split_with::<MAX_BINS>(prims, bounds, cb, bins),
        }
    }
}

impl BinnedSah<'_> {
    fn split_with<const B: usize>(
        &self,
        prims: &mut [PrimRef],
        bounds: &Aabb,
        cb: &Aabb,
        bins: usize,
    ) -> Decision {
        let o = self.options;
        let n = prims.len();
        let area = bounds.area();
        if area <= 0.0 {
            return without_sah(n, o.max_leaf_size);
        }
        let ext = cb.extent();
        let scale = [0, 1, 2].map(|a| {
            if ext[a] > 0.0 {
                bins as f32 / ext[a]
            } else {
                0.0
            }
        });
        let last = bins - 1;
        let bin_all = |chunk: &[PrimRef]| {
            let mut b = [[EMPTY_BIN; B]; 3];
            for p in chunk {
                let (min, max) = (Vec3A::from(p.bounds.min), Vec3A::from(p.bounds.max));
                for (a, axis) in b.iter_mut().enumerate() {
                    let slot = &mut axis[bin_of(p.centroid[a], cb.min[a], scale[a], last)];
                    slot.grow(min, max);
                    slot.count += 1;
                }
            }
            b
        };
        // Unions and sums do not depend on the order they are taken in, so the parallel
        // result is exactly the sequential one.
        let binned = if n >= PARALLEL_BINNING {
            prims.par_chunks(PARALLEL_BINNING / 4).map(bin_all).reduce(
                || [[EMPTY_BIN; B]; 3],
                |mut x, y| {
                    for (xa, ya) in x.iter_mut().zip(&y) {
                        for (bx, by) in xa[..bins].iter_mut().zip(&ya[..bins]) {
                            bx.grow(by.min, by.max);
                            bx.count += by.count;
                        }
                    }
                    x
                },
            )
        } else {
            bin_all(prims)
        };
        // Score planes by `A_L N_L + A_R N_R` (half areas); normalise only the winner.
        let mut best = (f32::INFINITY, 0usize, 0usize); // (score, axis, first bin going right)
        let mut right_score = [0f32; B];
        for (a, axis) in binned.iter().enumerate() {
            if ext[a] <= 0.0 {
                continue;
            }
            let mut acc = EMPTY_BIN;
            for i in (1..bins).rev() {
                acc.grow(axis[i].min, axis[i].max);
                acc.count += axis[i].count;
                right_score[i] = if acc.count > 0 {
                    Bin::half_area(acc.min, acc.max) * acc.count as f32
                } else {
                    0.0
                };
            }
            let mut left = EMPTY_BIN;
            for i in 1..bins {
                left.grow(axis[i - 1].min, axis[i - 1].max);
                left.count += axis[i - 1].count;
                if left.count == 0 || left.count as usize == n {
                    continue;
                }
                let score = Bin::half_area(left.min, left.max) * left.count as f32 + right_score[i];
                if score < best.0 {
                    best = (score, a, i);
                }
            }
        }
        if !best.0.is_finite() {
            // Every centroid in one bin on every axis.
            return without_sah(n, o.max_leaf_size);
        }
        let c = o.costs;
        let cost = c.traversal + c.intersection * best.0 / (0.5 * area);
        if sah_prefers_leaf(n, cost, c, o.max_leaf_size) {
            return Decision::Leaf;
        }
        let (_, a, plane) = best;
        Decision::Split(partition(prims, |p| {
            bin_of(p.centroid[a], cb.min[a], scale[a], last) < plane
        }))
    }
}
