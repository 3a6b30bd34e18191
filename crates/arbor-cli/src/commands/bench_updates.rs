//! `arbor bench-updates`: what scenes that move cost per frame, strategy by strategy
//! (arbor_bench::motion), and an instanced scene against itself flattened.

use std::path::PathBuf;

use anyhow::{Context, Result};
use arbor_bench::motion::{
    deforming, deforming_methods, instance_methods, rates, run_motion, write_report,
    FlatComparison, FlatRow, MotionPlan,
};
use arbor_bench::trace::{agreement, trace_indexed, Answer};
use arbor_bench::workloads::{generate, Frame, Workload};
use arbor_bvh::{AccelKind, BuildOptions, Hit, Layout, Primitives, Query, Ray};
use arbor_render::{Scene, SceneGeometry};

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
    let top = g.build_accel(
        AccelKind::Bvh,
        &g.top_level_options(&BuildOptions::default()),
        Layout::default(),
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
    let flat_tree =
        flat.build_accel(AccelKind::Bvh, &BuildOptions::default(), Layout::default())?;
    let flat_ms = start.elapsed().as_secs_f64() * 1e3;
    let (flat_rates, flat_answers) =
        rates(&arbor(&flat_tree, &flat, &|h| h.prim), &workloads, a.runs);
    let start = std::time::Instant::now();
    let mut inst = g.clone();
    inst.rebuild_bottom_levels(AccelKind::Bvh, &BuildOptions::default())?;
    let top = inst.build_accel(
        AccelKind::Bvh,
        &inst.top_level_options(&BuildOptions::default()),
        Layout::default(),
    )?;
    let inst_ms = start.elapsed().as_secs_f64() * 1e3;
    let (inst_rates, inst_answers) = rates(&arbor(&top, &inst, &index), &workloads, a.runs);
    let agrees = |answers: &[Vec<Answer>]| {
        answers
            .iter()
            .zip(&flat_answers)
            .all(|(x, y)| agreement(y, x, frame.d).agrees())
    };
    rows.push(FlatRow {
        contender: "arbor instanced (bvh8 over bvh8)".to_string(),
        build_ms: inst_ms,
        bytes: top.bytes() + inst.instances.bottom_bytes(),
        mrays: inst_rates,
        agrees: agrees(&inst_answers),
    });
    rows.push(FlatRow {
        contender: "arbor flattened (bvh8)".to_string(),
        build_ms: flat_ms,
        bytes: flat_tree.bytes(),
        mrays: flat_rates,
        agrees: true,
    });
    if a.peers {
        rows.extend(peer_rows(a, &scene, &flat, &workloads, &agrees)?);
    }
    Ok(FlatComparison {
        scene: short(&a.flat),
        instances: g.instances.len(),
        triangles_seen: Primitives::len(&flat),
        rows,
    })
}

/// A tracer for [`rates`]: `accel` over `g`, answers named by `index`, timed as the batch
/// query alone.
fn arbor<'a>(
    accel: &'a dyn Query<SceneGeometry>,
    g: &'a SceneGeometry,
    index: &'a dyn Fn(&Hit) -> u32,
) -> impl Fn(&[Ray], bool) -> (Vec<Answer>, f64) + 'a {
    move |rays, shadow| {
        let t = trace_indexed(accel, g, rays, shadow, false, index);
        (t.answers, t.seconds)
    }
}

/// Embree's own instances and Embree over the flattened scene, on the same workloads.
#[cfg(feature = "peers")]
fn peer_rows(
    a: &Args,
    scene: &Scene,
    flat: &SceneGeometry,
    workloads: &[Vec<Ray>; 3],
    agrees: &dyn Fn(&[Vec<Answer>]) -> bool,
) -> Result<Vec<FlatRow>> {
    use arbor_bench::peers::embree_instanced;
    let mut rows = Vec::new();
    for (name, g) in [
        ("embree-medium instanced", &scene.geometry),
        ("embree-medium flattened", flat),
    ] {
        let start = std::time::Instant::now();
        let peer = embree_instanced(g, a.threads).map_err(anyhow::Error::msg)?;
        let build_ms = start.elapsed().as_secs_f64() * 1e3;
        let trace = |rays: &[Ray], shadow: bool| {
            let t = std::time::Instant::now();
            let answers = peer.trace(rays, shadow);
            (answers, t.elapsed().as_secs_f64())
        };
        let (mrays, answers) = rates(&trace, workloads, a.runs);
        rows.push(FlatRow {
            contender: name.to_string(),
            build_ms,
            bytes: peer.bytes().unwrap_or(0),
            mrays,
            agrees: agrees(&answers),
        });
    }
    Ok(rows)
}

#[cfg(not(feature = "peers"))]
fn peer_rows(
    _: &Args,
    _: &Scene,
    _: &SceneGeometry,
    _: &[Vec<Ray>; 3],
    _: &dyn Fn(&[Vec<Answer>]) -> bool,
) -> Result<Vec<FlatRow>> {
    anyhow::bail!(
        "--peers needs a build with the peers feature (cargo build --release --features peers)"
    )
}
