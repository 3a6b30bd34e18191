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
        .iter()
        .fold(Aabb::EMPTY, |b, &c| b.union_point(c));
    let codes: Vec<u64> = input.centroids.par_iter().map(|&c| code(c, &cb)).collect();
    let order = radix_sort(&codes);
    let sorted = order.iter().map(|&i| codes[i as usize]).collect();
    (order, sorted)
}

/// Digit width of the radix sort: 11 bits, so 63-bit keys take 6 passes.
const DIGIT: u32 = 11;

/// Least-significant-digit radix sort of `keys`, returning the permutation that sorts them.
/// Stable, so equal keys keep index order. Passes whose digit is the same for every key are
/// skipped; the histograms of each pass are counted in parallel.
pub(crate) fn radix_sort(keys: &[u64]) -> Vec<u32> {
    let n = keys.len();
    let mut idx: Vec<u32> = (0..n as u32).collect();
    let mut tmp = vec![0u32; n];
    let buckets = 1usize << DIGIT;
    let mask = (buckets - 1) as u64;
    let mut shift = 0;
    while shift < 64 {
        let digit = |k: u64| ((k >> shift) & mask) as usize;
        // The histogram does not depend on the order of `idx`, so count from `keys`.
        let hist = keys
            .par_chunks(1 << 16)
            .map(|c| {
                let mut h = vec![0u32; buckets];
                for &k in c {
                    h[digit(k)] += 1;
                }
                h
            })
            .reduce(
                || vec![0u32; buckets],
                |mut a, b| {
                    a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
                    a
                },
            );
        if hist.iter().any(|&c| c as usize == n) {
            shift += DIGIT;
            continue;
        }
        let mut start = vec![0u32; buckets];
        let mut sum = 0;
        for (s, &h) in start.iter_mut().zip(&hist) {
            *s = sum;
            sum += h;
        }
        for &i in &idx {
            let d = digit(keys[i as usize]);
            tmp[start[d] as usize] = i;
            start[d] += 1;
        }
        std::mem::swap(&mut idx, &mut tmp);
        shift += DIGIT;
    }
    idx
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
