use std::path::PathBuf;

use anyhow::Result;
use arbor_bvh::Vec3;
use arbor_bvh::{Isa, Query, UpdateStrategy, UpdatedTree};
use arbor_render::{render, Encoding, Format, RenderOptions, SceneGeometry};

use super::{build_accel, load_scene, BuildArgs};

#[derive(clap::Args)]
pub struct Args {
    /// An .obj file, a .toml scene file, or a built-in: default, seed, soup:N, spheres:N.
    #[arg(default_value = "default")]
    pub scene: String,
    /// Output image; its extension picks the format: .png, .jpg/.jpeg, .bmp, or .hdr (linear
    /// floats). With `--frames`, a directory for the frames and the animated preview.
    #[arg(short, long, default_value = "arbor.png")]
    pub output: PathBuf,
    /// How radiance becomes 8-bit values: srgb, or linear (as the reference tracer writes);
    /// default: the scene's, else srgb.
    #[arg(long)]
    pub encoding: Option<Encoding>,
    /// Image width in pixels (default: the scene's, else 640).
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height in pixels (default: the scene's, else 480).
    #[arg(long)]
    pub height: Option<u32>,
    /// Samples per pixel for anti-aliasing (default: the scene's, else 16).
    #[arg(long)]
    pub spp: Option<u32>,
    /// Reflection and refraction depth limit (default: the scene's, else 6).
    #[arg(long)]
    pub max_depth: Option<u32>,
    /// Seed of the per-pixel random streams.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Rays traced together: 16 or 8 trace camera rays in packets of neighbouring pixels and
    /// shadow rays in packets; 1 traces every ray alone. The image is the same.
    #[arg(long, default_value_t = arbor_render::render::DEFAULT_PACKET, value_parser = super::parse_packet)]
    pub packet: usize,
    /// Put the camera at X,Y,Z (default: the scene's; an OBJ is framed from outside).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_point, allow_hyphen_values = true)]
    pub camera: Option<Vec3>,
    /// Aim the camera at X,Y,Z (default: the scene's).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_point, allow_hyphen_values = true)]
    pub look_at: Option<Vec3>,
    /// Vertical field of view in degrees (default: the scene's, else 45).
    #[arg(long, value_name = "DEG")]
    pub fov: Option<f32>,
    /// Render an animation of N frames (instances move along their tracks, a `--wave`
    /// ripples the loose triangles): `-o DIR` gets frame_0000.png, ... and animation.gif.
    #[arg(long, value_name = "N")]
    pub frames: Option<u32>,
    /// Frames a second of the animation (its clock: frame k is at k / fps seconds).
    #[arg(long, default_value_t = 24.0, value_name = "F")]
    pub fps: f32,
    /// Make the loose triangles ripple with a wave this high, as a fraction of the scene's
    /// largest side (for example 0.05): a deforming mesh for `--frames`.
    #[arg(long, value_name = "FRACTION")]
    pub wave: Option<f32>,
    /// How `--frames` keeps the tree fit as the scene moves: `rebuild` every frame (with
    /// `--accel` and `--builder`), `refit` the first frame's tree, or `auto`, the default
    /// policy (refit until the SAH cost passes 1.3 times the last build's, then rebuild with
    /// `--builder`). `refit` and `auto` keep an 8-wide tree for a scene of triangles only,
    /// else a binary one. The frames are the same whichever is chosen; only the time differs.
    #[arg(long, value_enum, default_value = "rebuild")]
    pub update: Update,
    #[command(flatten)]
    pub build: BuildArgs,
}

/// The `--update` choices of `render --frames`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Update {
    Rebuild,
    Refit,
    Auto,
}

/// A point given as `X,Y,Z`.
fn parse_point(s: &str) -> Result<Vec3, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [x, y, z] = parts[..] else {
        return Err(format!(
            "`{s}` is not X,Y,Z (three numbers separated by commas)"
        ));
    };
    let num = |p: &str| -> Result<f32, String> {
        match p.parse::<f32>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(format!("`{p}` in `{s}` is not a finite number")),
        }
    };
    Ok(Vec3::new(num(x)?, num(y)?, num(z)?))
}

pub fn run(a: Args) -> Result<()> {
    let mut scene = load_scene(&a.scene)?;
    let mut cam = scene.camera.clone();
    cam.position = a.camera.unwrap_or(cam.position);
    cam.look_at = a.look_at.unwrap_or(cam.look_at);
    cam.fov = a.fov.unwrap_or(cam.fov);
    cam.check()
        .map_err(|e| anyhow::anyhow!("--camera, --look-at and --fov: {e}"))?;
    scene.set_camera(cam);
    let pool = a.build.pool()?;
    let mut opt = RenderOptions::for_scene(&scene);
    opt.width = a.width.unwrap_or(opt.width);
    opt.height = a.height.unwrap_or(opt.height);
    opt.spp = a.spp.unwrap_or(opt.spp);
    opt.max_depth = a.max_depth.unwrap_or(opt.max_depth);
    opt.seed = a.seed;
    opt.packet = a.packet;
    opt.progress = true;
    // The image lives in memory as 12 bytes a pixel until it is written.
    opt.check().map_err(anyhow::Error::msg)?;
    if a.frames.is_none() {
        Format::of(&a.output).map_err(|e| anyhow::anyhow!("-o {e}"))?;
    }
    let encoding = a.encoding.unwrap_or(scene.settings.encoding);
    if let Some(w) = a.wave {
        anyhow::ensure!(
            w.is_finite() && w >= 0.0,
            "--wave must be a non-negative number"
        );
        let b = scene.geometry.scene_bounds();
        scene.set_wave(arbor_render::Wave::across(&b, w));
    }
    if let Some(frames) = a.frames {
        return animate(&a, scene, &pool, &opt, encoding, frames);
    }
    let (accel, build_ms) = pool.install(|| build_accel(&mut scene, &a.build))?;
    let start = std::time::Instant::now();
    let image = pool.install(|| render(&scene, &accel, &opt));
    let secs = start.elapsed().as_secs_f64();
    image
        .save(&a.output, encoding)
        .map_err(anyhow::Error::msg)?;
    eprintln!(
        "{}: {} primitives, {} {} built in {build_ms:.1} ms; {}x{} at {} spp in {secs:.2} s -> {}",
        scene.name,
        arbor_bvh::Primitives::len(&scene.geometry),
        a.build.accel,
        a.build.builder,
        opt.width,
        opt.height,
        opt.spp,
        a.output.display()
    );
    Ok(())
}

/// `render --frames`: each frame posed, its tree built anew or kept by `--update` (instanced
/// meshes keep theirs), rendered and written; then the animated preview.
fn animate(
    a: &Args,
    mut scene: arbor_render::Scene,
    pool: &rayon::ThreadPool,
    opt: &RenderOptions,
    encoding: Encoding,
    frames: u32,
) -> Result<()> {
    use anyhow::Context;
    anyhow::ensure!(frames >= 1, "--frames must be at least 1");
    anyhow::ensure!(
        a.fps.is_finite() && a.fps > 0.0,
        "--fps must be a positive number"
    );
    if !scene.animation.as_ref().is_some_and(|m| m.moves()) {
        eprintln!(
            "warning: `{}` does not move (give --wave, or a scene with moving instances); \
             every frame is the same",
            scene.name
        );
    }
    let dir = &a.output;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    // The instanced meshes' trees, with the chosen accelerator and builder, once.
    pool.install(|| {
        scene
            .geometry
            .rebuild_bottom_levels(a.build.accel, &a.build.options())
    })?;
    let mut opt = opt.clone();
    opt.progress = false;
    let bar = indicatif::ProgressBar::new(frames as u64).with_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} frames [{bar:40}] {pos}/{len} {elapsed} (eta {eta})",
        )
        .expect("static template")
        .progress_chars("=> "),
    );
    let strategy = match a.update {
        Update::Rebuild => None,
        Update::Refit => Some(UpdateStrategy::Refit),
        Update::Auto => Some(match UpdateStrategy::DEFAULT {
            UpdateStrategy::Auto { growth, .. } => UpdateStrategy::Auto {
                growth,
                builder: a.build.builder,
            },
            other => other,
        }),
    };
    let start = std::time::Instant::now();
    let mut images = Vec::with_capacity(frames as usize);
    let mut kept: Option<UpdatedTree> = None;
    let mut rebuilt = Vec::new();
    for k in 0..frames {
        let posed = scene.at_time(k as f32 / a.fps)?;
        let g = &posed.geometry;
        let options = a.build.top_level_options(g);
        let image = match strategy {
            None => {
                let accel =
                    pool.install(|| g.build_accel(a.build.accel, &options, a.build.layout))?;
                pool.install(|| render(&posed, &accel, &opt))
            }
            Some(strategy) => {
                let tree = pool.install(|| -> Result<&dyn Query<SceneGeometry>> {
                    match &mut kept {
                        None => {
                            let wide = match a.build.accel.width() {
                                8 => Some(Isa::from_env().map_err(anyhow::Error::msg)?),
                                _ => None,
                            };
                            kept = Some(UpdatedTree::new(g, strategy, &options, wide)?);
                        }
                        Some(u) => {
                            if u.update(g)?.rebuilt {
                                rebuilt.push(k);
                            }
                        }
                    }
                    Ok(kept.as_ref().expect("made above").query())
                })?;
                pool.install(|| render(&posed, tree, &opt))
            }
        };
        let path = dir.join(format!("frame_{k:04}.png"));
        image.save(&path, encoding).map_err(anyhow::Error::msg)?;
        images.push(image);
        bar.inc(1);
    }
    bar.finish_and_clear();
    if let (Some(s), Some(kept)) = (strategy, &kept) {
        let tree = match kept.width() {
            8 => "8-wide",
            _ => "binary",
        };
        let when = if rebuilt.is_empty() {
            "never rebuilt".to_string()
        } else {
            format!(
                "rebuilt at frame{} {}",
                if rebuilt.len() > 1 { "s" } else { "" },
                rebuilt
                    .iter()
                    .map(|k| k.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        };
        eprintln!(
            "update {}: one {tree} tree kept up to date from frame 0; {when}",
            s.name()
        );
    }
    let gif = dir.join("animation.gif");
    arbor_render::save_gif(&images, a.fps, encoding, &gif).map_err(anyhow::Error::msg)?;
    eprintln!(
        "{}: {frames} frames at {} fps, {}x{} at {} spp, in {:.2} s -> {}/frame_*.png and {}",
        scene.name,
        a.fps,
        opt.width,
        opt.height,
        opt.spp,
        start.elapsed().as_secs_f64(),
        dir.display(),
        gif.display()
    );
    Ok(())
}
