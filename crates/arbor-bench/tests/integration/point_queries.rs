//! Point queries on every shared scene: closest points by the binary and the 8-wide tree
//! equal brute force's exactly (batch and single), and the tree's winding numbers are close
//! to the exact sum, on the same side of one half wherever the exact sum is clearly on one.
//!
//! The scenes live in `../shared/scenes` (or `$ARBOR_SCENES`); when they are absent the test
//! says so loudly and checks nothing.

use crate::common;

use arbor_bvh::{
    Aabb, BatchOptions, Brute, BuildOptions, Bvh, Isa, SplitMix64, TriangleBlocks, TriangleMesh,
    Vec3, WideBvh, WindingNumbers,
};

fn check_scene(dir: &std::path::Path, name: &str) {
    let obj = arbor_render::scene::load_obj(&dir.join(format!("{name}.obj"))).unwrap();
    let mesh = TriangleMesh::new(obj.triangles);
    let bvh = Bvh::build_primitives(&mesh, &BuildOptions::default()).unwrap();
    let wide = WideBvh::<8, TriangleBlocks>::over_triangles(&bvh, &mesh.triangles, Isa::best());
    let b = mesh
        .triangles
        .iter()
        .fold(Aabb::EMPTY, |b, t| b.union(t.bounds()));
    let (center, extent) = ((b.min + b.max) * 0.5, (b.max - b.min) * 1.2);
    let mut rng = SplitMix64::new(7);
    let mut random = || Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5;
    // Points in 1.2 times the box (as the Python benchmark draws them), and points just off
    // the surface, where the nearest triangles crowd together.
    let mut points: Vec<Vec3> = (0..48).map(|_| center + random() * extent).collect();
    let step = (mesh.triangles.len() / 24).max(1);
    points.extend(
        mesh.triangles
            .iter()
            .step_by(step)
            .map(|t| t.centroid() + random() * extent * 1e-3),
    );
    let batch = wide
        .closest_points(&mesh, &points, f32::INFINITY, &BatchOptions::threads(2))
        .unwrap();
    let binary = bvh
        .closest_points(&mesh, &points, f32::INFINITY, &BatchOptions::threads(2))
        .unwrap();
    for (i, &p) in points.iter().enumerate() {
        let want = Brute.closest_point(&mesh, p, f32::INFINITY);
        assert_eq!(
            batch.answers[i], want,
            "{name}: point {i} {p} (8-wide batch)"
        );
        assert_eq!(
            binary.answers[i], want,
            "{name}: point {i} {p} (binary batch)"
        );
        assert_eq!(
            wide.closest_point(&mesh, p, f32::INFINITY),
            want,
            "{name}: {p}"
        );
    }
    let winding = WindingNumbers::new(&bvh, &mesh);
    for &p in points.iter().step_by(4) {
        let (fast, exact) = (winding.at(p), Brute.winding_number(&mesh, p));
        assert!(
            (fast - exact).abs() < 0.05,
            "{name}: {p}: {fast} vs {exact}"
        );
        if (exact - 0.5).abs() > 0.1 {
            assert_eq!(
                winding.contains(p),
                exact > 0.5,
                "{name}: {p}: {fast} vs {exact}"
            );
        }
    }
}

macro_rules! scene_tests {
    ($($test:ident => $name:expr),* $(,)?) => {$(
        #[test]
        fn $test() {
            let Some(dir) = common::scenes_dir() else { return };
            check_scene(&dir, $name);
        }
    )*};
}

scene_tests! {
    suzanne => "suzanne",
    fandisk => "fandisk",
    stanford_bunny => "stanford-bunny",
    dabrovic_sponza => "dabrovic-sponza",
    sibenik => "sibenik",
    ogre => "ogre",
    igea => "igea",
    conference => "conference",
}
