//! Trace a strided sample of one workload once with a peer library (Embree, obvhs), so that
//! `valgrind --tool=callgrind --toggle-collect='*Peer*trace*'` counts its queries' instructions:
//! `cargo run --release --features peers --example peer_once -- SCENE WORKLOAD PEER RAYS`.

use arbor_bench::trace::strided;
use arbor_bench::workloads::{generate, Frame, Workload};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(args.len() == 5, "usage: peer_once SCENE WORKLOAD PEER RAYS");
    let scene = arbor_render::Scene::load(&args[1])?;
    let workload: Workload = args[2].parse().map_err(anyhow::Error::msg)?;
    let n: usize = args[4].parse()?;
    let g = &scene.geometry;
    let kind = arbor_bench::peers::all()
        .into_iter()
        .find(|k| k.id.name() == args[3])
        .ok_or_else(|| anyhow::anyhow!("no peer {}", args[3]))?;
    let peer = (kind.build)(&g.triangles, 1).map_err(anyhow::Error::msg)?;
    let (rays, _) = strided(&generate(workload, &Frame::of(g)), n);
    let answers = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()?
        .install(|| peer.trace(&rays, workload.is_shadow()));
    let hits = answers.iter().filter(|a| a.t.is_finite()).count();
    println!("{} rays, {hits} hits on {}", rays.len(), args[3]);
    Ok(())
}
