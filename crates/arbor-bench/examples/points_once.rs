//! Closest points of random points once, on one thread, with the library's batch query and
//! nothing else, so that `valgrind --tool=callgrind --toggle-collect='*closest_points_by*'`
//! counts the instructions of the queries alone:
//! `cargo run --release --example points_once -- SCENE POINTS [bvh2|bvh8]`. The points are
//! uniform in the scene's box grown 1.2 times about its centre (as the Python benchmark's).
//! `RUNS=k` runs the query k times and prints the median time; `THREADS=t` uses t threads;
//! `ARBOR_ISA` chooses the 8-wide tree's ISA; `QUERY=contain` times inside/outside (the
//! winding numbers) instead.

use arbor_bvh::{
    Aabb, BatchOptions, BuildOptions, BuilderKind, Bvh, Isa, SplitMix64, TriangleBlocks,
    TriangleMesh, Vec3, WideBvh, WindingNumbers,
};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(
        args.len() == 3 || args.len() == 4,
        "usage: points_once SCENE POINTS [bvh2|bvh8]"
    );
    let scene = arbor_render::Scene::load(&args[1])?;
    let n: usize = args[2].parse()?;
    let wide = args.get(3).is_none_or(|a| a == "bvh8");
    let mesh = &TriangleMesh::new(scene.geometry.triangles.clone());
    let bvh = Bvh::build_primitives(mesh, &BuildOptions::new(BuilderKind::Sah))?;
    let bounds = mesh
        .triangles
        .iter()
        .fold(Aabb::EMPTY, |a, t| a.union(t.bounds()));
    let (centre, extent) = (bounds.center(), bounds.extent() * 1.2);
    let mut rng = SplitMix64::new(1);
    let points: Vec<Vec3> = (0..n)
        .map(|_| {
            let u = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
            centre + (u - Vec3::splat(0.5)) * extent
        })
        .collect();
    let threads: usize = std::env::var("THREADS").map_or(Ok(1), |t| t.parse())?;
    let runs: usize = std::env::var("RUNS").map_or(Ok(1), |t| t.parse())?;
    let options = BatchOptions::threads(threads);
    let tree = WideBvh::<8, TriangleBlocks>::over_triangles(
        &bvh,
        &mesh.triangles,
        Isa::from_env().map_err(anyhow::Error::msg)?,
    );
    if std::env::var("QUERY").is_ok_and(|q| q == "contain") {
        let winding = WindingNumbers::new(&bvh, mesh);
        let found = timed(runs, || winding.contain(&points, &options))?;
        let inside = found.answers.iter().filter(|&&a| a).count();
        println!("{n} points, {inside} inside");
        return Ok(());
    }
    let found = timed(runs, || {
        if wide {
            tree.closest_points(mesh, &points, f32::INFINITY, &options)
        } else {
            bvh.closest_points(mesh, &points, f32::INFINITY, &options)
        }
    })?;
    let sum: f64 = found
        .answers
        .iter()
        .flatten()
        .map(|h| h.distance as f64)
        .sum();
    println!("{n} points, distance sum {sum:.6}");
    Ok(())
}

/// The last answer of `query` run `runs` times (at least once), printing the median time
/// when there was more than one run.
fn timed<T, E: Into<anyhow::Error>>(
    runs: usize,
    mut query: impl FnMut() -> Result<T, E>,
) -> anyhow::Result<T> {
    let mut times = Vec::new();
    let mut found = None;
    for _ in 0..runs.max(1) {
        let start = std::time::Instant::now();
        found = Some(query().map_err(Into::into)?);
        times.push(start.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    if runs > 1 {
        eprintln!("median {:.2} ms of {runs} runs", times[runs / 2]);
    }
    Ok(found.expect("at least one run"))
}
