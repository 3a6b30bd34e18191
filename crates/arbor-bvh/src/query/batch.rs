//! Batch queries: many rays at once, in parallel over chunks of the slice with rayon, the
//! answers in input order. The trace command, the benchmark and the renderer's callers all
//! go through these, so a faster structure or layout speeds every one of them.

use rayon::prelude::*;

use super::{Query, TraversalStats};
use crate::builders::morton;
use crate::{Aabb, Hit, PreparedRay, Primitives, Ray, Vec3};

/// How to run a batch.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BatchOptions {
    /// Worker threads: `None` runs on the current rayon pool (all cores unless the caller
    /// installed a smaller pool); `Some(n)` starts a pool of `n` threads for the call.
    pub threads: Option<usize>,
    /// Count box and primitive tests into [`Batched::stats`] (a slower loop: time the other).
    pub count: bool,
}

impl BatchOptions {
    /// On `threads` threads.
    pub fn threads(threads: usize) -> Self {
        Self {
            threads: Some(threads),
            count: false,
        }
    }

    /// The same, counting box and primitive tests.
    pub fn counted(self) -> Self {
        Self {
            count: true,
            ..self
        }
    }
}

/// Why a batch could not run.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    #[error("a batch needs at least one thread")]
    NoThreads,
    #[error("cannot start {threads} worker threads: {source}")]
    Pool {
        threads: usize,
        source: rayon::ThreadPoolBuildError,
    },
}

/// The answers of a batch, one per ray in input order, and the work counted.
#[derive(Clone, Debug, PartialEq)]
pub struct Batched<T> {
    pub answers: Vec<T>,
    /// Zero unless [`BatchOptions::count`].
    pub stats: TraversalStats,
}

/// Rays per task at most: large enough that scheduling costs nothing, small enough that the
/// last tasks of a batch even out across threads.
const MAX_CHUNK: usize = 1024;

/// Closest hits of `rays`.
pub(super) fn closest_hits<P, Q>(
    query: &Q,
    prims: &P,
    rays: &[Ray],
    options: &BatchOptions,
) -> Result<Batched<Option<Hit>>, BatchError>
where
    P: Primitives + Sync + ?Sized,
    Q: Query<P> + ?Sized,
{
    run(rays, options, |ray, stats| {
        let r = PreparedRay::new(ray)?;
        let mut hit = r.no_hit();
        query
            .closest_hit_from(prims, &r, &mut hit, stats)
            .then(|| r.to_ray_units(hit))
    })
}

/// Whether each of `rays` hits anything (shadow rays).
pub(super) fn any_hits<P, Q>(
    query: &Q,
    prims: &P,
    rays: &[Ray],
    options: &BatchOptions,
) -> Result<Batched<bool>, BatchError>
where
    P: Primitives + Sync + ?Sized,
    Q: Query<P> + ?Sized,
{
    run(rays, options, |ray, stats| {
        PreparedRay::new(ray).is_some_and(|r| query.any_hit_from(prims, &r, &mut r.no_hit(), stats))
    })
}

/// The parallel loop every batch query shares, over rays or points.
pub(crate) fn run<I, T, F>(
    rays: &[I],
    options: &BatchOptions,
    one: F,
) -> Result<Batched<T>, BatchError>
where
    I: Sync,
    T: Send,
    F: Fn(&I, Option<&mut TraversalStats>) -> T + Sync,
{
    let work = || {
        // Small batches (brute force's samples) still spread over every thread.
        let chunk = (rays.len() / (8 * rayon::current_num_threads())).clamp(1, MAX_CHUNK);
        if !options.count {
            // Answers go straight into their place in the output: no per-task buffers.
            let mut answers = Vec::with_capacity(rays.len());
            rays.par_iter()
                .with_min_len(chunk)
                .map(|r| one(r, None))
                .collect_into_vec(&mut answers);
            return Batched {
                answers,
                stats: TraversalStats::default(),
            };
        }
        let parts: Vec<(Vec<T>, TraversalStats)> = rays
            .par_chunks(chunk)
            .map(|chunk| {
                let mut stats = TraversalStats::default();
                let answers = chunk.iter().map(|r| one(r, Some(&mut stats))).collect();
                (answers, stats)
            })
            .collect();
        let mut answers = Vec::with_capacity(rays.len());
        let mut stats = TraversalStats::default();
        for (a, s) in parts {
            answers.extend(a);
            stats += s;
        }
        Batched { answers, stats }
    };
    in_pool(options, work)
}

/// The parallel loop of point queries: points are visited along the Morton curve (Z-order),
/// in chunks that each thread walks in turn, so that neighbouring queries find the tree's
/// nodes in cache and each can start from what the one before it found (`state`, fresh for
/// every chunk); answers come back in input order. On the bunny, from 1.2 times its box,
/// visiting points in this order made closest points 1.45 times and winding numbers 1.7
/// times as fast as in random order (1 thread).
pub(crate) fn run_in_space_order<T, S, F>(
    points: &[Vec3],
    options: &BatchOptions,
    one: F,
) -> Result<Batched<T>, BatchError>
where
    T: Copy + Default + Send,
    S: Default,
    F: Fn(Vec3, &mut S) -> T + Sync,
{
    let work = || {
        let bounds = points
            .iter()
            .filter(|p| p.is_finite())
            .fold(Aabb::EMPTY, |b, &p| b.union_point(p));
        let codes: Vec<u64> = points
            .par_iter()
            .map(|&p| {
                if p.is_finite() {
                    morton::code(p, &bounds)
                } else {
                    u64::MAX
                }
            })
            .collect();
        let order = morton::radix_sort(&codes);
        let chunk = (points.len() / (8 * rayon::current_num_threads())).clamp(1, MAX_CHUNK);
        let parts: Vec<Vec<T>> = order
            .par_chunks(chunk)
            .map(|ids| {
                let mut state = S::default();
                ids.iter()
                    .map(|&i| one(points[i as usize], &mut state))
                    .collect()
            })
            .collect();
        let mut answers = vec![T::default(); points.len()];
        for (ids, part) in order.chunks(chunk).zip(parts) {
            for (&i, a) in ids.iter().zip(part) {
                answers[i as usize] = a;
            }
        }
        Batched {
            answers,
            stats: TraversalStats::default(),
        }
    };
    in_pool(options, work)
}

/// Run `work` on the pool `options` asks for.
fn in_pool<T: Send>(
    options: &BatchOptions,
    work: impl FnOnce() -> T + Send,
) -> Result<T, BatchError> {
    match options.threads {
        None => Ok(work()),
        Some(0) => Err(BatchError::NoThreads),
        Some(threads) => rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|source| BatchError::Pool { threads, source })
            .map(|pool| pool.install(work)),
    }
}
