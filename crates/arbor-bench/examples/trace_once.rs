//! Trace a strided sample of one workload once, with the library's batch query and nothing
//! else, so that `valgrind --tool=callgrind --toggle-collect='*query::batch::run*'` counts the
//! instructions of the queries alone (scripts/instructions-per-ray runs it):
//! `cargo run --release --example trace_once -- SCENE WORKLOAD ACCEL RAYS [PACKET]` (with
//! PACKET 8 or 16 the rays go in packets; all rays of the primary workload in tiles).

use arbor_bench::trace::{packet_options, strided, trace_with};
use arbor_bench::workloads::{generate, Frame, Workload};
use arbor_bvh::{AccelKind, BuildOptions, Layout};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(
        args.len() == 5 || args.len() == 6,
        "usage: trace_once SCENE WORKLOAD ACCEL RAYS [PACKET]"
    );
    let scene = arbor_render::Scene::load(&args[1])?;
    let workload: Workload = args[2].parse().map_err(anyhow::Error::msg)?;
    let kind: AccelKind = args[3].parse().map_err(anyhow::Error::msg)?;
    let n: usize = args[4].parse()?;
    let packet: usize = args.get(5).map_or(Ok(1), |p| p.parse())?;
    let g = &scene.geometry;
    let accel = g.build_accel(kind, &BuildOptions::default(), Layout::default())?;
    let (rays, _) = strided(&generate(workload, &Frame::of(g)), n);
    let traced = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()?
        .install(|| {
            let options = packet_options(packet, &rays, workload);
            trace_with(&accel, g, &rays, workload.is_shadow(), &options, &|h| {
                h.prim
            })
        });
    let (hits, _) = traced.checksum();
    println!(
        "{} rays, {hits} hits, {} on {}",
        rays.len(),
        kind,
        accel.isa()
    );
    Ok(())
}
