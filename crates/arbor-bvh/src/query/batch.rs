//! Batch queries: many rays at once, in parallel over chunks of the slice with rayon, the
//! answers in input order. The trace command, the benchmark and the renderer's callers all
//! go through these, so a faster structure or layout speeds every one of them.

use rayon::prelude::*;

use super::{Query, TraversalStats};
use crate::{Aabb, Hit, PreparedRay, Primitives, Ray, Vec3};

/// How to run a batch.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BatchOptions {
    /// Worker threads: `None` runs on the current rayon pool (all cores unless the caller
    /// installed a smaller pool); `Some(n)` runs on a pool of `n` threads (started at the first call that asks
    /// for that many, then kept).
    pub threads: Option<usize>,
    /// Count box and primitive tests into [`Batched::stats`] (a slower loop: time the other).
    pub count: bool,
    /// Rays a packet: 0 or 1 traces single rays; 8 or 16 says the rays are coherent, in
    /// consecutive groups of that many (a 4 x 4 tile of camera rays, say), which a structure
    /// with a packet path ([`Query::closest_hits_packed_into`]) traces together. The answers
    /// are the same either way. Counted batches trace single rays.
    pub packet: usize,
    /// With packets: 0 when the rays come in packet order already (each run of `packet`
    /// rays travels together); `W` when they are the pixels of an image `W` wide, row-major
    /// (camera rays as they are usually made). The batch then gathers them into tiles of
    /// 4 x 4 pixels (packets of 16) or 4 x 2 (packets of 8), so that each packet's rays are
    /// neighbours, and returns the answers in input order.
    pub image_width: usize,
}

impl BatchOptions {
    /// On `threads` threads.
    pub fn threads(threads: usize) -> Self {
        Self {
            threads: Some(threads),
            ..Self::default()
        }
    }

    /// The same, with the rays traced in packets of `packet` (see [`BatchOptions::packet`]).
    pub fn packets(self, packet: usize) -> Self {
        Self { packet, ..self }
    }

    /// The same, for camera rays of an image `width` pixels wide, row-major, traced in tiles
    /// (see [`BatchOptions::image_width`]).
    pub fn image(self, width: usize) -> Self {
        Self {
            image_width: width,
            ..self
        }
    }

    /// The same, counting box and primitive tests.
    pub fn counted(self) -> Self {
        Self {
            count: true,
            ..self
        }
    }

    /// Run `work` on the pool these options ask for (the current one for `threads: None`),
    /// so that a caller's own parallel work around a batch (making its rays, unpacking its
    /// answers) runs on the same threads as the batch. A batch inside `work` with
    /// `threads: None` then runs on that pool.
    pub fn install<T: Send>(&self, work: impl FnOnce() -> T + Send) -> Result<T, BatchError> {
        in_pool(self, work)
    }
}

/// Why a batch could not run.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    #[error("a batch needs at least one thread")]
    NoThreads,
    #[error("packets of {0} rays: a packet holds 1, 8 or 16 (0 also means single rays)")]
    PacketSize(usize),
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
    if !options.count {
        if packed(options)? {
            return run_packets(rays, options, None, |r, out| {
                query.closest_hits_packed_into(prims, r, out, options.packet)
            });
        }
        return run_runs(rays, options, None, |r, out| {
            query.closest_hits_into(prims, r, out)
        });
    }
    run(rays, options, |ray, stats| {
        let r = PreparedRay::new(ray)?;
        let mut hit = r.no_hit();
        query
            .closest_hit_from(prims, &r, &mut hit, stats)
            .then(|| r.to_ray_units(hit))
    })
}

/// Whether the batch asks for packets, or an error for a size no structure traces.
fn packed(options: &BatchOptions) -> Result<bool, BatchError> {
    match options.packet {
        0 | 1 => Ok(false),
        8 | 16 => Ok(true),
        n => Err(BatchError::PacketSize(n)),
    }
}

/// The uncounted batches in packets: in the order given, or, for the rays of an image
/// ([`BatchOptions::image_width`]), gathered into tiles band by band (a band is the rows of
/// one row of tiles, so its answers are one slice of the output), traced, and put back.
fn run_packets<T: Copy + Send + Sync>(
    rays: &[Ray],
    options: &BatchOptions,
    fill: T,
    each: impl Fn(&[Ray], &mut [T]) + Sync,
) -> Result<Batched<T>, BatchError> {
    let width = options.image_width;
    if width == 0 {
        return run_runs(rays, options, fill, each);
    }
    let k = options.packet;
    let (tile_w, tile_h) = (4, k / 4);
    let band = width * tile_h;
    // A lane with no pixel (past the image's right or bottom edge): an invalid ray, which
    // finds nothing and is not returned.
    let none = Ray::new(Vec3::ZERO, Vec3::ZERO);
    in_pool(options, || {
        let columns = width.div_ceil(tile_w);
        let answers = made_in_parallel(
            rays,
            band,
            fill,
            || (Vec::new(), Vec::new()),
            |(tiled, got): &mut (Vec<Ray>, Vec<T>), rays, out| {
                // The band's pixels tile by tile, each tile row by row; a lane past the
                // image's edge gets no ray.
                tiled.clear();
                for c in 0..columns {
                    let x0 = c * tile_w;
                    for y in 0..tile_h {
                        let row = y * width;
                        for x in x0..x0 + tile_w {
                            tiled.push(match rays.get(row + x) {
                                Some(r) if x < width => *r,
                                _ => none,
                            });
                        }
                    }
                }
                got.clear();
                got.resize(tiled.len(), fill);
                each(tiled, got);
                let mut lanes = got.iter();
                for c in 0..columns {
                    let x0 = c * tile_w;
                    for y in 0..tile_h {
                        let row = y * width;
                        for x in x0..x0 + tile_w {
                            let g = lanes.next().expect("a lane a pixel");
                            if let Some(o) = out.get_mut(row + x).filter(|_| x < width) {
                                *o = *g;
                            }
                        }
                    }
                }
            },
        );
        Batched {
            answers,
            stats: TraversalStats::default(),
        }
    })
}

/// The uncounted ray batches: the answers made in place, each task's run of rays handed to
/// the structure at once ([`Query::closest_hits_into`]).
fn run_runs<T: Clone + Send + Sync>(
    rays: &[Ray],
    options: &BatchOptions,
    fill: T,
    each: impl Fn(&[Ray], &mut [T]) + Sync,
) -> Result<Batched<T>, BatchError> {
    in_pool(options, || {
        // Whole packets a task: a packet never straddles two.
        let packet = options.packet.max(1);
        let chunk = (rays.len() / (8 * rayon::current_num_threads()))
            .clamp(1, MAX_CHUNK)
            .next_multiple_of(packet);
        let answers = made_in_parallel(rays, chunk, fill, || (), |_, r, out| each(r, out));
        Batched {
            answers,
            stats: TraversalStats::default(),
        }
    })
}

/// One answer a ray, `chunk` rays a task: the output set to `fill` in parallel, then each
/// task's part handed to `each` (with a scratch value `init` made once a thread) to overwrite.
///
/// `vec![fill; n]` would write the whole output on one thread before the batch: for a
/// million closest hits, 24 MB, first touched page by page, which took 3 to 25 ms here
/// (more than a tenth of a batch of camera rays on two threads) while the other threads
/// waited.
fn made_in_parallel<T: Clone + Send + Sync, S>(
    rays: &[Ray],
    chunk: usize,
    fill: T,
    init: impl Fn() -> S + Send + Sync,
    each: impl Fn(&mut S, &[Ray], &mut [T]) + Sync,
) -> Vec<T> {
    let mut answers = Vec::new();
    rayon::iter::repeat_n(fill, rays.len())
        .with_min_len(chunk)
        .collect_into_vec(&mut answers);
    rays.par_chunks(chunk)
        .zip(answers.par_chunks_mut(chunk))
        .for_each_init(init, |scratch, (r, out)| each(scratch, r, out));
    answers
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
    if !options.count {
        if packed(options)? {
            return run_packets(rays, options, false, |r, out| {
                query.any_hits_packed_into(prims, r, out, options.packet)
            });
        }
        return run_runs(rays, options, false, |r, out| {
            query.any_hits_into(prims, r, out)
        });
    }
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

/// The parallel loop of point queries: points are visited in space order (by cell of a coarse
/// grid, the cells along the Morton curve; see [`space_order`]), in chunks that each thread
/// walks in turn, so that neighbouring queries find the tree's
/// nodes in cache and each can start from what the one before it found (`state`, fresh for
/// every chunk); answers come back in input order. On the bunny, from 1.2 times its box,
/// visiting points in this order made closest points 1.45 times and winding numbers 1.7
/// times as fast as in random order (1 thread).
pub(crate) fn run_in_space_order<I, T, S, F>(
    points: &[I],
    options: &BatchOptions,
    position: impl Fn(&I) -> Vec3 + Sync,
    one: F,
) -> Result<Batched<T>, BatchError>
where
    I: Copy + Send + Sync,
    T: Copy + Default + Send + Sync,
    S: Default,
    F: Fn(&I, &mut S) -> T + Sync,
{
    let work = || {
        let (order, rank) = space_order(points, &position);
        // Gathered into one sorted copy first: reading the items at random in a tight loop
        // overlaps the cache misses, where reading each just before its query stalls on each.
        let sorted: Vec<I> = order.par_iter().map(|&i| points[i as usize]).collect();
        let chunk = (points.len() / (8 * rayon::current_num_threads())).clamp(1, MAX_CHUNK);
        let parts: Vec<Vec<T>> = sorted
            .par_chunks(chunk)
            .map(|items| {
                let mut state = S::default();
                items.iter().map(|item| one(item, &mut state)).collect()
            })
            .collect();
        let in_order = parts.concat();
        // Back to input order by gathering through each input's rank, in parallel (a
        // scatter through `order` was a serial pass of random writes).
        let answers = rank
            .par_iter()
            .with_min_len(PARALLEL_ORDER)
            .map(|&r| in_order[r as usize])
            .collect();
        Batched {
            answers,
            stats: TraversalStats::default(),
        }
    };
    in_pool(options, work)
}

/// Bits per axis of the grid [`space_order`] sorts by: 32^3 cells, whose counters (128 KB)
/// stay in cache. Queries within a cell come in input order; neighbouring cells follow each
/// other along the Morton curve.
const ORDER_BITS: u32 = 5;

/// `SPREAD[x]`: the ORDER_BITS bits of `x` with two zero bits after each, a Morton code's
/// share of one axis: one lookup an axis instead of a loop over the bits (with the plain
/// `i32` conversion below, [`space_order`] went from 196 to 168 instructions a point;
/// callgrind, the bunny, 200,000 points).
const SPREAD: [u32; 1 << ORDER_BITS] = {
    let mut table = [0u32; 1 << ORDER_BITS];
    let mut x = 0;
    while x < table.len() {
        let mut b = 0;
        while b < ORDER_BITS {
            table[x] |= ((x as u32 >> b) & 1) << (3 * b);
            b += 1;
        }
        x += 1;
    }
    table
};

/// Items a task of [`space_order`]'s parallel passes takes at least.
const PARALLEL_ORDER: usize = 4096;

/// The indices of `items` ordered by the Morton code of their positions on a coarse grid
/// over the positions' box (one counting sort; positions that are not finite last), and each
/// item's place in that order (`order[rank[i]] == i`). The box and the codes are computed in
/// parallel (the same box and codes as in turn: min and max are exact); only the counting
/// is serial.
fn space_order<I: Sync>(items: &[I], position: impl Fn(&I) -> Vec3 + Sync) -> (Vec<u32>, Vec<u32>) {
    let bounds = items
        .par_iter()
        .with_min_len(PARALLEL_ORDER)
        .map(&position)
        .filter(|p| p.is_finite())
        .fold(|| Aabb::EMPTY, |b, p| b.union_point(p))
        .reduce(|| Aabb::EMPTY, |a, b| a.union(b));
    let cells = 1usize << (3 * ORDER_BITS);
    let side = ((1u32 << ORDER_BITS) - 1) as f32;
    let scale = bounds
        .extent()
        .map(|e| if e > 0.0 { side / e } else { 0.0 });
    let key = |p: Vec3| -> usize {
        if !p.is_finite() {
            return cells; // a bucket of its own, after every cell
        }
        let q = ((p - bounds.min) * scale).clamp(Vec3::ZERO, Vec3::splat(side));
        // In 0..=side after the clamp, so the plain conversion to i32 (one instruction; to
        // usize it is saturated in several) is exact.
        let spread = |c: f32| SPREAD[c as i32 as usize] as usize;
        spread(q.x) << 2 | spread(q.y) << 1 | spread(q.z)
    };
    let keys: Vec<u32> = items
        .par_iter()
        .with_min_len(PARALLEL_ORDER)
        .map(|i| key(position(i)) as u32)
        .collect();
    let mut start = vec![0u32; cells + 2];
    for &k in &keys {
        start[k as usize + 1] += 1;
    }
    for c in 1..start.len() {
        start[c] += start[c - 1];
    }
    let mut order = vec![0u32; items.len()];
    let mut rank = vec![0u32; items.len()];
    for (i, &k) in keys.iter().enumerate() {
        let at = &mut start[k as usize];
        order[*at as usize] = i as u32;
        rank[i] = *at;
        *at += 1;
    }
    (order, rank)
}

/// Run `work` on the pool `options` asks for. A pool of a given size is started once and
/// kept: starting one per call cost more than a batch of 20,000 points took to answer.
fn in_pool<T: Send>(
    options: &BatchOptions,
    work: impl FnOnce() -> T + Send,
) -> Result<T, BatchError> {
    use std::sync::{Arc, Mutex, OnceLock};
    /// The pools started so far, by size.
    type Pools = Mutex<Vec<(usize, Arc<rayon::ThreadPool>)>>;
    static POOLS: OnceLock<Pools> = OnceLock::new();
    match options.threads {
        None => Ok(work()),
        Some(0) => Err(BatchError::NoThreads),
        Some(threads) => {
            let pool = {
                let mut pools = POOLS
                    .get_or_init(Default::default)
                    .lock()
                    .unwrap_or_else(|e| e.into_inner());
                match pools.iter().find(|(n, _)| *n == threads) {
                    Some((_, p)) => Arc::clone(p),
                    None => {
                        let p = Arc::new(
                            rayon::ThreadPoolBuilder::new()
                                .num_threads(threads)
                                .build()
                                .map_err(|source| BatchError::Pool { threads, source })?,
                        );
                        pools.push((threads, Arc::clone(&p)));
                        p
                    }
                }
            };
            Ok(pool.install(work))
        }
    }
}
