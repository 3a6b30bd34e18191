//! The benchmark's ray sets, generated bit-exactly as `shared/bench/WORKLOADS.md` specifies,
//! so every program traces the same rays and answers can be compared ray by ray.
//!
//! All arithmetic is f32, left to right as the specification writes it, with no fused
//! multiply-add (Rust never contracts `a * b + c`); `normalize` divides by the length rather
//! than multiplying by its reciprocal, which is why glam's vector methods are not used here.

use std::fmt;
use std::str::FromStr;

use arbor_bvh::SplitMix64;
use arbor_bvh::{Primitives, Ray, Vec3};

/// One of the three ray sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Workload {
    /// W1: 1024 x 1024 camera rays through pixel centres, closest hit.
    Primary,
    /// W2: 1,048,576 random rays from random points in the scene box, closest hit.
    Incoherent,
    /// W3: the W2 rays limited to a quarter of the box diagonal, any hit.
    Shadow,
}

impl Workload {
    pub const ALL: [Workload; 3] = [Workload::Primary, Workload::Incoherent, Workload::Shadow];

    pub fn name(self) -> &'static str {
        match self {
            Workload::Primary => "primary",
            Workload::Incoherent => "incoherent",
            Workload::Shadow => "shadow",
        }
    }

    /// Whether the answer is occlusion (any hit) rather than the closest hit.
    pub fn is_shadow(self) -> bool {
        self == Workload::Shadow
    }
}

impl fmt::Display for Workload {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Workload {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|w| w.name() == s)
            .ok_or_else(|| format!("unknown workload `{s}`; known: primary, incoherent, shadow"))
    }
}

/// The scene frame: bounds of the vertices faces use, centre, extent and diagonal length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub lo: [f32; 3],
    pub hi: [f32; 3],
    pub c: [f32; 3],
    pub e: [f32; 3],
    pub d: f32,
}

type V = [f32; 3];

fn len(v: V) -> f32 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn normalize(v: V) -> V {
    let l = len(v);
    [v[0] / l, v[1] / l, v[2] / l]
}

fn cross(a: V, b: V) -> V {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

impl Frame {
    /// The frame of a primitive set: the corners of its primitives' boxes (for triangles the
    /// extremes of their vertices, which is what WORKLOADS.md bounds).
    pub fn of<P: Primitives + ?Sized>(prims: &P) -> Frame {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        let points = (0..prims.len()).flat_map(|i| {
            let b = prims.bounds(i);
            [b.min, b.max]
        });
        for p in points {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let c = [0, 1, 2].map(|k| (lo[k] + hi[k]) / 2.0);
        let e = [0, 1, 2].map(|k| hi[k] - lo[k]);
        Frame {
            lo,
            hi,
            c,
            e,
            d: len(e),
        }
    }
}

/// Number of rays in every workload.
pub const RAYS: usize = 1 << 20;

/// The width and height of the primary workload's image, in pixels.
pub const PRIMARY_SIDE: usize = 1024;

/// The seed of the workloads' SplitMix64 stream.
pub const SEED: u64 = 0x5EED_0000_0000_0001;

/// Generate all rays of a workload.
pub fn generate(w: Workload, f: &Frame) -> Vec<Ray> {
    match w {
        Workload::Primary => primary(f),
        Workload::Incoherent => random(f, f32::INFINITY),
        Workload::Shadow => random(f, f.d / 4.0),
    }
}

fn primary(f: &Frame) -> Vec<Ray> {
    let n = normalize([0.35, 0.25, 1.0]);
    let o = [0, 1, 2].map(|k| f.c[k] + f.d * n[k]);
    let fw = normalize([0, 1, 2].map(|k| f.c[k] - o[k]));
    let r = normalize(cross(fw, [0.0, 1.0, 0.0]));
    let u = cross(r, fw);
    let k = (22.5f32 * std::f32::consts::PI / 180.0).tan();
    let mut rays = Vec::with_capacity(RAYS);
    for y in 0..1024 {
        for x in 0..1024 {
            let px = (2.0 * (x as f32 + 0.5) / 1024.0 - 1.0) * k;
            let py = (1.0 - 2.0 * (y as f32 + 0.5) / 1024.0) * k;
            let d = normalize([0, 1, 2].map(|i| fw[i] + px * r[i] + py * u[i]));
            rays.push(Ray::segment(
                Vec3::from_array(o),
                Vec3::from_array(d),
                0.0,
                f32::INFINITY,
            ));
        }
    }
    rays
}

fn random(f: &Frame, tmax: f32) -> Vec<Ray> {
    let mut rng = SplitMix64::new(SEED);
    let pi = std::f32::consts::PI;
    (0..RAYS)
        .map(|_| {
            let a = [rng.next_f32(), rng.next_f32(), rng.next_f32()];
            let (b1, b2, _b3) = (rng.next_f32(), rng.next_f32(), rng.next_f32());
            let o = [0, 1, 2].map(|k| f.lo[k] + a[k] * f.e[k]);
            let z = 1.0 - 2.0 * b1;
            let phi = 2.0 * pi * b2;
            let rr = (1.0 - z * z).max(0.0).sqrt();
            let d = [rr * phi.cos(), rr * phi.sin(), z];
            Ray::segment(Vec3::from_array(o), Vec3::from_array(d), 0.0, tmax)
        })
        .collect()
}

/// FNV-1a 64 over the rays' 32-bit words `ox oy oz tmin dx dy dz tmax`, with the start value
/// the specification gives.
pub fn ray_hash(rays: &[Ray]) -> u64 {
    let mut h: u64 = 0x1465_0FB0_739D_0383;
    for r in rays {
        let words = [
            r.origin.x, r.origin.y, r.origin.z, r.tmin, r.dir.x, r.dir.y, r.dir.z, r.tmax,
        ];
        for w in words {
            h = (h ^ w.to_bits() as u64).wrapping_mul(0x0000_0100_0000_01B3);
        }
    }
    h
}
