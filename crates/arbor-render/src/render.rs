//! The image loop: tiles over all cores, supersampled pixels, a progress bar.

use arbor_bvh::{AccelKind, BatchOptions, Brute, BuildOptions, Layout, Query, SplitMix64, Vec3};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use crate::integrator::{Integrator, Whitted};
use crate::{Camera, Image, Scene, SceneGeometry};

/// How to render.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    pub width: u32,
    pub height: u32,
    /// Samples per pixel (anti-aliasing).
    pub spp: u32,
    pub max_depth: u32,
    /// The seed of every pixel's random stream: the same seed gives the same image, whatever
    /// the number of threads.
    pub seed: u64,
    pub progress: bool,
    /// Rays traced together: 1 traces camera and shadow rays one by one; 8 or 16 traces a
    /// tile's camera rays in packets of neighbouring pixels (4 x 4 pixels for 16 at one
    /// sample a pixel) and their shadow rays in packets. The image is the same, bit for bit.
    pub packet: usize,
}

impl RenderOptions {
    /// The scene's own suggestions.
    pub fn for_scene(scene: &Scene) -> Self {
        let s = &scene.settings;
        Self {
            width: s.width,
            height: s.height,
            spp: s.spp,
            max_depth: s.max_depth,
            seed: 0,
            progress: false,
            packet: DEFAULT_PACKET,
        }
    }

    /// Whether the options fit: at least one pixel and one sample, and no more than the
    /// limits below, each with the way to raise it where one can.
    pub fn check(&self) -> Result<(), String> {
        if self.width == 0 || self.height == 0 {
            return Err("the image needs a width and height of at least 1".into());
        }
        let max_pixels = limit("ARBOR_MAX_PIXELS", MAX_PIXELS);
        let pixels = self.width as u64 * self.height as u64;
        if pixels > max_pixels {
            return Err(format!(
                "width {} x height {} is {pixels} pixels; the limit is {max_pixels} \
                 (set ARBOR_MAX_PIXELS to raise it)",
                self.width, self.height
            ));
        }
        let max_spp = limit("ARBOR_MAX_SPP", MAX_SPP as u64);
        if self.spp == 0 || self.spp as u64 > max_spp {
            return Err(format!(
                "{} samples per pixel; it must be from 1 to {max_spp} \
                 (set ARBOR_MAX_SPP to raise the limit)",
                self.spp
            ));
        }
        if self.max_depth > MAX_RENDER_DEPTH {
            return Err(format!(
                "depth {} is more than {MAX_RENDER_DEPTH}, the most reflections and refractions \
                 a ray may go through (each one is a level of recursion on the thread's stack)",
                self.max_depth
            ));
        }
        Ok(())
    }
}

/// The largest image unless `ARBOR_MAX_PIXELS` says otherwise: 2^28 pixels (16384 x 16384)
/// take 3 GB while rendering.
pub const MAX_PIXELS: u64 = 1 << 28;

/// The most samples per pixel unless `ARBOR_MAX_SPP` says otherwise: a pixel's camera rays
/// are traced together, 32 bytes each.
pub const MAX_SPP: u32 = 1 << 16;

/// The deepest recursion of reflection and refraction; the integrator never goes deeper,
/// whatever it is asked.
pub const MAX_RENDER_DEPTH: u32 = 256;

/// A limit from the environment variable `var`, else `default`.
fn limit(var: &str, default: u64) -> u64 {
    std::env::var(var)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

const TILE: u32 = 16;

/// Rays a packet unless told otherwise: the lanes of AVX-512. Measured on the default scene
/// and Sibenik (see the README's figures), packets render faster than single rays.
pub const DEFAULT_PACKET: usize = 16;

/// The pixels of the tile at `(x0, y0)` (clipped to `w x h`) in blocks of 4 x 4 (each
/// block row by row), so that a run of 16 camera rays at one sample a pixel is a block of
/// neighbours: a packet.
fn tile_pixels(x0: u32, y0: u32, w: u32, h: u32) -> Vec<(u32, u32)> {
    let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
    let mut out = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
    for by in (y0..y1).step_by(4) {
        for bx in (x0..x1).step_by(4) {
            for y in by..(by + 4).min(y1) {
                for x in bx..(bx + 4).min(x1) {
                    out.push((x, y));
                }
            }
        }
    }
    out
}

/// The most camera rays traced as one batch (unless one pixel has more samples): a tile's
/// pixels are traced in groups of at most this many rays, so memory does not grow with the
/// samples per pixel.
const BATCH_RAYS: usize = 1 << 16;

/// Render `scene` with the Whitted integrator and `accel` (any structure built over
/// `scene.geometry`) on the current rayon pool. When some surfaces cast no shadows, shadow
/// rays are traced against a tree of the others, built here.
pub fn render(scene: &Scene, accel: &dyn Query<SceneGeometry>, opt: &RenderOptions) -> Image {
    let casters = scene.shadow_casters().map(|g| {
        // The casters are a subset of primitives a tree was already built over, so this
        // build cannot fail where that one did not; an empty set has no tree.
        let tree = g
            .build_accel(
                AccelKind::Bvh,
                &g.top_level_options(&BuildOptions::default()),
                Layout::default(),
            )
            .ok();
        (g, tree)
    });
    let brute = Brute;
    let shadows = casters.as_ref().map(|(g, tree)| match tree {
        Some(t) => (t as &dyn Query<SceneGeometry>, g),
        None => (&brute as &dyn Query<SceneGeometry>, g),
    });
    let integrator = Whitted {
        scene,
        accel,
        max_depth: opt.max_depth,
        shadows,
    };
    render_with(&scene.camera, &integrator, opt)
}

/// Render what `camera` sees with any integrator, on the current rayon pool.
pub fn render_with(camera: &Camera, integrator: &dyn Integrator, opt: &RenderOptions) -> Image {
    let (w, h) = (opt.width.max(1), opt.height.max(1));
    let projector = camera.projector(w, h);
    let spp = opt.spp.max(1);
    // Stratified jitter on a k x k grid when spp is a square, plain jitter otherwise.
    let k = (spp as f32).sqrt() as u32;
    let stratified = k * k == spp;
    let (tx, ty) = (w.div_ceil(TILE), h.div_ceil(TILE));
    let bar = if opt.progress {
        ProgressBar::new((tx * ty) as u64).with_style(
            ProgressStyle::with_template(
                "{spinner} rendering [{bar:40}] {pos}/{len} tiles {elapsed} (eta {eta})",
            )
            .expect("static template")
            .progress_chars("=> "),
        )
    } else {
        ProgressBar::hidden()
    };
    let (accel, prims) = integrator.scene();
    let (blockers, blocker_prims) = integrator.shadow_scene();
    let batch = BatchOptions::default().packets(opt.packet);
    // Each tile's pixels, and their colours in that order.
    type Tile = (Vec<(u32, u32)>, Vec<Vec3>);
    let tiles: Vec<Tile> = (0..tx * ty)
        .into_par_iter()
        .map(|t| {
            let (x0, y0) = ((t % tx) * TILE, (t / tx) * TILE);
            // Every pixel's stream first gives its samples' positions in the pixel; the camera
            // rays of a group of the tile's pixels are then traced as one batch; the same
            // stream goes on to give the shading samples, sample by sample. The shadow rays
            // of each sample's hits are traced as one batch too, between the samples' two
            // steps ([`Integrator::begin`], [`Integrator::finish`]): each pixel's stream is
            // read in the same order as if its samples were shaded one after another.
            let coords = tile_pixels(x0, y0, w, h);
            let group = (BATCH_RAYS / spp as usize).max(1);
            let mut out = Vec::with_capacity(coords.len());
            let mut rays = Vec::with_capacity(group.min(coords.len()) * spp as usize);
            let mut shadows = Vec::new();
            let mut pending = Vec::new();
            for pixels in coords.chunks(group) {
                rays.clear();
                let mut streams: Vec<SplitMix64> = pixels
                    .iter()
                    .map(|&(x, y)| {
                        let mut rng = SplitMix64::for_index(opt.seed, (y as u64) << 32 | x as u64);
                        for s in 0..spp {
                            let (jx, jy) = if stratified {
                                (
                                    ((s % k) as f32 + rng.next_f32()) / k as f32,
                                    ((s / k) as f32 + rng.next_f32()) / k as f32,
                                )
                            } else if spp == 1 {
                                (0.5, 0.5)
                            } else {
                                (rng.next_f32(), rng.next_f32())
                            };
                            rays.push(projector.ray(x as f32 + jx, y as f32 + jy));
                        }
                        rng
                    })
                    .collect();
                let hits = accel
                    .closest_hits(prims, &rays, &batch)
                    .expect("a batch on the current pool")
                    .answers;
                let mut sums = vec![Vec3::ZERO; pixels.len()];
                for s in 0..spp as usize {
                    shadows.clear();
                    pending.clear();
                    for (i, rng) in streams.iter_mut().enumerate() {
                        let at = i * spp as usize + s;
                        pending.push(integrator.begin(
                            &rays[at],
                            hits[at].as_ref(),
                            rng,
                            &mut shadows,
                        ));
                    }
                    let blocked = blockers
                        .any_hits(blocker_prims, &shadows, &batch)
                        .expect("a batch on the current pool")
                        .answers;
                    for ((p, rng), sum) in pending.drain(..).zip(&mut streams).zip(&mut sums) {
                        *sum += integrator.finish(p, &blocked, rng);
                    }
                }
                out.extend(sums.into_iter().map(|sum| sum / spp as f32));
            }
            bar.inc(1);
            (coords, out)
        })
        .collect();
    bar.finish_and_clear();
    let mut pixels = vec![Vec3::ZERO; (w * h) as usize];
    for (coords, tile) in tiles {
        for ((x, y), p) in coords.into_iter().zip(tile) {
            pixels[(y * w + x) as usize] = p;
        }
    }
    Image {
        width: w,
        height: h,
        pixels,
    }
}
