//! Morton codes (points along the Z-order space-filling curve) and the radix sort that orders
//! primitives by them: the first step of the bottom-up builders.

use rayon::prelude::*;

use glam::{Vec3, Vec3A};

use super::sah::truncate;
use crate::Aabb;

/// Bits per axis of a code: 3 x 21 = 63 bits.
const BITS: u32 = 21;

/// Spread the low 21 bits of `v` so that two zero bits follow each.
const fn spread(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | x << 32) & 0x001f_0000_0000_ffff;
    x = (x | x << 16) & 0x001f_0000_ff00_00ff;
    x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
    x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
    x = (x | x << 2) & 0x1249_2492_4924_9249;
    x
}

/// [`spread`] of every 11-bit value: a coordinate's code is two lookups, its low 11 bits'
/// and its high 10 bits', where the shifts and masks took five steps of two or three
/// operations each (the codes of conference's 331,179 centroids: 2.1 ms instead of 3.8,
/// 1 thread). 16 kB, which stays in the L1 cache through the pass.
static SPREAD_11: [u64; 1 << 11] = {
    let mut t = [0u64; 1 << 11];
    let mut i = 0;
    while i < t.len() {
        t[i] = spread(i as u64);
        i += 1;
    }
    t
};

/// [`spread`] by [`SPREAD_11`], of a value below `2^21`.
#[inline(always)]
fn spread_by_table(v: usize) -> u64 {
    SPREAD_11[v & 0x7ff] | SPREAD_11[v >> 11 & 0x3ff] << 33
}

/// The 63-bit Morton code of `p` quantised in `bounds`, one axis at a time: the reference
/// [`Quantiser`] is tested against.
#[cfg(test)]
pub(crate) fn code(p: glam::Vec3, bounds: &Aabb) -> u64 {
    let e = bounds.extent();
    let scale = ((1u32 << BITS) - 1) as f32;
    let q = |k: usize| {
        if e[k] > 0.0 {
            (((p[k] - bounds.min[k]) / e[k]) * scale).clamp(0.0, scale) as u64
        } else {
            0
        }
    };
    spread(q(0)) << 2 | spread(q(1)) << 1 | spread(q(2))
}

/// Morton codes of points in a box: the three axes quantised at once in SIMD registers, by
/// the same operations per axis as one at a time (a division by the extent, not a multiply
/// by its reciprocal, so the codes are the same), and converted without the saturating
/// `as`'s fix-ups (the value is clamped to `[0, 2^21 - 1]` first). The scalar form, three
/// divisions and three checked conversions a point, had been a third of the codes' and the
/// sort's time together (igea, 1 thread).
#[derive(Clone, Copy)]
pub(crate) struct Quantiser {
    min: Vec3A,
    extent: Vec3A,
    /// The axes the box spans (an axis it does not span quantises to 0).
    spans: glam::BVec3A,
}

impl Quantiser {
    pub fn new(bounds: &Aabb) -> Self {
        let extent = Vec3A::from(bounds.extent());
        Self {
            min: bounds.min.into(),
            extent,
            spans: extent.cmpgt(Vec3A::ZERO),
        }
    }

    /// The 63-bit code of `p` (a point in the box).
    #[inline(always)]
    pub fn code(&self, p: glam::Vec3) -> u64 {
        let scale = ((1u32 << BITS) - 1) as f32;
        let q = ((Vec3A::from(p) - self.min) / self.extent * scale)
            .min(Vec3A::splat(scale))
            .max(Vec3A::ZERO);
        let [x, y, z] = truncate(Vec3A::select(self.spans, q, Vec3A::ZERO));
        spread_by_table(x) << 2 | spread_by_table(y) << 1 | spread_by_table(z)
    }
}

/// Primitive indices `0..n` sorted by the Morton codes of their centroids (`centroid(i)`),
/// and the codes in that order, as [`sort_by_top_bits`] sorts and truncates them; `None`
/// when a centroid is not finite. Codes are computed in parallel, from the primitives
/// themselves (the builder reads no array of centroids).
pub(crate) fn sorted_codes(
    n: usize,
    centroid: impl Fn(usize) -> Vec3 + Sync,
) -> Option<(Vec<u32>, Vec<u64>)> {
    let (cb, finite) = (0..n)
        .into_par_iter()
        .with_min_len(CODES_CHUNK)
        .fold(
            || (Aabb::EMPTY, true),
            |(b, ok), i| {
                let c = centroid(i);
                (b.union_point(c), ok && c.is_finite())
            },
        )
        .reduce(
            || (Aabb::EMPTY, true),
            |(a, x), (b, y)| (a.union(b), x && y),
        );
    if !finite {
        return None;
    }
    let quantiser = Quantiser::new(&cb);
    let codes: Vec<u64> = (0..n)
        .into_par_iter()
        .with_min_len(CODES_CHUNK)
        .map(|i| quantiser.code(centroid(i)))
        .collect();
    Some(sort_by_top_bits(&codes))
}

/// Digit width of the radix sort: 11 bits, so 44 bits take 4 passes (64 take 6).
const DIGIT: u32 = 11;

/// Digits of the radix sort.
const BUCKETS: usize = 1 << DIGIT;

/// The least primitives a task of the centroids' box and the codes takes: a few thousand,
/// so that a scene of ten thousand triangles is split between two threads (fandisk's 12,946
/// at 2 threads: the two passes took 0.62 ms as one task, 0.32 ms as four).
const CODES_CHUNK: usize = 1 << 12;

/// Up to this many keys are sorted by comparison, not by radix passes.
const SMALL_SORT: usize = 1 << 14;

/// The least elements a task of the sort's passes takes.
const PARALLEL_CHUNK: usize = 1 << 14;

/// The bits of a packed key that hold the index, for `n` keys.
fn index_bits(n: usize) -> u32 {
    if n <= 1 << 20 {
        20
    } else {
        32
    }
}

/// The permutation that sorts `keys` (codes of 63 bits) stably by their top `63 -
/// index_bits(n) + 1` bits (44 up to 2^20 keys, 32 beyond), and those top bits in that order.
///
/// The sort reads and writes every key once a pass, so its time is memory traffic: each key's
/// top bits and its index are packed in 8 bytes and sorted in four passes (three beyond 2^20
/// keys); the index breaks ties, so the sort is stable. Sorting (key, index) pairs (16 bytes)
/// by all 63 bits took six passes. Codes that share their top 44 bits lie in a cell of 1/16384
/// of the box on every axis (Karras' codes have 30 bits, 1/1024): the radix tree tells them
/// apart by position, as it does equal codes. Ordering those runs by the whole code after
/// the passes, as this sort did, changed no tree's SAH cost on the shared scenes (their runs
/// are of two or three, inside one leaf) and took a fifth of the LBVH's binary build
/// (conference, 1 thread: 5 of 45 ms).
fn sort_by_top_bits(keys: &[u64]) -> (Vec<u32>, Vec<u64>) {
    let n = keys.len();
    debug_assert!(keys.iter().all(|&k| k >> 63 == 0), "codes of 63 bits");
    let index_bits = index_bits(n);
    let low_bits = index_bits - 1;
    let index_mask = (1u64 << index_bits) - 1;
    let packed: Vec<u64> = keys
        .par_iter()
        .enumerate()
        .with_min_len(PARALLEL_CHUNK)
        .map(|(i, &k)| (k >> low_bits) << index_bits | i as u64)
        .collect();
    let sorted = if n <= SMALL_SORT {
        // The packed keys are distinct (each holds its index), so any sort gives the stable
        // sort's order: for a few thousand keys a comparison sort, where the radix passes'
        // tables (of 2^11 digits, four times over) cost more than the keys (suzanne's 968:
        // the codes and the sort took 120 us, 56 us sorted so, 1 thread).
        let mut packed = packed;
        packed.sort_unstable();
        packed
    } else {
        radix_passes(packed, index_bits)
    };
    sorted
        .into_par_iter()
        .with_min_len(PARALLEL_CHUNK)
        .map(|p| ((p & index_mask) as u32, p >> index_bits))
        .unzip()
}

/// Least-significant-digit radix sort of `items` by their bits `from..64`, every pass in
/// parallel; stable. Each chunk of the input counts its digits; the output is cut into one
/// piece per (digit, chunk), digits in order and chunks in order within a digit, so each
/// chunk scatters into pieces of its own and the result is the sequential sort's. Passes
/// whose digit is the same for every item are skipped.
fn radix_passes(mut cur: Vec<u64>, from: u32) -> Vec<u64> {
    let n = cur.len();
    let chunk = (n / (4 * rayon::current_num_threads())).max(PARALLEL_CHUNK);
    let mut next = vec![0u64; n];
    let mut shift = from;
    while shift < 64 {
        // Below `BUCKETS`, a constant, so indexing a table of `BUCKETS` needs no bounds check.
        let digit = move |x: u64| (x >> shift) as usize & (BUCKETS - 1);
        let counts: Vec<Box<[u32; BUCKETS]>> = cur
            .par_chunks(chunk)
            .map(|c| {
                let mut h = Box::new([0u32; BUCKETS]);
                for &x in c {
                    h[digit(x)] += 1;
                }
                h
            })
            .collect();
        let same_digit =
            (0..BUCKETS).any(|d| counts.iter().map(|h| h[d] as usize).sum::<usize>() == n);
        if same_digit {
            shift += DIGIT;
            continue;
        }
        let mut pieces: Vec<Vec<&mut [u64]>> = (0..counts.len())
            .map(|_| Vec::with_capacity(BUCKETS))
            .collect();
        let mut rest: &mut [u64] = &mut next;
        for d in 0..BUCKETS {
            for (c, h) in counts.iter().enumerate() {
                let (piece, tail) = std::mem::take(&mut rest).split_at_mut(h[d] as usize);
                pieces[c].push(piece);
                rest = tail;
            }
        }
        cur.par_chunks(chunk)
            .zip(pieces.into_par_iter())
            .for_each(|(c, out)| {
                // Where the next item of each digit goes, as raw pointers into the pieces:
                // indexing the pieces (a slice of slices, and a position in each) was three
                // bounds checks and two loads more an item, two thirds of the pass's
                // instructions. No end a piece: the digits are a function of the items
                // (plain integers, not a caller's key), so this chunk has exactly the count
                // of each that was cut for it. (A table of ends, 16 kB beside the 16 kB of
                // write positions, filled the L1 cache.)
                let mut write_at: Box<[*mut u64; BUCKETS]> =
                    Box::new([std::ptr::null_mut(); BUCKETS]);
                for (d, piece) in out.into_iter().enumerate() {
                    write_at[d] = piece.as_mut_ptr();
                }
                // A copy of the closure, so its shift sits in a register.
                let digit_of = digit;
                for &x in c {
                    let d = digit_of(x);
                    // SAFETY: the piece for digit `d` was cut to the number of this chunk's
                    // items of digit `d`, counted above by the same function of the same
                    // items, so the writes fill it exactly and stay inside it: a part of
                    // the output disjoint from every other piece and borrowed mutably by
                    // `out` for this whole closure.
                    unsafe {
                        write_at[d].write(x);
                        write_at[d] = write_at[d].add(1);
                    }
                }
            });
        std::mem::swap(&mut cur, &mut next);
        shift += DIGIT;
    }
    cur
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Keys that share their top bits in runs (as codes of nearby centroids do), at both
    /// packings and for tiny inputs: the same permutation as a stable comparison sort by the
    /// top bits, and those bits.
    #[test]
    fn the_sort_is_the_stable_sort_by_the_top_bits() {
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        for n in [70_000, (1 << 20) + 5000, SMALL_SORT, 5000, 3, 1, 0] {
            let keys: Vec<u64> = (0..n)
                .map(|i| {
                    let r = next();
                    if i % 7 == 0 {
                        42
                    } else if i % 3 == 0 {
                        // Few distinct top bits, many distinct low bits.
                        (r % 300) << 50 | (next() % 5) << 20 | (r >> 60)
                    } else {
                        r >> 1
                    }
                })
                .collect();
            let top = |k: u64| k >> (index_bits(n) - 1);
            let mut want: Vec<u32> = (0..n as u32).collect();
            want.sort_by_key(|&i| top(keys[i as usize]));
            let (order, sorted) = sort_by_top_bits(&keys);
            assert_eq!(order, want, "{n} keys");
            let want_keys: Vec<u64> = want.iter().map(|&i| top(keys[i as usize])).collect();
            assert_eq!(sorted, want_keys);
        }
    }

    #[test]
    fn the_table_spreads_as_the_shifts_do() {
        for v in 0..1usize << BITS {
            assert_eq!(spread_by_table(v), spread(v as u64), "{v:#x}");
        }
    }

    #[test]
    fn non_finite_centroids_have_no_codes() {
        let c = [
            glam::Vec3::ZERO,
            glam::Vec3::ONE,
            glam::Vec3::new(f32::NAN, 0.0, 0.0),
        ];
        assert!(sorted_codes(3, |i| c[i]).is_none());
        let (order, codes) = sorted_codes(2, |i| c[1 - i]).unwrap();
        assert_eq!(order, [1, 0]);
        assert!(codes[0] < codes[1]);
    }

    #[test]
    fn the_quantiser_gives_the_scalar_codes() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 40) as f32 / (1u64 << 24) as f32
        };
        // Boxes of every shape, flat ones (an axis of no extent) and tiny ones among them;
        // points inside them, on their faces and corners.
        for case in 0..2000 {
            let lo = glam::Vec3::new(next(), next(), next()) * 100.0 - 50.0;
            let mut size = glam::Vec3::new(next(), next(), next()) * 10.0;
            if case % 5 == 0 {
                size[case % 3] = 0.0;
            }
            if case % 7 == 0 {
                size *= 1e-30;
            }
            let b = Aabb::new(lo, lo + size);
            let q = Quantiser::new(&b);
            for k in 0..50 {
                let t = glam::Vec3::new(next(), next(), next());
                let t = match k % 5 {
                    0 => t.round(),
                    _ => t,
                };
                let p = (b.min + t * b.extent()).clamp(b.min, b.max);
                assert_eq!(q.code(p), code(p, &b), "{p} in {b:?}");
            }
        }
    }

    #[test]
    fn codes_interleave_the_axes() {
        let b = Aabb::new(glam::Vec3::ZERO, glam::Vec3::ONE);
        assert_eq!(code(glam::Vec3::ZERO, &b), 0);
        assert_eq!(Quantiser::new(&b).code(glam::Vec3::ONE), (1u64 << 63) - 1);
        assert_eq!(code(glam::Vec3::ONE, &b), (1u64 << 63) - 1);
        assert!(
            code(glam::Vec3::new(1.0, 0.0, 0.0), &b) > code(glam::Vec3::new(0.0, 1.0, 1.0), &b)
        );
    }
}
