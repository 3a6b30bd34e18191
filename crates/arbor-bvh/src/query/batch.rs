//! Batch queries: many rays at once, in parallel over chunks of the slice with rayon, the
//! answers in input order. The trace command, the benchmark and the renderer's callers all
//! go through these, so a faster structure or layout speeds every one of them.

use rayon::prelude::*;

use super::{Query, TraversalStats};
use crate::{Hit, PreparedRay, Primitives, Ray};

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
