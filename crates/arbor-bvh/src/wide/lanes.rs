//! The few vector operations a wide node's box test needs, over N lanes: the scalar
//! reference (plain arrays, which tests compare against), SSE (4 lanes) and AVX2 (8 lanes,
//! also used by the AVX-512 entry points).
//!
//! Every operation rounds the same on every path: a multiply and a subtract are never fused
//! (except in `mul_sub`, which is fused on every path, the scalar one included), and
//! `max`/`min` with the scalar slab test's NaN rule (`x > acc ? x : acc`), which is what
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
    /// Bit `i` set where lane `i` of `self != o` and neither is NaN.
    fn ne_mask(self, o: Self) -> u32;
    /// The bits of each lane xor-ed with `o`'s.
    fn xor_bits(self, o: Self) -> Self;
    /// The bits of each lane or-ed with `o`'s.
    fn or_bits(self, o: Self) -> Self;
    fn add(self, o: Self) -> Self;
    /// `self * m - s` per lane, rounded once (fused): the packets' box test
    /// ([`super::packet`]), which bounds its rounding from the single rounding.
    fn mul_sub(self, m: Self, s: Self) -> Self;
    fn div(self, o: Self) -> Self;
    /// `|x|` per lane (the sign bit cleared).
    fn abs(self) -> Self;
    fn store(self, out: &mut [f32; N]);
    /// Bit `i` set where lane `i`'s sign bit is (-0 and NaNs with it included): of a lane
    /// mask ([`Lanes::le_lanes`]), the lanes set.
    fn sign_mask(self) -> u32;

    // Masks as lanes (all bits set where true, none elsewhere), for branch-free selects: the
    // closest-point search's leaf bounds ([`super::nearest`]). Lane by lane here; the four-
    // and eight-lane types that search runs on override them.

    /// All bits set in lane `i` where `self <= o` (not for NaN).
    #[inline(always)]
    fn le_lanes(self, o: Self) -> Self {
        Self::from_mask(self.le_mask(o))
    }
    /// All bits set in lane `i` where `self >= o` (not for NaN).
    #[inline(always)]
    fn ge_lanes(self, o: Self) -> Self {
        Self::from_mask(o.le_mask(self))
    }
    /// All bits set in the lanes that are NaN.
    #[inline(always)]
    fn nan_lanes(self) -> Self {
        Self::from_mask(!self.eq_mask(self) & ((1u64 << N) - 1) as u32)
    }
    /// The bits of each lane and-ed with `o`'s.
    #[inline(always)]
    fn and_bits(self, o: Self) -> Self {
        let (mut a, mut b) = ([0f32; N], [0f32; N]);
        self.store(&mut a);
        o.store(&mut b);
        Self::load(&std::array::from_fn(|i| {
            f32::from_bits(a[i].to_bits() & b[i].to_bits())
        }))
    }
    /// Of a lane mask `self`, `yes`'s lanes where it is set and `no`'s elsewhere.
    #[inline(always)]
    fn select(self, yes: Self, no: Self) -> Self {
        let (mut m, mut y, mut n) = ([0f32; N], [0f32; N], [0f32; N]);
        self.store(&mut m);
        yes.store(&mut y);
        no.store(&mut n);
        Self::load(&std::array::from_fn(|i| {
            if m[i].to_bits() != 0 {
                y[i]
            } else {
                n[i]
            }
        }))
    }
    /// The lane mask of bit mask `m`: all bits set in lane `i` where bit `i` is.
    #[inline(always)]
    fn from_mask(m: u32) -> Self {
        Self::load(&std::array::from_fn(|i| {
            f32::from_bits(if m >> i & 1 != 0 { !0 } else { 0 })
        }))
    }
    /// N rows of eight floats written as eight rows of N (`rows[r][i] = m[i][r]`): N rays'
    /// origins, directions, `tmin` and `tmax`, one row of lanes each, for a packet.
    #[inline(always)]
    fn transpose_rays(m: &[[f32; 8]; N], rows: &mut [[f32; N]; 8]) {
        for (i, ray) in m.iter().enumerate() {
            for (row, &x) in rows.iter_mut().zip(ray) {
                row[i] = x;
            }
        }
    }
    /// The largest of the lanes in `mask` (not empty), of lanes that are numbers.
    #[inline(always)]
    fn masked_max(self, mask: u32) -> f32 {
        -Self::splat(0.0).sub(self).masked_min(mask)
    }
    /// The least of the lanes in `mask` (not empty), as a fold of `min` would find it (of
    /// lanes that are numbers; a NaN lane may be taken or not).
    #[inline(always)]
    fn masked_min(self, mask: u32) -> f32 {
        let mut lanes = [0f32; N];
        self.store(&mut lanes);
        let (mut m, mut least) = (mask, f32::INFINITY);
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            least = least.min(lanes[i]);
        }
        least
    }
}

/// `+ - * /` for a lanes type, as its [`Lanes`] methods (for formulas that read better with
/// operators: the closest-point search's, [`super::nearest`]).
macro_rules! operators {
    ($t:ty, $n:expr $(, $g:tt)?) => {
        operators!(@one $t, $n, Add, add $(, $g)?);
        operators!(@one $t, $n, Sub, sub $(, $g)?);
        operators!(@one $t, $n, Mul, mul $(, $g)?);
        operators!(@one $t, $n, Div, div $(, $g)?);
    };
    (@one $t:ty, $n:expr, $trait:ident, $method:ident) => {
        impl std::ops::$trait for $t {
            type Output = $t;
            #[inline(always)]
            fn $method(self, o: $t) -> $t {
                <$t as Lanes<$n>>::$method(self, o)
            }
        }
    };
    (@one $t:ty, $n:expr, $trait:ident, $method:ident, generic) => {
        impl<const N: usize> std::ops::$trait for $t {
            type Output = $t;
            #[inline(always)]
            fn $method(self, o: $t) -> $t {
                <$t as Lanes<$n>>::$method(self, o)
            }
        }
    };
}

/// The scalar reference: one lane at a time.
#[derive(Clone, Copy)]
pub(crate) struct Scalar<const N: usize>([f32; N]);

operators!(Scalar<N>, N, generic);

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
    fn ne_mask(self, o: Self) -> u32 {
        use std::cmp::Ordering::{Greater, Less};
        let ne = |a: f32, b: f32| matches!(a.partial_cmp(&b), Some(Less | Greater));
        (0..N).fold(0, |m, i| m | ((ne(self.0[i], o.0[i]) as u32) << i))
    }
    #[inline(always)]
    fn xor_bits(self, o: Self) -> Self {
        Scalar(std::array::from_fn(|i| {
            f32::from_bits(self.0[i].to_bits() ^ o.0[i].to_bits())
        }))
    }
    #[inline(always)]
    fn or_bits(self, o: Self) -> Self {
        Scalar(std::array::from_fn(|i| {
            f32::from_bits(self.0[i].to_bits() | o.0[i].to_bits())
        }))
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Scalar(std::array::from_fn(|i| self.0[i] + o.0[i]))
    }
    #[inline(always)]
    fn mul_sub(self, m: Self, s: Self) -> Self {
        Scalar(std::array::from_fn(|i| self.0[i].mul_add(m.0[i], -s.0[i])))
    }
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        Scalar(std::array::from_fn(|i| self.0[i] / o.0[i]))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Scalar(self.0.map(f32::abs))
    }
    #[inline(always)]
    fn store(self, out: &mut [f32; N]) {
        *out = self.0;
    }
    #[inline(always)]
    fn sign_mask(self) -> u32 {
        (0..N).fold(0, |m, i| m | (self.0[i].to_bits() >> 31) << i)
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

    operators!(Sse, 4);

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
        fn ne_mask(self, o: Self) -> u32 {
            // Ordered and not equal: `cmpneq` is true for NaN, so the ordered mask is and-ed in.
            unsafe {
                _mm_movemask_ps(_mm_and_ps(
                    _mm_cmpneq_ps(self.0, o.0),
                    _mm_cmpord_ps(self.0, o.0),
                )) as u32
            }
        }
        #[inline(always)]
        fn xor_bits(self, o: Self) -> Self {
            Sse(unsafe { _mm_xor_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn or_bits(self, o: Self) -> Self {
            Sse(unsafe { _mm_or_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            Sse(unsafe { _mm_add_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn mul_sub(self, m: Self, s: Self) -> Self {
            // SSE4.1 has no fused multiply; nothing traced on SSE lanes calls this, and the
            // scalar reference keeps it exact if anything does.
            let [mut a, mut b, mut c] = [[0f32; 4]; 3];
            self.store(&mut a);
            m.store(&mut b);
            s.store(&mut c);
            let f = super::Scalar(a).mul_sub(super::Scalar(b), super::Scalar(c));
            Sse::load(&f.0)
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            Sse(unsafe { _mm_div_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn abs(self) -> Self {
            Sse(unsafe { _mm_andnot_ps(_mm_set1_ps(-0.0), self.0) })
        }
        #[inline(always)]
        fn store(self, out: &mut [f32; 4]) {
            unsafe { _mm_storeu_ps(out.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn sign_mask(self) -> u32 {
            unsafe { _mm_movemask_ps(self.0) as u32 }
        }
        // The lane masks with SSE2 alone: the closest-point search uses them in code compiled
        // for the x86-64 baseline.
        #[inline(always)]
        fn le_lanes(self, o: Self) -> Self {
            Sse(unsafe { _mm_cmple_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn ge_lanes(self, o: Self) -> Self {
            Sse(unsafe { _mm_cmpge_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn nan_lanes(self) -> Self {
            Sse(unsafe { _mm_cmpunord_ps(self.0, self.0) })
        }
        #[inline(always)]
        fn and_bits(self, o: Self) -> Self {
            Sse(unsafe { _mm_and_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn select(self, yes: Self, no: Self) -> Self {
            Sse(unsafe { _mm_or_ps(_mm_and_ps(self.0, yes.0), _mm_andnot_ps(self.0, no.0)) })
        }
    }

    /// Eight lanes in an AVX register. Only used inside functions compiled with AVX2 and
    /// FMA, which the caller checks the machine has before calling them.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx2(__m256);

    operators!(Avx2, 8);

    // SAFETY (all the blocks below): these are reached only from `#[target_feature(enable =
    // "avx2,fma")]` functions that run after `is_x86_feature_detected!` said yes to both; loads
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
        fn ne_mask(self, o: Self) -> u32 {
            unsafe { _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_NEQ_OQ>(self.0, o.0)) as u32 }
        }
        #[inline(always)]
        fn xor_bits(self, o: Self) -> Self {
            Avx2(unsafe { _mm256_xor_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn or_bits(self, o: Self) -> Self {
            Avx2(unsafe { _mm256_or_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            Avx2(unsafe { _mm256_add_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn mul_sub(self, m: Self, s: Self) -> Self {
            // FMA comes with AVX2 here: `Isa::Avx2` is available only where both are.
            Avx2(unsafe { _mm256_fmsub_ps(self.0, m.0, s.0) })
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            Avx2(unsafe { _mm256_div_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn abs(self) -> Self {
            Avx2(unsafe { _mm256_andnot_ps(_mm256_set1_ps(-0.0), self.0) })
        }
        #[inline(always)]
        fn store(self, out: &mut [f32; 8]) {
            unsafe { _mm256_storeu_ps(out.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn sign_mask(self) -> u32 {
            unsafe { _mm256_movemask_ps(self.0) as u32 }
        }
        #[inline(always)]
        fn masked_min(self, mask: u32) -> f32 {
            Avx2::least(self.outside_to_inf(mask))
        }
        #[inline(always)]
        fn le_lanes(self, o: Self) -> Self {
            Avx2(unsafe { _mm256_cmp_ps::<_CMP_LE_OS>(self.0, o.0) })
        }
        #[inline(always)]
        fn ge_lanes(self, o: Self) -> Self {
            Avx2(unsafe { _mm256_cmp_ps::<_CMP_GE_OS>(self.0, o.0) })
        }
        #[inline(always)]
        fn nan_lanes(self) -> Self {
            Avx2(unsafe { _mm256_cmp_ps::<_CMP_UNORD_Q>(self.0, self.0) })
        }
        #[inline(always)]
        fn and_bits(self, o: Self) -> Self {
            Avx2(unsafe { _mm256_and_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn select(self, yes: Self, no: Self) -> Self {
            Avx2(unsafe { _mm256_blendv_ps(no.0, yes.0, self.0) })
        }
        #[inline(always)]
        fn transpose_rays(m: &[[f32; 8]; 8], rows: &mut [[f32; 8]; 8]) {
            let t = Avx2::transpose(Avx2::rows(m));
            for (row, v) in rows.iter_mut().zip(t) {
                v.store(row);
            }
        }
    }

    impl Avx2 {
        /// Four floats in the lower lanes and four in the upper.
        #[inline(always)]
        pub(crate) fn load_halves(lo: &[f32; 4], hi: &[f32; 4]) -> Self {
            Avx2(unsafe { _mm256_loadu2_m128(hi.as_ptr(), lo.as_ptr()) })
        }

        /// The lanes not in `mask` (its low 8 bits) replaced by infinity.
        #[inline(always)]
        pub(super) fn outside_to_inf(self, mask: u32) -> Self {
            unsafe {
                let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
                let m = _mm256_and_si256(_mm256_set1_epi32(mask as i32), bits);
                let inside = _mm256_castsi256_ps(_mm256_cmpeq_epi32(m, bits));
                Avx2(_mm256_blendv_ps(
                    _mm256_set1_ps(f32::INFINITY),
                    self.0,
                    inside,
                ))
            }
        }

        /// The first eight rows of `m` (at least eight), loaded (a plain function, not an
        /// `array::from_fn` closure, so that the loads inline with the caller's ISA).
        #[inline(always)]
        pub(super) fn rows(m: &[[f32; 8]]) -> [Avx2; 8] {
            [
                Avx2::load(&m[0]),
                Avx2::load(&m[1]),
                Avx2::load(&m[2]),
                Avx2::load(&m[3]),
                Avx2::load(&m[4]),
                Avx2::load(&m[5]),
                Avx2::load(&m[6]),
                Avx2::load(&m[7]),
            ]
        }

        /// An 8 x 8 transpose (`out[r]` lane `i` = `m[i]` lane `r`), in three rounds of
        /// shuffles: pairs of rows interleaved, then pairs of pairs, then the halves swapped.
        #[inline(always)]
        pub(super) fn transpose(m: [Avx2; 8]) -> [Avx2; 8] {
            let [r0, r1, r2, r3, r4, r5, r6, r7] = [
                m[0].0, m[1].0, m[2].0, m[3].0, m[4].0, m[5].0, m[6].0, m[7].0,
            ];
            unsafe {
                let (t0, t1) = (_mm256_unpacklo_ps(r0, r1), _mm256_unpackhi_ps(r0, r1));
                let (t2, t3) = (_mm256_unpacklo_ps(r2, r3), _mm256_unpackhi_ps(r2, r3));
                let (t4, t5) = (_mm256_unpacklo_ps(r4, r5), _mm256_unpackhi_ps(r4, r5));
                let (t6, t7) = (_mm256_unpacklo_ps(r6, r7), _mm256_unpackhi_ps(r6, r7));
                // Lanes 0 to 3 of four rays in each half: (0, 4), (1, 5), (2, 6), (3, 7).
                let s0 = _mm256_shuffle_ps::<0x44>(t0, t2);
                let s1 = _mm256_shuffle_ps::<0xee>(t0, t2);
                let s2 = _mm256_shuffle_ps::<0x44>(t1, t3);
                let s3 = _mm256_shuffle_ps::<0xee>(t1, t3);
                let s4 = _mm256_shuffle_ps::<0x44>(t4, t6);
                let s5 = _mm256_shuffle_ps::<0xee>(t4, t6);
                let s6 = _mm256_shuffle_ps::<0x44>(t5, t7);
                let s7 = _mm256_shuffle_ps::<0xee>(t5, t7);
                [
                    Avx2(_mm256_permute2f128_ps::<0x20>(s0, s4)),
                    Avx2(_mm256_permute2f128_ps::<0x20>(s1, s5)),
                    Avx2(_mm256_permute2f128_ps::<0x20>(s2, s6)),
                    Avx2(_mm256_permute2f128_ps::<0x20>(s3, s7)),
                    Avx2(_mm256_permute2f128_ps::<0x31>(s0, s4)),
                    Avx2(_mm256_permute2f128_ps::<0x31>(s1, s5)),
                    Avx2(_mm256_permute2f128_ps::<0x31>(s2, s6)),
                    Avx2(_mm256_permute2f128_ps::<0x31>(s3, s7)),
                ]
            }
        }

        /// The least lane (of numbers: no lane is NaN where this is used), in three steps
        /// of halving, not a loop over the lanes.
        #[inline(always)]
        pub(super) fn least(self) -> f32 {
            unsafe {
                let v = self.0;
                let h = _mm_min_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps::<1>(v));
                let h = _mm_min_ps(h, _mm_movehl_ps(h, h));
                let h = _mm_min_ss(h, _mm_shuffle_ps::<1>(h, h));
                _mm_cvtss_f32(h)
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use x86_wide::{Avx2Pair, Avx512};

/// Sixteen lanes, for packets of sixteen rays ([`super::packet`]): one AVX-512 register, or
/// two AVX2 registers on a machine without AVX-512. The same operations round the same.
#[cfg(target_arch = "x86_64")]
mod x86_wide {
    use std::arch::x86_64::*;

    use super::{Avx2, Lanes};

    /// Sixteen lanes in an AVX-512 register. Only used inside functions compiled with
    /// AVX-512F, which the caller checks the machine has before calling them.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx512(__m512);

    // SAFETY (all the blocks below): reached only from `#[target_feature(enable = "avx512f")]`
    // functions that run after `is_x86_feature_detected!("avx512f")` said yes; loads and
    // stores take references to arrays of exactly sixteen floats (unaligned forms).
    impl Lanes<16> for Avx512 {
        #[inline(always)]
        fn load(v: &[f32; 16]) -> Self {
            Avx512(unsafe { _mm512_loadu_ps(v.as_ptr()) })
        }
        #[inline(always)]
        fn splat(x: f32) -> Self {
            Avx512(unsafe { _mm512_set1_ps(x) })
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            Avx512(unsafe { _mm512_sub_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            Avx512(unsafe { _mm512_mul_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn max_nan(self, o: Self) -> Self {
            // vmaxps(a, b) = a > b ? a : b, as in SSE and AVX.
            Avx512(unsafe { _mm512_max_ps(o.0, self.0) })
        }
        #[inline(always)]
        fn min_nan(self, o: Self) -> Self {
            Avx512(unsafe { _mm512_min_ps(o.0, self.0) })
        }
        #[inline(always)]
        fn le_mask(self, o: Self) -> u32 {
            unsafe { _mm512_cmp_ps_mask::<_CMP_LE_OQ>(self.0, o.0) as u32 }
        }
        #[inline(always)]
        fn lt_mask(self, o: Self) -> u32 {
            unsafe { _mm512_cmp_ps_mask::<_CMP_LT_OQ>(self.0, o.0) as u32 }
        }
        #[inline(always)]
        fn eq_mask(self, o: Self) -> u32 {
            unsafe { _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(self.0, o.0) as u32 }
        }
        #[inline(always)]
        fn ne_mask(self, o: Self) -> u32 {
            unsafe { _mm512_cmp_ps_mask::<_CMP_NEQ_OQ>(self.0, o.0) as u32 }
        }
        #[inline(always)]
        fn xor_bits(self, o: Self) -> Self {
            // Integer xor: `_mm512_xor_ps` needs AVX-512DQ.
            Avx512(unsafe {
                _mm512_castsi512_ps(_mm512_xor_si512(
                    _mm512_castps_si512(self.0),
                    _mm512_castps_si512(o.0),
                ))
            })
        }
        #[inline(always)]
        fn or_bits(self, o: Self) -> Self {
            Avx512(unsafe {
                _mm512_castsi512_ps(_mm512_or_si512(
                    _mm512_castps_si512(self.0),
                    _mm512_castps_si512(o.0),
                ))
            })
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            Avx512(unsafe { _mm512_add_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn mul_sub(self, m: Self, s: Self) -> Self {
            Avx512(unsafe { _mm512_fmsub_ps(self.0, m.0, s.0) })
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            Avx512(unsafe { _mm512_div_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn abs(self) -> Self {
            Avx512(unsafe { _mm512_abs_ps(self.0) })
        }
        #[inline(always)]
        fn store(self, out: &mut [f32; 16]) {
            unsafe { _mm512_storeu_ps(out.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn masked_min(self, mask: u32) -> f32 {
            unsafe { _mm512_mask_reduce_min_ps(mask as __mmask16, self.0) }
        }
        #[inline(always)]
        fn sign_mask(self) -> u32 {
            // The sign bit set is a negative integer (AVX-512F; `movepi32_mask` needs DQ).
            unsafe {
                _mm512_cmplt_epi32_mask(_mm512_castps_si512(self.0), _mm512_setzero_si512()) as u32
            }
        }
    }

    /// Sixteen lanes as two AVX2 registers: low lanes 0 to 7, high 8 to 15.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx2Pair(Avx2, Avx2);

    impl Avx2Pair {
        #[inline(always)]
        fn halves(v: &[f32; 16]) -> (&[f32; 8], &[f32; 8]) {
            let (lo, hi) = v.split_at(8);
            (
                lo.try_into().expect("8 of 16"),
                hi.try_into().expect("8 of 16"),
            )
        }
    }

    macro_rules! both {
        ($self:ident, $o:ident, $op:ident) => {
            Avx2Pair($self.0.$op($o.0), $self.1.$op($o.1))
        };
    }
    macro_rules! mask {
        ($self:ident, $o:ident, $op:ident) => {
            $self.0.$op($o.0) | $self.1.$op($o.1) << 8
        };
    }

    impl Lanes<16> for Avx2Pair {
        #[inline(always)]
        fn load(v: &[f32; 16]) -> Self {
            let (lo, hi) = Self::halves(v);
            Avx2Pair(Avx2::load(lo), Avx2::load(hi))
        }
        #[inline(always)]
        fn splat(x: f32) -> Self {
            let h = Avx2::splat(x);
            Avx2Pair(h, h)
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            both!(self, o, sub)
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            both!(self, o, mul)
        }
        #[inline(always)]
        fn max_nan(self, o: Self) -> Self {
            both!(self, o, max_nan)
        }
        #[inline(always)]
        fn min_nan(self, o: Self) -> Self {
            both!(self, o, min_nan)
        }
        #[inline(always)]
        fn le_mask(self, o: Self) -> u32 {
            mask!(self, o, le_mask)
        }
        #[inline(always)]
        fn lt_mask(self, o: Self) -> u32 {
            mask!(self, o, lt_mask)
        }
        #[inline(always)]
        fn eq_mask(self, o: Self) -> u32 {
            mask!(self, o, eq_mask)
        }
        #[inline(always)]
        fn ne_mask(self, o: Self) -> u32 {
            mask!(self, o, ne_mask)
        }
        #[inline(always)]
        fn xor_bits(self, o: Self) -> Self {
            both!(self, o, xor_bits)
        }
        #[inline(always)]
        fn or_bits(self, o: Self) -> Self {
            both!(self, o, or_bits)
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            both!(self, o, add)
        }
        #[inline(always)]
        fn mul_sub(self, m: Self, s: Self) -> Self {
            Avx2Pair(self.0.mul_sub(m.0, s.0), self.1.mul_sub(m.1, s.1))
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            both!(self, o, div)
        }
        #[inline(always)]
        fn abs(self) -> Self {
            Avx2Pair(self.0.abs(), self.1.abs())
        }
        #[inline(always)]
        fn store(self, out: &mut [f32; 16]) {
            let (lo, hi) = out.split_at_mut(8);
            self.0.store(lo.try_into().expect("8 of 16"));
            self.1.store(hi.try_into().expect("8 of 16"));
        }
        #[inline(always)]
        fn sign_mask(self) -> u32 {
            self.0.sign_mask() | self.1.sign_mask() << 8
        }
        #[inline(always)]
        fn masked_min(self, mask: u32) -> f32 {
            let (lo, hi) = (
                self.0.outside_to_inf(mask),
                self.1.outside_to_inf(mask >> 8),
            );
            lo.min_nan(hi).least()
        }
        #[inline(always)]
        fn transpose_rays(m: &[[f32; 8]; 16], rows: &mut [[f32; 16]; 8]) {
            let (a, b) = m.split_at(8);
            let lo = Avx2::transpose(Avx2::rows(a));
            let hi = Avx2::transpose(Avx2::rows(b));
            for r in 0..8 {
                Avx2Pair(lo[r], hi[r]).store(&mut rows[r]);
            }
        }
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use crate::SplitMix64;

    /// The bits of `N` lanes.
    fn bits<const N: usize, L: Lanes<N>>(v: L) -> [u32; N] {
        let mut out = [0f32; N];
        v.store(&mut out);
        out.map(f32::to_bits)
    }

    /// The lane masks and selects of the SSE and AVX2 lanes against the scalar reference's,
    /// bit for bit, with NaNs, infinities and zeros of both signs among the values.
    #[test]
    fn lane_masks_and_selects_are_the_scalar_ones() {
        let mut rng = SplitMix64::new(11);
        let avx2 = std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma");
        for _ in 0..10_000 {
            let mut value = || match rng.next_u64() % 6 {
                0 => 0.0,
                1 => -0.0,
                2 => f32::NAN,
                3 => f32::INFINITY,
                _ => (rng.next_f32() - 0.5) * 4.0,
            };
            let (a, b, c): ([f32; 8], [f32; 8], [f32; 8]) = (
                std::array::from_fn(|_| value()),
                std::array::from_fn(|_| value()),
                std::array::from_fn(|_| value()),
            );
            let (sa, sb, sc) = (Scalar(a), Scalar(b), Scalar(c));
            let want = [
                bits(sa.le_lanes(sb)),
                bits(sa.ge_lanes(sb)),
                bits(sa.nan_lanes()),
                bits(sa.le_lanes(sb).and_bits(sa.ge_lanes(sc))),
                bits(sa.le_lanes(sc).select(sb, sc)),
            ];
            if avx2 {
                // SAFETY: the machine has AVX2 and FMA, just checked.
                let got = unsafe { avx2_masks(a, b, c) };
                assert_eq!(got, want, "{a:?} {b:?} {c:?}");
            }
            let (xa, xb, xc) = (
                Sse::load(&first_half(a)),
                Sse::load(&first_half(b)),
                Sse::load(&first_half(c)),
            );
            let got = [
                bits(xa.le_lanes(xb)),
                bits(xa.ge_lanes(xb)),
                bits(xa.nan_lanes()),
                bits(xa.le_lanes(xb).and_bits(xa.ge_lanes(xc))),
                bits(xa.le_lanes(xc).select(xb, xc)),
            ];
            assert_eq!(got, want.map(first_half), "{a:?} {b:?} {c:?}");
        }
    }

    /// The first four of eight lanes.
    fn first_half<T: Copy + std::fmt::Debug>(v: [T; 8]) -> [T; 4] {
        v[..4].try_into().unwrap()
    }

    /// # Safety
    /// The machine must have AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    unsafe fn avx2_masks(a: [f32; 8], b: [f32; 8], c: [f32; 8]) -> [[u32; 8]; 5] {
        let (a, b, c) = (Avx2::load(&a), Avx2::load(&b), Avx2::load(&c));
        [
            bits(a.le_lanes(b)),
            bits(a.ge_lanes(b)),
            bits(a.nan_lanes()),
            bits(a.le_lanes(b).and_bits(a.ge_lanes(c))),
            bits(a.le_lanes(c).select(b, c)),
        ]
    }

    /// `masked_min` of the AVX2 and AVX2-pair lanes against the scalar fold, on masks of
    /// every size, with zeros of both signs and infinities among the values; and their
    /// transposes of rays against the scalar loops.
    #[test]
    fn the_masked_minimum_and_the_transpose_are_the_scalar_ones() {
        if !(std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma"))
        {
            eprintln!("skipped: this machine has no AVX2 and FMA");
            return;
        }
        let mut rng = SplitMix64::new(3);
        for _ in 0..10_000 {
            let v: [f32; 16] = std::array::from_fn(|_| match rng.next_u64() % 5 {
                0 => 0.0,
                1 => f32::INFINITY,
                _ => (rng.next_f32() - 0.5) * 100.0,
            });
            let mask = (rng.next_u64() as u32 & 0xffff).max(1);
            let want = Scalar(v).masked_min(mask);
            let pair = Avx2Pair::load(&v).masked_min(mask);
            assert_eq!(pair, want, "{v:?} {mask:#x}");
            let m: [[f32; 8]; 16] =
                std::array::from_fn(|i| std::array::from_fn(|r| v[(i + r) % 16] + r as f32));
            let (mut want, mut got) = ([[0f32; 16]; 8], [[0f32; 16]; 8]);
            Scalar::<16>::transpose_rays(&m, &mut want);
            Avx2Pair::transpose_rays(&m, &mut got);
            assert_eq!(got, want);
            let m8: [[f32; 8]; 8] = m[..8].try_into().unwrap();
            let (mut want, mut got) = ([[0f32; 8]; 8], [[0f32; 8]; 8]);
            Scalar::<8>::transpose_rays(&m8, &mut want);
            Avx2::transpose_rays(&m8, &mut got);
            assert_eq!(got, want);
            if mask & 0xff != 0 {
                let lo: [f32; 8] = v[..8].try_into().unwrap();
                let want = Scalar(lo).masked_min(mask & 0xff);
                assert_eq!(
                    Avx2::load(&lo).masked_min(mask & 0xff),
                    want,
                    "{lo:?} {mask:#x}"
                );
            }
        }
    }
}
