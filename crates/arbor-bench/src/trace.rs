//! Tracing a workload: the timed loop, the answers, and the agreement rule of WORKLOADS.md.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use arbor_bvh::{BatchOptions, Hit, Primitives, Query, Ray, TraversalStats};

/// The answer to one ray: `t` (+inf on a miss; 1.0 for an occluded shadow ray) and the
/// primitive's index (`u32::MAX` on a miss and for every shadow ray).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Answer {
    pub t: f32,
    pub prim: u32,
}

impl Answer {
    pub const MISS: Answer = Answer {
        t: f32::INFINITY,
        prim: u32::MAX,
    };

    pub fn is_hit(&self) -> bool {
        self.t.is_finite()
    }
}

/// Answers of a ray set, with the time of the loop and (when counted) the work done.
#[derive(Clone, Debug)]
pub struct Traced {
    pub answers: Vec<Answer>,
    pub seconds: f64,
    pub stats: TraversalStats,
}

impl Traced {
    /// Hit count and the f64 sum of `t` over hits: the checksum of WORKLOADS.md.
    pub fn checksum(&self) -> (u64, f64) {
        checksum(&self.answers)
    }
}

pub fn checksum(answers: &[Answer]) -> (u64, f64) {
    answers
        .iter()
        .filter(|a| a.is_hit())
        .fold((0, 0.0), |(n, s), a| (n + 1, s + a.t as f64))
}

/// Trace `rays` with the library's batch queries on the current rayon pool: closest hit, or
/// any hit when `shadow`. With `count`, box and primitive tests are counted (a slower loop:
/// time the uncounted one). The time is that of the batch query alone.
pub fn trace<P: Primitives + Sync + ?Sized>(
    accel: &dyn Query<P>,
    prims: &P,
    rays: &[Ray],
    shadow: bool,
    count: bool,
) -> Traced {
    trace_indexed(accel, prims, rays, shadow, count, &|h| h.prim)
}

/// [`trace`], each hit's answer naming the primitive `index` gives for it: for a scene of
/// instances, its triangle's index in the scene written out flat, so that the answers
/// compare with those of the flat scene.
pub fn trace_indexed<P: Primitives + Sync + ?Sized>(
    accel: &dyn Query<P>,
    prims: &P,
    rays: &[Ray],
    shadow: bool,
    count: bool,
    index: &dyn Fn(&Hit) -> u32,
) -> Traced {
    let options = BatchOptions {
        count,
        ..BatchOptions::default()
    };
    trace_with(accel, prims, rays, shadow, &options, index)
}

/// The batch options that trace a workload's rays in packets of `packet` (1: single rays):
/// a whole primary workload is the 1024 x 1024 image of WORKLOADS.md, row-major, traced in
/// tiles ([`BatchOptions::image_width`]); other rays go in packets in the order given.
pub fn packet_options(
    packet: usize,
    rays: &[Ray],
    workload: crate::workloads::Workload,
) -> BatchOptions {
    let image = workload == crate::workloads::Workload::Primary
        && rays.len() == crate::workloads::PRIMARY_SIDE * crate::workloads::PRIMARY_SIDE;
    let o = BatchOptions::default().packets(packet);
    if image && packet > 1 {
        o.image(crate::workloads::PRIMARY_SIDE)
    } else {
        o
    }
}

/// [`trace_indexed`] with any batch options (on the current pool: `options.threads` is
/// not read): packets, say.
pub fn trace_with<P: Primitives + Sync + ?Sized>(
    accel: &dyn Query<P>,
    prims: &P,
    rays: &[Ray],
    shadow: bool,
    options: &BatchOptions,
    index: &dyn Fn(&Hit) -> u32,
) -> Traced {
    let options = BatchOptions {
        threads: None,
        ..*options
    };
    // Batches on the current pool cannot fail (only starting a pool of their own can).
    const ON_CURRENT_POOL: &str = "a batch on the current pool";
    // The conversion to answers is cheap next to tracing, but stays outside the time.
    let start = Instant::now();
    if shadow {
        let b = accel
            .any_hits(prims, rays, &options)
            .expect(ON_CURRENT_POOL);
        let seconds = start.elapsed().as_secs_f64();
        Traced {
            answers: b.answers.into_iter().map(occluded).collect(),
            seconds,
            stats: b.stats,
        }
    } else {
        let b = accel
            .closest_hits(prims, rays, &options)
            .expect(ON_CURRENT_POOL);
        let seconds = start.elapsed().as_secs_f64();
        Traced {
            answers: b.answers.into_iter().map(|h| closest(h, index)).collect(),
            seconds,
            stats: b.stats,
        }
    }
}

fn occluded(hit: bool) -> Answer {
    if hit {
        Answer {
            t: 1.0,
            prim: u32::MAX,
        }
    } else {
        Answer::MISS
    }
}

fn closest(h: Option<Hit>, index: &dyn Fn(&Hit) -> u32) -> Answer {
    h.map_or(Answer::MISS, |h| Answer {
        t: h.t,
        prim: index(&h),
    })
}

/// Every `stride`-th ray: the sample `--rays N` takes (`stride = total / N`).
pub fn strided<T: Copy>(all: &[T], n: usize) -> (Vec<T>, usize) {
    let n = n.clamp(1, all.len().max(1));
    let stride = (all.len() / n).max(1);
    (
        all.iter().step_by(stride).take(n).copied().collect(),
        stride,
    )
}

/// Write the answer dump of WORKLOADS.md: little-endian u64 `n`, `n` f32 `t`, `n` u32 indices.
pub fn write_answers(path: &Path, answers: &[Answer]) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    out.write_all(&(answers.len() as u64).to_le_bytes())?;
    for a in answers {
        out.write_all(&a.t.to_le_bytes())?;
    }
    for a in answers {
        out.write_all(&a.prim.to_le_bytes())?;
    }
    out.flush()
}

/// Read an answer dump.
pub fn read_answers(path: &Path) -> std::io::Result<Vec<Answer>> {
    let bytes = std::fs::read(path)?;
    let bad = || std::io::Error::new(std::io::ErrorKind::InvalidData, "truncated answer dump");
    let n = u64::from_le_bytes(bytes.get(..8).ok_or_else(bad)?.try_into().unwrap()) as usize;
    if bytes.len() != 8 + 8 * n {
        return Err(bad());
    }
    let word = |i: usize| u32::from_le_bytes(bytes[8 + 4 * i..12 + 4 * i].try_into().unwrap());
    Ok((0..n)
        .map(|i| Answer {
            t: f32::from_bits(word(i)),
            prim: word(n + i),
        })
        .collect())
}

/// How far two answer sets are apart, by the agreement rule of WORKLOADS.md.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Agreement {
    pub rays: usize,
    /// Rays where one hits and the other misses.
    pub hit_mismatches: usize,
    /// Rays both hit, and of those the ones whose `t` differ by more than `1e-4 d`.
    pub both_hit: usize,
    pub t_mismatches: usize,
}

impl Agreement {
    /// At least 99.99 % agree on hit or miss, and at least 99.99 % of common hits on `t`.
    pub fn agrees(&self) -> bool {
        self.hit_mismatches as f64 <= 1e-4 * self.rays as f64
            && self.t_mismatches as f64 <= 1e-4 * self.both_hit as f64
    }
}

/// Compare answers ray by ray; `d` is the scene diagonal.
pub fn agreement(a: &[Answer], b: &[Answer], d: f32) -> Agreement {
    let mut g = Agreement {
        rays: a.len().min(b.len()),
        hit_mismatches: a.len().abs_diff(b.len()),
        both_hit: 0,
        t_mismatches: 0,
    };
    for (x, y) in a.iter().zip(b) {
        match (x.is_hit(), y.is_hit()) {
            (true, true) => {
                g.both_hit += 1;
                if (x.t - y.t).abs() > 1e-4 * d {
                    g.t_mismatches += 1;
                }
            }
            (false, false) => {}
            _ => g.hit_mismatches += 1,
        }
    }
    g
}
