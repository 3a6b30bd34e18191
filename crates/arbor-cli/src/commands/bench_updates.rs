//! `arbor bench-updates`: what scenes that move cost per frame, strategy by strategy
//! (arbor_bench::motion), and an instanced scene against itself flattened.

use std::path::PathBuf;

use anyhow::{Context, Result};
use arbor_bench::motion::{
    deforming, deforming_methods, instance_methods, rates, run_motion, write_report,
    FlatComparison, MotionPlan,
};
use arbor_bench::trace::agreement;
use arbor_bench::workloads::{generate, Frame, Workload};
use arbor_bvh::{Accel, AccelKind, BuildOptions, Primitives};
use arbor_render::Scene;

#[derive(clap::Args)]
pub struct Args {
    /// The deforming mesh: a scene whose loose triangles a wave ripples through.
    #[arg(long, default_value = "../shared/scenes/stanford-bunny.obj")]
    pub mesh: String,
    /// The wave's full height, as a fraction of the mesh's largest side (it swells from rest
    /// to this over the frames).
    #[arg(long, default_value_t = 0.1)]
    pub wave: f32,
    /// The moving instances: a scene whose instances move along tracks.
    #[arg(
        long,
        default_value = "instances:1000:../shared/scenes/stanford-bunny.obj"
    )]
    pub instances: String,
    /// The instanced scene traced against itself flattened ("" for none).
    #[arg(
        long,
        default_value = "instances:100:../shared/scenes/stanford-bunny.obj"
    )]
    pub flat: String,
    /// Frames of each moving scene.
    #[arg(long, default_value_t = 100)]
    pub frames: usize,
    /// Frames a second (the scenes' clocks).
    #[arg(long, default_value_t = 24.0)]
    pub fps: f32,
    /// Camera rays a frame (a sample of the primary workload).
    #[arg(long, default_value_t = 65536)]
    pub rays: usize,
    /// Worker threads.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Timed runs of each workload in the flat comparison, after one warm-up.
    #[arg(long, default_value_t = 3)]
    pub runs: usize,
    /// Include Embree's own instances in the flat comparison (needs `--features peers`).
    #[arg(long)]
    pub peers: bool,
    /// Output directory.
    #[arg(long, default_value = "bench-updates")]
    pub out: PathBuf,
}

pub fn run(a: Args) -> Result<()> {
    anyhow::ensure!(a.frames >= 2, "--frames must be at least 2");
    anyhow::ensure!(
        a.fps.is_finite() && a.fps > 0.0,
        "--fps must be a positive number"
    );
    anyhow::ensure!(a.threads >= 1, "--threads must be at least 1");
    anyhow::ensure!(a.rays >= 1, "--rays must be at least 1");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads)
        .build()
        .context("cannot start the worker threads")?;
    let command: String = std::env::args().collect::<Vec<_>>().join(" ");
    let plan = MotionPlan {
        frames: a.frames,
        fps: a.fps,
        rays: a.rays,
    };
    let mut wave = deforming(&a.mesh, a.wave, a.frames as f32 / a.fps)?;
    wave.name = format!("{} with a wave", short(&a.mesh));
    let mut moving =
        Scene::load(&a.instances).with_context(|| format!("cannot load {}", a.instances))?;
    anyhow::ensure!(
        !moving.geometry.instances.is_empty(),
        "--instances {} has no instances",
        a.instances
    );
    moving.name = short(&a.instances);
    let runs = pool.install(|| -> Result<_> {
        Ok(vec![
            run_motion(&wave, "deforming mesh", &deforming_methods(), &plan)?,
            run_motion(
                &moving,
                "moving instances, top level",
                &instance_methods(),
                &plan,
            )?,
        ])
    })?;
    let memory = pool.install(|| memory_line(&moving))?;
    let flat = if a.flat.is_empty() {
        None
    } else {
        Some(pool.install(|| flat_comparison(&a))?)
    };
    write_report(&a.out, &runs, flat.as_ref(), &memory, &command)?;
    eprintln!("wrote {}", a.out.join("report.md").display());
    Ok(())
}

/// A scene spec without its directories: `instances:1000:stanford-bunny.obj`.
fn short(spec: &str) -> String {
    spec.split(':')
        .map(|p| {
            std::path::Path::new(p)
                .file_name()
                .map_or(p.to_string(), |f| f.to_string_lossy().into_owned())
        })
        .collect::<Vec<_>>()
        .join(":")
}

/// The bytes of the moving scene's trees against the instances issue's bar: twice one
/// mesh's tree plus 200 bytes an instance.
fn memory_line(scene: &Scene) -> Result<String> {
    let g = &scene.geometry;
    let top = Accel::build(
        AccelKind::Bvh,
        g,
        &g.top_level_options(&BuildOptions::default()),
    )?;
    let bottom = g.instances.bottom_bytes();
    let one = g.instances.bottom_levels()[0].bytes();
    let n = g.instances.len();
    let all = top.bytes() + bottom;
    let bar = 2 * one + 200 * n;
    Ok(format!(
        "**Memory** of `{}` ({} instances of {} mesh, {} triangles seen): the mesh's tree \
         {one} bytes, the top level {} bytes, all trees {all} bytes ({:.1} bytes a triangle \
         seen); the bar, twice one mesh's tree plus 200 bytes an instance, is {bar} bytes: {}.",
        scene.name,
        n,
        g.instances.bottom_levels().len(),
        g.instances.primitives_seen(),
        top.bytes(),
        all as f64 / g.instances.primitives_seen().max(1) as f64,
        if all <= bar { "met" } else { "NOT met" }
    ))
}

/// The instanced scene and its flattening, traced on the same full workloads.
fn flat_comparison(a: &Args) -> Result<FlatComparison> {
    let scene = Scene::load(&a.flat).with_context(|| format!("cannot load {}", a.flat))?;
    let g = &scene.geometry;
    let frame = Frame::of(g);
    let workloads = Workload::ALL.map(|w| generate(w, &frame));
    let index = g.flat_index();
    let mut rows = Vec::new();
    let start = std::time::Instant::now();
    let flat = g.flattened();
    let flat_tree = Accel::build(AccelKind::Bvh, &flat, &BuildOptions::default())?;
    let flat_ms = start.elapsed().as_secs_f64() * 1e3;
    let (flat_rates, flat_answers) = rates(&flat_tree, &flat, &workloads, a.runs, &|h| h.prim);
    let start = std::time::Instant::now();
    let mut inst = g.clone();
    inst.rebuild_bottom_levels(AccelKind::Bvh, &BuildOptions::default())?;
    let top = Accel::build(
        AccelKind::Bvh,
        &inst,
        &inst.top_level_options(&BuildOptions::default()),
    )?;
    let inst_ms = start.elapsed().as_secs_f64() * 1e3;
    let (inst_rates, inst_answers) = rates(&top, &inst, &workloads, a.runs, &index);
    let agrees = |answers: &[Vec<arbor_bench::trace::Answer>]| {
        answers
            .iter()
            .zip(&flat_answers)
            .all(|(x, y)| agreement(y, x, frame.d).agrees())
    };
    rows.push((
        "arbor instanced (bvh8 over bvh8)".to_string(),
        inst_ms,
        top.bytes() + inst.instances.bottom_bytes(),
        inst_rates,
        agrees(&inst_answers),
    ));
    rows.push((
        "arbor flattened (bvh8)".to_string(),
        flat_ms,
        flat_tree.bytes(),
        flat_rates,
        true,
    ));
    peer_rows(
        a,
        &scene,
        &flat,
        &workloads,
        &flat_answers,
        frame.d,
        &mut rows,
    )?;
    Ok(FlatComparison {
        scene: short(&a.flat),
        instances: g.instances.len(),
        triangles_seen: Primitives::len(&flat),
        rows,
    })
}

#[cfg(feature = "peers")]
fn peer_rows(
    a: &Args,
    scene: &Scene,
    flat: &arbor_render::SceneGeometry,
    workloads: &[Vec<arbor_bvh::Ray>; 3],
    flat_answers: &[Vec<arbor_bench::trace::Answer>],
    d: f32,
    rows: &mut Vec<(String, f64, usize, [f64; 3], bool)>,
) -> Result<()> {
    if !a.peers {
        return Ok(());
    }
    use arbor_bench::peers::embree_instanced;
    let g = &scene.geometry;
    for (name, instanced) in [
        ("embree-medium instanced", true),
        ("embree-medium flattened", false),
    ] {
        let start = std::time::Instant::now();
        let peer = if instanced {
            embree_instanced(g, a.threads)
        } else {
            embree_instanced(flat, a.threads)
        }
        .map_err(anyhow::Error::msg)?;
        let ms = start.elapsed().as_secs_f64() * 1e3;
        let mut r = [0.0; 3];
        let mut ok = true;
        for (i, (w, rays)) in Workload::ALL.iter().zip(workloads).enumerate() {
            let mut times = Vec::new();
            let mut last = Vec::new();
            for _ in 0..=a.runs {
                let t = std::time::Instant::now();
                last = peer.trace(rays, w.is_shadow());
                times.push(t.elapsed().as_secs_f64());
            }
            times.remove(0);
            r[i] = rays.len() as f64 / arbor_bench::median(&times).unwrap_or(f64::NAN) / 1e6;
            ok &= agreement(&flat_answers[i], &last, d).agrees();
        }
        rows.push((name.to_string(), ms, peer.bytes().unwrap_or(0), r, ok));
    }
    Ok(())
}

#[cfg(not(feature = "peers"))]
fn peer_rows(
    a: &Args,
    _: &Scene,
    _: &arbor_render::SceneGeometry,
    _: &[Vec<arbor_bvh::Ray>; 3],
    _: &[Vec<arbor_bench::trace::Answer>],
    _: f32,
    _: &mut Vec<(String, f64, usize, [f64; 3], bool)>,
) -> Result<()> {
    anyhow::ensure!(
        !a.peers,
        "--peers needs a build with the peers feature (cargo build --release --features peers)"
    );
    Ok(())
}
