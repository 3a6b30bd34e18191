//! Tracing a workload: the timed loop, the answers, and the agreement rule of WORKLOADS.md.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use arbor_bvh::{Accel, LeafOrderedTriangles, Primitives, Ray, TraversalStats};
use arbor_render::SceneGeometry;
use rayon::prelude::*;

/// How the trace loop reaches the triangles of a tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Layout {
    /// The tree indexes the scene's triangles through its primitive order.
    Indexed,
    /// The triangles are copied into the order of the tree's leaves (triangle-only scenes;
    /// others fall back to `indexed`).
    Ordered,
}

/// An acceleration structure ready for the trace loop, in a [`Layout`].
pub struct Prepared {
    /// The structure to trace with: with the leaf-ordered layout, the tree indexes `ordered`.
    pub accel: Accel,
    ordered: Option<LeafOrderedTriangles>,
}

impl Prepared {
    pub fn new(accel: Accel, g: &SceneGeometry, layout: Layout) -> Self {
        match accel {
            Accel::Bvh(b) if layout == Layout::Ordered && g.spheres.is_empty() => {
                let (tree, tris) = LeafOrderedTriangles::new(b, &g.triangles);
                Self {
                    accel: Accel::Bvh(tree),
                    ordered: Some(tris),
                }
            }
            accel => Self {
                accel,
                ordered: None,
            },
        }
    }

    /// The layout in use.
    pub fn layout(&self) -> Layout {
        if self.ordered.is_some() {
            Layout::Ordered
        } else {
            Layout::Indexed
        }
    }

    /// Bytes of the structure, the leaf-ordered copy of the triangles included.
    pub fn bytes(&self) -> usize {
        self.accel.bytes() + self.ordered.as_ref().map_or(0, LeafOrderedTriangles::bytes)
    }

    /// [`trace`] in this layout.
    pub fn trace(&self, g: &SceneGeometry, rays: &[Ray], shadow: bool, count: bool) -> Traced {
        match &self.ordered {
            Some(tris) => trace(&self.accel, tris, rays, shadow, count),
            None => trace(&self.accel, g, rays, shadow, count),
        }
    }
}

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

const CHUNK: usize = 1024;

/// Trace `rays` on the current rayon pool: closest hit, or any hit when `shadow`.
/// With `count`, box and primitive tests are counted (a slower loop: time the uncounted one).
pub fn trace<P: Primitives + ?Sized>(
    accel: &Accel,
    prims: &P,
    rays: &[Ray],
    shadow: bool,
    count: bool,
) -> Traced {
    let one = |r: &Ray, stats: &mut TraversalStats| -> Answer {
        match (shadow, count) {
            (true, false) => occluded(accel.any_hit(prims, r)),
            (true, true) => occluded(accel.any_hit_counted(prims, r, stats)),
            (false, false) => closest(accel.closest_hit(prims, r)),
            (false, true) => closest(accel.closest_hit_counted(prims, r, stats)),
        }
    };
    // Small sets (brute force's samples) still spread over every thread.
    let chunk = (rays.len() / (8 * rayon::current_num_threads())).clamp(1, CHUNK);
    let start = Instant::now();
    let parts: Vec<(Vec<Answer>, TraversalStats)> = rays
        .par_chunks(chunk)
        .map(|chunk| {
            let mut stats = TraversalStats::default();
            let answers = chunk.iter().map(|r| one(r, &mut stats)).collect();
            (answers, stats)
        })
        .collect();
    let seconds = start.elapsed().as_secs_f64();
    let mut answers = Vec::with_capacity(rays.len());
    let mut stats = TraversalStats::default();
    for (a, s) in parts {
        answers.extend(a);
        stats += s;
    }
    Traced {
        answers,
        seconds,
        stats,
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

fn closest(h: Option<arbor_bvh::Hit>) -> Answer {
    h.map_or(Answer::MISS, |h| Answer {
        t: h.t,
        prim: h.prim,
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
