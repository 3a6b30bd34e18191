//! Morton codes (points along the Z-order space-filling curve) and the radix sort that orders
//! primitives by them: the first step of the bottom-up builders.

use rayon::prelude::*;

use crate::{Aabb, BuildInput};

/// Bits per axis of a code: 3 x 21 = 63 bits.
const BITS: u32 = 21;

/// Spread the low 21 bits of `v` so that two zero bits follow each.
fn spread(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | x << 32) & 0x001f_0000_0000_ffff;
    x = (x | x << 16) & 0x001f_0000_ff00_00ff;
    x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
    x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
    x = (x | x << 2) & 0x1249_2492_4924_9249;
    x
}

/// The 63-bit Morton code of `p` quantised in `bounds`.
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

/// Primitive indices sorted by the Morton codes of their centroids (ties by index), and the
/// codes in that order. Codes are computed in parallel.
pub(crate) fn sorted_codes(input: &BuildInput) -> (Vec<u32>, Vec<u64>) {
    let cb = input
        .centroids
        .par_chunks(PARALLEL_CHUNK)
        .map(|c| c.iter().fold(Aabb::EMPTY, |b, &p| b.union_point(p)))
        .reduce(|| Aabb::EMPTY, Aabb::union);
    let codes: Vec<u64> = input.centroids.par_iter().map(|&c| code(c, &cb)).collect();
    sort_pairs(&codes)
}

/// Digit width of the radix sort: 11 bits, so 63-bit keys take 6 passes.
const DIGIT: u32 = 11;

/// The least elements a task of the sort's passes takes.
const PARALLEL_CHUNK: usize = 1 << 14;

/// Least-significant-digit radix sort of `keys`, returning the permutation that sorts them.
/// Stable, so equal keys keep index order.
#[cfg(test)]
pub(crate) fn radix_sort(keys: &[u64]) -> Vec<u32> {
    sort_pairs(keys).0
}

/// The permutation that sorts `keys` stably, and the sorted keys: a least-significant-digit
/// radix sort of (key, index) pairs, every pass in parallel. Each chunk of the input counts
/// its digits; the output is cut into one piece per (digit, chunk), digits in order and
/// chunks in order within a digit, so each chunk scatters into pieces of its own and the
/// result is the sequential sort's. Passes whose digit is the same for every key are skipped.
fn sort_pairs(keys: &[u64]) -> (Vec<u32>, Vec<u64>) {
    let n = keys.len();
    let buckets = 1usize << DIGIT;
    let mask = (buckets - 1) as u64;
    let chunk = (n / (4 * rayon::current_num_threads())).max(PARALLEL_CHUNK);
    let mut cur: Vec<(u64, u32)> = keys
        .par_iter()
        .enumerate()
        .with_min_len(PARALLEL_CHUNK)
        .map(|(i, &k)| (k, i as u32))
        .collect();
    let mut next = vec![(0u64, 0u32); n];
    let mut shift = 0;
    while shift < 64 {
        let digit = |k: u64| ((k >> shift) & mask) as usize;
        let counts: Vec<Vec<u32>> = cur
            .par_chunks(chunk)
            .map(|c| {
                let mut h = vec![0u32; buckets];
                for &(k, _) in c {
                    h[digit(k)] += 1;
                }
                h
            })
            .collect();
        let same_digit =
            (0..buckets).any(|d| counts.iter().map(|h| h[d] as usize).sum::<usize>() == n);
        if same_digit {
            shift += DIGIT;
            continue;
        }
        let mut pieces: Vec<Vec<&mut [(u64, u32)]>> = (0..counts.len())
            .map(|_| Vec::with_capacity(buckets))
            .collect();
        let mut rest: &mut [(u64, u32)] = &mut next;
        for d in 0..buckets {
            for (c, h) in counts.iter().enumerate() {
                let (piece, tail) = std::mem::take(&mut rest).split_at_mut(h[d] as usize);
                pieces[c].push(piece);
                rest = tail;
            }
        }
        cur.par_chunks(chunk)
            .zip(pieces.into_par_iter())
            .for_each(|(c, mut out)| {
                let mut at = vec![0usize; buckets];
                for &(k, i) in c {
                    let d = digit(k);
                    out[d][at[d]] = (k, i);
                    at[d] += 1;
                }
            });
        std::mem::swap(&mut cur, &mut next);
        shift += DIGIT;
    }
    cur.into_par_iter()
        .with_min_len(PARALLEL_CHUNK)
        .map(|(k, i)| (i, k))
        .unzip()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radix_sort_sorts_stably() {
        let mut x = 0x1234_5678_9abc_def0u64;
        let keys: Vec<u64> = (0..50_000)
            .map(|i| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                if i % 7 == 0 {
                    42
                } else {
                    x >> 1
                }
            })
            .collect();
        let order = radix_sort(&keys);
        for w in order.windows(2) {
            let (a, b) = (w[0] as usize, w[1] as usize);
            assert!(keys[a] < keys[b] || (keys[a] == keys[b] && a < b));
        }
        assert_eq!(radix_sort(&[]), Vec::<u32>::new());
    }

    #[test]
    fn codes_interleave_the_axes() {
        let b = Aabb::new(glam::Vec3::ZERO, glam::Vec3::ONE);
        assert_eq!(code(glam::Vec3::ZERO, &b), 0);
        assert_eq!(code(glam::Vec3::ONE, &b), (1u64 << 63) - 1);
        assert!(
            code(glam::Vec3::new(1.0, 0.0, 0.0), &b) > code(glam::Vec3::new(0.0, 1.0, 1.0), &b)
        );
    }
}
