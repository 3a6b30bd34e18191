//! Software prefetches: hints that memory will be read or written soon, for reads whose
//! address is known well before the read (a node pushed on the stack, the rays of a run a
//! few rays ahead). On other architectures they do nothing.

use crate::Ray;

/// Hint that the `bytes` from `p` (a multiple of 64, at most a few lines) will be read soon;
/// `p` may point anywhere (it is not dereferenced).
#[inline(always)]
pub(crate) fn prefetch_lines<T>(p: *const T, bytes: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let p = p as *const i8;
        for line in 0..bytes / 64 {
            // SAFETY: a prefetch never faults; the address is not dereferenced.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(64 * line)) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (p, bytes);
}

/// How many rays ahead of the one it traces a run of rays asks for the next rays and answers.
const RAYS_AHEAD: usize = 8;

/// Called by a loop over a run of rays before it traces ray `i`: asks for the lines of ray
/// `i + RAYS_AHEAD` and of its answer in `out` (past the end, the hint is harmless).
///
/// The rays of a large batch come from memory, not the cache (a million rays are 32 MB, their
/// closest hits 24 MB), and a ray's first use is its setup's first instruction, which the
/// traversal then waits on. perf, the bunny's primary rays, 1 thread, AVX2, bvh8: a sixth of
/// the run's samples sat on the load of the ray; asked for eight rays ahead, with the answers,
/// the run took 14 % fewer samples.
///
/// A hint called from each loop, not one helper that runs the loop with a closure: the
/// closure in the wide trees' SIMD entry points was compiled without their target features
/// (its lane operations out of line), and the AVX2 run took three times the instructions
/// (callgrind, the bunny, 2026-12-21).
#[inline(always)]
pub(crate) fn rays_ahead<A>(rays: &[Ray], out: *const A, i: usize) {
    prefetch_lines(rays.as_ptr().wrapping_add(i + RAYS_AHEAD), 64);
    prefetch_lines(out.wrapping_add(i + RAYS_AHEAD), 64);
}
