use anyhow::Result;
use arbor_bvh::{Bvh, Primitives, SahCosts};

use super::{build_accel, load_scene, BuildArgs};

#[derive(clap::Args)]
pub struct Args {
    /// An .obj file, a .toml scene file, or a built-in: default, seed, soup:N, spheres:N.
    pub scene: String,
    #[command(flatten)]
    pub build: BuildArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: Args) -> Result<()> {
    let mut scene = load_scene(&a.scene)?;
    let pool = a.build.pool()?;
    let (accel, build_ms) = pool.install(|| build_accel(&mut scene, &a.build))?;
    let g = &scene.geometry;
    let b = g.scene_bounds();
    let costs = SahCosts::default();
    // A wide tree keeps the binary tree's leaves; their statistics (and the binary depth)
    // come from the binary tree it was collapsed from, built again here.
    let stats = match accel.bvh() {
        Some(t) => Some(t.stats(costs)),
        None if accel.width() > 2 => Some(
            pool.install(|| Bvh::build_primitives_for_wide(&scene.geometry, &a.build.options()))?
                .stats(costs),
        ),
        None => None,
    };
    if a.json {
        let mut v = serde_json::json!({
            "scene": scene.name,
            "triangles": g.triangles.len(),
            "spheres": g.spheres.len(),
            "degenerate_triangles": g.degenerate_triangles(),
            "bounds_min": b.min.to_array(),
            "bounds_max": b.max.to_array(),
            "accel": a.build.accel.to_string(),
            "layout": accel.layout().to_string(),
            "build_ms": build_ms,
        });
        if !g.instances.is_empty() {
            let m = v.as_object_mut().expect("object");
            m.insert("instances".into(), g.instances.len().into());
            m.insert(
                "instanced_meshes".into(),
                g.instances.bottom_levels().len().into(),
            );
            m.insert(
                "triangles_seen".into(),
                (g.triangles.len() + g.instances.primitives_seen()).into(),
            );
            m.insert("bottom_bytes".into(), g.instances.bottom_bytes().into());
            m.insert(
                "all_bytes".into(),
                (accel.bytes() + g.instances.bottom_bytes()).into(),
            );
        }
        if let Some(s) = &stats {
            let m = v.as_object_mut().expect("object");
            m.insert("builder".into(), a.build.builder.to_string().into());
            m.insert("width".into(), accel.width().into());
            m.insert("isa".into(), accel.isa().to_string().into());
            m.insert("nodes".into(), accel.nodes().into());
            m.insert("leaves".into(), s.leaves.into());
            m.insert("depth".into(), s.depth.into());
            m.insert("min_leaf".into(), s.min_leaf.into());
            m.insert("max_leaf".into(), s.max_leaf.into());
            m.insert("mean_leaf".into(), s.mean_leaf.into());
            m.insert("leaf_histogram".into(), s.leaf_histogram.clone().into());
            m.insert(
                "sah_cost".into(),
                accel.sah_cost(costs).unwrap_or(0.0).into(),
            );
            // `bytes`: the tree alone for a binary tree (as before); `accel_bytes` with any
            // copy of the primitives, which a wide tree always has.
            let tree_bytes = if accel.width() == 2 {
                s.bytes
            } else {
                accel.bytes()
            };
            m.insert("bytes".into(), tree_bytes.into());
            m.insert("accel_bytes".into(), accel.bytes().into());
        }
        println!("{v}");
        return Ok(());
    }
    println!("scene      {}", scene.name);
    println!(
        "geometry   {} triangles ({} degenerate), {} spheres",
        g.triangles.len(),
        g.degenerate_triangles(),
        g.spheres.len()
    );
    if !g.instances.is_empty() {
        println!(
            "instances  {} of {} mesh(es): {} triangles seen, {} stored; mesh trees {} bytes, \
             all trees {} bytes",
            g.instances.len(),
            g.instances.bottom_levels().len(),
            g.triangles.len() + g.instances.primitives_seen(),
            g.triangles.len()
                + g.instances
                    .bottom_levels()
                    .iter()
                    .map(|l| l.prims.len())
                    .sum::<usize>(),
            g.instances.bottom_bytes(),
            accel.bytes() + g.instances.bottom_bytes()
        );
    }
    println!(
        "bounds     {:?} .. {:?}",
        b.min.to_array(),
        b.max.to_array()
    );
    if accel.width() > 2 {
        println!("builder    {} ({:.1} ms)", a.build.builder, build_ms);
        println!(
            "tree       {} wide, node tests on {}: {} nodes",
            accel.width(),
            accel.isa(),
            accel.nodes()
        );
        println!(
            "SAH cost   {:.3} (one traversal step per wide node; traversal cost {}, intersection cost {})",
            accel.sah_cost(costs).unwrap_or(0.0),
            costs.traversal,
            costs.intersection
        );
        println!(
            "bytes      {} ({:.1} per primitive), nodes and the leaf-ordered copy",
            accel.bytes(),
            accel.bytes() as f64 / Primitives::len(g).max(1) as f64
        );
    } else if let Some(s) = stats {
        println!("builder    {} ({:.1} ms)", a.build.builder, build_ms);
        println!(
            "nodes      {} ({} leaves), depth {}",
            s.nodes, s.leaves, s.depth
        );
        println!(
            "leaf size  min {}, mean {:.2}, max {}; histogram (size: leaves) {}",
            s.min_leaf,
            s.mean_leaf,
            s.max_leaf,
            s.leaf_histogram
                .iter()
                .enumerate()
                .filter(|(_, &n)| n > 0)
                .map(|(k, n)| format!("{k}: {n}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        println!(
            "SAH cost   {:.3} (traversal cost {}, intersection cost {})",
            s.sah_cost, costs.traversal, costs.intersection
        );
        println!(
            "bytes      {} ({:.1} per primitive); {} with the {} layout's copy",
            s.bytes,
            s.bytes as f64 / Primitives::len(g).max(1) as f64,
            accel.bytes(),
            accel.layout()
        );
    } else {
        println!("accel      brute force: no structure");
    }
    Ok(())
}
