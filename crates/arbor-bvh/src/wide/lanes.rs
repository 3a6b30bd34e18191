//! The few vector operations a wide node's box test needs, over N lanes: the scalar
//! reference (plain arrays, which tests compare against), SSE (4 lanes) and AVX2 (8 lanes,
//! also used by the AVX-512 entry points).
//!
//! Every operation rounds the same on every path: a multiply and a subtract, never fused,
//! and `max`/`min` with the scalar slab test's NaN rule (`x > acc ? x : acc`), which is what
//! `maxps(x, acc)` / `minps(x, acc)` compute. So every path visits the same children; the
//! node test built from them is conservative ([`super::traverse`]), so the answers stay
//! exactly those of brute force.

/// N lanes of `f32`, and a mask of the lanes where a comparison held.
pub(crate) trait Lanes<const N: usize>: Copy {
    fn load(v: &[f32; N]) -> Self;
    fn splat(x: f32) -> Self;
    fn sub(self, o: Self) -> Self;
    fn mul(self, o: Self) -> Self;
    /// `if x > self { x } else { self }` per lane, for `x = o` (NaN in `o` keeps `self`).
    fn max_nan(self, o: Self) -> Self;
    /// `if x < self { x } else { self }` per lane, for `x = o`.
    fn min_nan(self, o: Self) -> Self;
    /// Bit `i` set where lane `i` of `self <= o`.
    fn le_mask(self, o: Self) -> u32;
    /// Bit `i` set where lane `i` of `self < o` (false for NaN, as in scalar code).
    fn lt_mask(self, o: Self) -> u32;
    /// Bit `i` set where lane `i` of `self == o` (false for NaN).
    fn eq_mask(self, o: Self) -> u32;
    fn add(self, o: Self) -> Self;
    fn store(self, out: &mut [f32; N]);
}

/// The scalar reference: one lane at a time.
#[derive(Clone, Copy)]
pub(crate) struct Scalar<const N: usize>([f32; N]);

impl<const N: usize> Lanes<N> for Scalar<N> {
    #[inline(always)]
    fn load(v: &[f32; N]) -> Self {
        Scalar(*v)
    }
    #[inline(always)]
    fn splat(x: f32) -> Self {
        Scalar([x; N])
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Scalar(std::array::from_fn(|i| self.0[i] - o.0[i]))
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Scalar(std::array::from_fn(|i| self.0[i] * o.0[i]))
    }
    #[inline(always)]
    fn max_nan(self, o: Self) -> Self {
        Scalar(std::array::from_fn(|i| {
            if o.0[i] > self.0[i] {
                o.0[i]
            } else {
                self.0[i]
            }
        }))
    }
    #[inline(always)]
    fn min_nan(self, o: Self) -> Self {
        Scalar(std::array::from_fn(|i| {
            if o.0[i] < self.0[i] {
                o.0[i]
            } else {
                self.0[i]
            }
        }))
    }
    #[inline(always)]
    fn le_mask(self, o: Self) -> u32 {
        (0..N).fold(0, |m, i| m | (((self.0[i] <= o.0[i]) as u32) << i))
    }
    #[inline(always)]
    fn lt_mask(self, o: Self) -> u32 {
        (0..N).fold(0, |m, i| m | (((self.0[i] < o.0[i]) as u32) << i))
    }
    #[inline(always)]
    fn eq_mask(self, o: Self) -> u32 {
        (0..N).fold(0, |m, i| m | (((self.0[i] == o.0[i]) as u32) << i))
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Scalar(std::array::from_fn(|i| self.0[i] + o.0[i]))
    }
    #[inline(always)]
    fn store(self, out: &mut [f32; N]) {
        *out = self.0;
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use x86::{Avx2, Sse};

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    use super::Lanes;

    /// Four lanes in an SSE register. Only used inside functions compiled with SSE4.1.
    #[derive(Clone, Copy)]
    pub(crate) struct Sse(__m128);

    // SAFETY (all the blocks below): SSE and SSE2 are part of x86-64, so these intrinsics are
    // available on every machine this code is compiled for; the loads and stores take
    // references to arrays of exactly four floats (unaligned forms).
    impl Lanes<4> for Sse {
        #[inline(always)]
        fn load(v: &[f32; 4]) -> Self {
            Sse(unsafe { _mm_loadu_ps(v.as_ptr()) })
        }
        #[inline(always)]
        fn splat(x: f32) -> Self {
            Sse(unsafe { _mm_set1_ps(x) })
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            Sse(unsafe { _mm_sub_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            Sse(unsafe { _mm_mul_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn max_nan(self, o: Self) -> Self {
            // maxps(a, b) = a > b ? a : b, so NaN in `o` gives `self`.
            Sse(unsafe { _mm_max_ps(o.0, self.0) })
        }
        #[inline(always)]
        fn min_nan(self, o: Self) -> Self {
            Sse(unsafe { _mm_min_ps(o.0, self.0) })
        }
        #[inline(always)]
        fn le_mask(self, o: Self) -> u32 {
            unsafe { _mm_movemask_ps(_mm_cmple_ps(self.0, o.0)) as u32 }
        }
        #[inline(always)]
        fn lt_mask(self, o: Self) -> u32 {
            unsafe { _mm_movemask_ps(_mm_cmplt_ps(self.0, o.0)) as u32 }
        }
        #[inline(always)]
        fn eq_mask(self, o: Self) -> u32 {
            unsafe { _mm_movemask_ps(_mm_cmpeq_ps(self.0, o.0)) as u32 }
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            Sse(unsafe { _mm_add_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn store(self, out: &mut [f32; 4]) {
            unsafe { _mm_storeu_ps(out.as_mut_ptr(), self.0) }
        }
    }

    /// Eight lanes in an AVX register. Only used inside functions compiled with AVX2, which
    /// the caller checks the machine has before calling them.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx2(__m256);

    // SAFETY (all the blocks below): these are reached only from `#[target_feature(enable =
    // "avx2")]` functions that run after `is_x86_feature_detected!("avx2")` said yes; loads
    // and stores take references to arrays of exactly eight floats (unaligned forms).
    impl Lanes<8> for Avx2 {
        #[inline(always)]
        fn load(v: &[f32; 8]) -> Self {
            Avx2(unsafe { _mm256_loadu_ps(v.as_ptr()) })
        }
        #[inline(always)]
        fn splat(x: f32) -> Self {
            Avx2(unsafe { _mm256_set1_ps(x) })
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            Avx2(unsafe { _mm256_sub_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            Avx2(unsafe { _mm256_mul_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn max_nan(self, o: Self) -> Self {
            Avx2(unsafe { _mm256_max_ps(o.0, self.0) })
        }
        #[inline(always)]
        fn min_nan(self, o: Self) -> Self {
            Avx2(unsafe { _mm256_min_ps(o.0, self.0) })
        }
        #[inline(always)]
        fn le_mask(self, o: Self) -> u32 {
            unsafe { _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(self.0, o.0)) as u32 }
        }
        #[inline(always)]
        fn lt_mask(self, o: Self) -> u32 {
            unsafe { _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(self.0, o.0)) as u32 }
        }
        #[inline(always)]
        fn eq_mask(self, o: Self) -> u32 {
            unsafe { _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_EQ_OQ>(self.0, o.0)) as u32 }
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            Avx2(unsafe { _mm256_add_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn store(self, out: &mut [f32; 8]) {
            unsafe { _mm256_storeu_ps(out.as_mut_ptr(), self.0) }
        }
    }
}
