use std::path::PathBuf;

use anyhow::{Context, Result};
use arbor_bvh::{Primitives, SahCosts};
use serde::Serialize;

use super::{build_accel, load_scene, parse_packet, BuildArgs};
use arbor_bench::trace::{packet_options, strided, trace, trace_with, write_answers};
use arbor_bench::workloads::{generate, ray_hash, Frame, Workload};

#[derive(clap::Args)]
pub struct Args {
    /// An .obj file, a .toml scene file, or a built-in: default, seed, soup:N, spheres:N.
    pub scene: String,
    /// Which ray set of WORKLOADS.md.
    #[arg(long)]
    pub workload: Workload,
    #[command(flatten)]
    pub build: BuildArgs,
    /// Trace only N rays, every k-th with k = total / N (for brute force on large scenes).
    #[arg(long)]
    pub rays: Option<usize>,
    /// Timed runs after one warm-up; the median is reported.
    #[arg(long, default_value_t = 1)]
    pub runs: usize,
    /// Write the answers in the dump format of WORKLOADS.md.
    #[arg(long)]
    pub answers: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Rays a packet: 1 traces single rays; 8 or 16 trace packets of neighbouring rays (the
    /// whole primary workload in tiles of 4 x 2 or 4 x 4 pixels; other rays in the order
    /// given). The answers are the same.
    #[arg(long, default_value_t = 1, value_parser = parse_packet)]
    pub packet: usize,
}

/// What `arbor trace --json` prints: a public contract, extend it, never break it.
#[derive(Serialize)]
struct Report {
    scene: String,
    triangles: usize,
    primitives: usize,
    accel: String,
    builder: String,
    /// `indexed` or `ordered` (see `--layout`).
    layout: String,
    workload: String,
    rays: usize,
    /// Every `ray_stride`-th ray of the workload was traced (1: all of them).
    ray_stride: usize,
    threads: usize,
    runs: usize,
    build_ms: f64,
    trace_ms: f64,
    trace_ms_min: f64,
    trace_ms_max: f64,
    mrays_per_s: f64,
    hits: u64,
    t_sum: f64,
    /// FNV-1a hash of the whole workload's rays, as in WORKLOADS.md.
    ray_hash: String,
    nodes: usize,
    bytes: usize,
    sah_cost: f64,
    box_tests_per_ray: f64,
    prim_tests_per_ray: f64,
    /// Children per node of the tree traced: 2, 4 or 8 (0 for brute force).
    width: usize,
    /// The instruction set the node tests ran on: `scalar`, `sse`, `avx2` or `avx512`.
    isa: String,
    /// Rays a packet (`--packet`): 1 for single rays.
    packet: usize,
}

pub fn run(a: Args) -> Result<()> {
    anyhow::ensure!(a.runs >= 1, "--runs must be at least 1");
    let mut scene = load_scene(&a.scene)?;
    let pool = a.build.pool()?;
    let frame = Frame::of(&scene.geometry);
    let all = generate(a.workload, &frame);
    let hash = ray_hash(&all);
    let (rays, stride) = match a.rays {
        Some(0) => anyhow::bail!("--rays must be at least 1"),
        Some(n) => strided(&all, n),
        None => (all, 1),
    };
    let (accel, build_ms) = pool.install(|| build_accel(&mut scene, &a.build))?;
    let g = &scene.geometry;
    let index = g.flat_index();
    let shadow = a.workload.is_shadow();
    // One warm-up, then the timed runs; the counted pass is separate and untimed.
    let options = packet_options(a.packet, &rays, a.workload);
    let run = || trace_with(&accel, g, &rays, shadow, &options, &index);
    let mut traced = pool.install(run);
    let mut times = Vec::with_capacity(a.runs);
    for _ in 0..a.runs {
        traced = pool.install(run);
        times.push(traced.seconds * 1e3);
    }
    times.sort_by(f64::total_cmp);
    let trace_ms = arbor_bench::median(&times).expect("--runs is at least 1");
    let counted = pool.install(|| trace(&accel, g, &rays, shadow, true));
    let (hits, t_sum) = traced.checksum();
    if let Some(path) = &a.answers {
        write_answers(path, &traced.answers)
            .with_context(|| format!("cannot write answers to {}", path.display()))?;
    }
    let n = rays.len().max(1) as f64;
    let is_tree = accel.width() > 0;
    let report = Report {
        scene: scene.name.clone(),
        triangles: g.triangles.len(),
        primitives: g.len(),
        accel: a.build.accel.to_string(),
        builder: if is_tree {
            a.build.builder.to_string()
        } else {
            "none".to_string()
        },
        layout: accel.layout().to_string(),
        workload: a.workload.to_string(),
        rays: rays.len(),
        ray_stride: stride,
        threads: pool.current_num_threads(),
        runs: a.runs,
        build_ms,
        trace_ms,
        trace_ms_min: times[0],
        trace_ms_max: times[times.len() - 1],
        mrays_per_s: rays.len() as f64 / (trace_ms / 1e3) / 1e6,
        hits,
        t_sum,
        ray_hash: format!("{hash:016x}"),
        nodes: accel.nodes(),
        bytes: accel.bytes(),
        sah_cost: accel.sah_cost(SahCosts::default()).unwrap_or(0.0),
        box_tests_per_ray: counted.stats.box_tests as f64 / n,
        prim_tests_per_ray: counted.stats.prim_tests as f64 / n,
        width: accel.width(),
        isa: accel.isa().to_string(),
        packet: a.packet,
    };
    if a.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        let r = &report;
        println!(
            "{} ({} triangles), {} rays of {}{}: {} {}",
            r.scene,
            r.triangles,
            r.rays,
            r.workload,
            if stride > 1 {
                format!(" (every {stride}th)")
            } else {
                String::new()
            },
            r.accel,
            r.builder
        );
        println!(
            "  build {:.1} ms, {} nodes ({} wide, {}), {} bytes, SAH cost {:.2}",
            r.build_ms, r.nodes, r.width, r.isa, r.bytes, r.sah_cost
        );
        println!(
            "  trace {:.1} ms (median of {}) on {} threads{}: {:.2} Mrays/s",
            r.trace_ms,
            r.runs,
            r.threads,
            if r.packet > 1 {
                format!(", packets of {}", r.packet)
            } else {
                String::new()
            },
            r.mrays_per_s
        );
        println!(
            "  {:.1} box tests and {:.1} primitive tests per ray",
            r.box_tests_per_ray, r.prim_tests_per_ray
        );
        println!(
            "  hits {}, t_sum {:.6}, ray_hash {}",
            r.hits, r.t_sum, r.ray_hash
        );
    }
    Ok(())
}
