//! Median build time of each builder over a scene, from its primitives (the input included): `cargo run --release --example buildtime -- SCENE [RUNS]`.
//! With `WIDE=1`, the tree built is the binary one a wide tree is collapsed from, and the
//! median times of the 8-wide collapse with its triangle blocks and of the build's input
//! (boxes and centroids), which a traced tree pays as well, follow.
use arbor_bvh::{
    BuildInput, BuildOptions, Builder, BuilderKind, Bvh, Isa, SahCosts, TriangleBlocks, WideBvh,
};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scene = arbor_render::Scene::load(&args[1]).expect("scene");
    let runs: usize = args.get(2).map_or(7, |r| r.parse().expect("runs"));
    let input = BuildInput::from_primitives(&scene.geometry).expect("input");
    let only = std::env::var("ONLY").ok();
    let wide = std::env::var("WIDE").is_ok();
    for &b in BuilderKind::ALL
        .iter()
        .filter(|b| only.as_deref().is_none_or(|o| o == b.name()))
    {
        let mut opt = BuildOptions::new(b);
        opt.optimize = std::env::var("OPTIMIZE").is_ok();
        opt.builder = match opt.builder {
            Builder::Ploc { radius } => Builder::Ploc {
                radius: std::env::var("RADIUS").map_or(radius, |r| r.parse().unwrap()),
            },
            Builder::Sah { bins } => Builder::Sah {
                bins: std::env::var("BINS").map_or(bins, |b| b.parse().unwrap()),
            },
            b => b,
        };
        let mut times = Vec::new();
        let mut bvh = Bvh::default();
        for _ in 0..runs {
            let t = std::time::Instant::now();
            bvh = if wide {
                Bvh::build_primitives_for_wide(&scene.geometry, &opt)
            } else {
                Bvh::build_primitives(&scene.geometry, &opt)
            }
            .expect("build");
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        times.sort_by(f64::total_cmp);
        println!(
            "{:10} {:8.2} ms (min {:.2})  SAH {:.3}  references {:.3} per primitive",
            b.name(),
            times[runs / 2],
            times[0],
            bvh.sah_cost(SahCosts::default()),
            bvh.order.len() as f64 / input.len().max(1) as f64
        );
        if wide {
            let median = |f: &dyn Fn()| {
                let mut t: Vec<f64> = (0..runs)
                    .map(|_| {
                        let start = std::time::Instant::now();
                        f();
                        start.elapsed().as_secs_f64() * 1e3
                    })
                    .collect();
                t.sort_by(f64::total_cmp);
                t[runs / 2]
            };
            let input_ms = median(&|| {
                BuildInput::from_primitives(&scene.geometry).expect("input");
            });
            let wide_ms = median(&|| {
                WideBvh::<8, TriangleBlocks>::over_triangles(
                    &bvh,
                    &scene.geometry.triangles,
                    Isa::best(),
                );
            });
            let wide_sah = WideBvh::<8, TriangleBlocks>::over_triangles(
                &bvh,
                &scene.geometry.triangles,
                Isa::best(),
            )
            .sah_cost(SahCosts::default());
            println!(
                "{:10} input {input_ms:.2} ms, bvh8 collapse and blocks {wide_ms:.2} ms, bvh8 SAH {wide_sah:.3}",
                ""
            );
        }
    }
}
