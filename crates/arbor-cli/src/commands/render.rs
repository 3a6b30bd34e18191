use std::path::PathBuf;

use anyhow::{Context, Result};
use arbor_render::{render, RenderOptions};

use super::{build_accel, load_scene, BuildArgs};

#[derive(clap::Args)]
pub struct Args {
    /// An .obj file, a .toml scene file, or a built-in: default, soup:N, spheres:N.
    #[arg(default_value = "default")]
    pub scene: String,
    /// Output PNG.
    #[arg(short, long, default_value = "arbor.png")]
    pub output: PathBuf,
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
    #[command(flatten)]
    pub build: BuildArgs,
}

pub fn run(a: Args) -> Result<()> {
    let scene = load_scene(&a.scene)?;
    let pool = a.build.pool()?;
    let mut opt = RenderOptions::for_scene(&scene);
    opt.width = a.width.unwrap_or(opt.width);
    opt.height = a.height.unwrap_or(opt.height);
    opt.spp = a.spp.unwrap_or(opt.spp);
    opt.max_depth = a.max_depth.unwrap_or(opt.max_depth);
    opt.seed = a.seed;
    opt.progress = true;
    anyhow::ensure!(
        opt.width > 0 && opt.height > 0,
        "--width and --height must be at least 1"
    );
    anyhow::ensure!(opt.spp > 0, "--spp must be at least 1");
    let (accel, build_ms) = pool.install(|| build_accel(&scene, &a.build))?;
    let start = std::time::Instant::now();
    let image = pool.install(|| render(&scene, &accel, &opt));
    let secs = start.elapsed().as_secs_f64();
    image
        .save_png(&a.output)
        .with_context(|| format!("cannot write {}", a.output.display()))?;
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
