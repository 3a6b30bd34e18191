//! `sbvh`: spatial splits cut primitives between leaves, within the reference budget, and
//! every query still gives brute force's answers, each primitive once.

use crate::common;

use arbor_bvh::{
    AccelKind, Brute, BuildInput, BuildOptions, Builder, BuilderKind, Bvh, Isa, Layout, Query, Ray,
    SahCosts, SplitMix64, Triangle, TriangleBlocks, TriangleMesh, Vec3, WideBvh,
};
use common::{boxes, rays};
use proptest::prelude::*;

/// Long thin triangles across a 20-unit box, in every direction: their boxes overlap so
/// much that no partition of whole triangles separates them, which is what spatial splits
/// are for.
fn slivers(seed: u64, n: usize) -> TriangleMesh {
    let mut rng = SplitMix64::new(seed);
    let mut v = |s: f32| {
        Vec3::new(
            rng.next_f32() - 0.5,
            rng.next_f32() - 0.5,
            rng.next_f32() - 0.5,
        ) * s
    };
    TriangleMesh::new(
        (0..n)
            .map(|_| {
                let a = v(20.0);
                let b = v(20.0);
                Triangle::new(a, b, a + v(0.3))
            })
            .collect(),
    )
}

/// Rays aimed at random points on the triangles, from random points around them: every one
/// should find a triangle no farther than its target, so a piece left out of a leaf's box
/// (a cut that is not conservative) shows as a miss.
fn rays_at(mesh: &TriangleMesh, seed: u64, per_triangle: usize) -> Vec<Ray> {
    let mut rng = SplitMix64::new(seed);
    let mut out = Vec::new();
    for t in &mesh.triangles {
        for _ in 0..per_triangle {
            let (mut u, mut v) = (rng.next_f32(), rng.next_f32());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let target = t.v[0] + (t.v[1] - t.v[0]) * u + (t.v[2] - t.v[0]) * v;
            let from = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 40.0 - 20.0;
            out.push(Ray::new(from, target - from));
        }
    }
    out
}

fn sbvh(duplication: u32) -> BuildOptions {
    BuildOptions {
        builder: Builder::Sbvh { duplication },
        ..BuildOptions::new(BuilderKind::Sbvh)
    }
}

#[test]
fn spatial_splits_cut_slivers_within_the_budget_and_lower_the_sah_cost() {
    let mesh = slivers(1, 2000);
    let n = mesh.triangles.len();
    let sah = Bvh::build_primitives(&mesh, &BuildOptions::new(BuilderKind::Sah)).unwrap();
    for duplication in [10, 30, 100] {
        let bvh = Bvh::build_primitives(&mesh, &sbvh(duplication)).unwrap();
        bvh.validate(&boxes(&mesh)).unwrap();
        let refs = bvh.order.len();
        assert!(refs > n, "{duplication} %: no primitive was cut");
        assert!(
            refs <= n + n * duplication as usize / 100,
            "{duplication} %: {refs} references for {n} primitives"
        );
        let (cost, sah_cost) = (
            bvh.sah_cost(SahCosts::default()),
            sah.sah_cost(SahCosts::default()),
        );
        // At 10 % the cuts hardly fit: a sliver crosses most planes, so cutting a node's
        // references adds about half of them again, above its share of the budget, and
        // the few cuts made change the cost by a few parts in ten thousand either way.
        // From the default budget on, they must pay.
        assert!(
            duplication < 30 || cost < sah_cost,
            "{duplication} %: SAH {cost} against sah's {sah_cost}"
        );
    }
    // No budget, no cuts: every primitive once.
    let none = Bvh::build_primitives(&mesh, &sbvh(0)).unwrap();
    assert_eq!(none.order.len(), n);
    none.validate(&boxes(&mesh)).unwrap();
}

#[test]
fn the_build_is_the_same_whatever_the_thread_count() {
    let mesh = slivers(2, 20000);
    let build = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| Bvh::build_primitives(&mesh, &sbvh(30)).unwrap())
    };
    assert_eq!(build(1), build(3));
}

#[test]
fn a_tree_over_boxes_alone_cuts_the_boxes() {
    // Without the primitives, `Bvh::build` cuts the boxes themselves: still a valid tree
    // whose leaves hold every primitive, and whose queries are exact.
    let mesh = slivers(3, 1000);
    let input = BuildInput::from_primitives(&mesh).unwrap();
    let bvh = Bvh::build(&input, &sbvh(30));
    bvh.validate(&input.boxes).unwrap();
    assert!(bvh.order.len() > mesh.triangles.len());
    for r in rays_at(&mesh, 9, 4) {
        assert_eq!(bvh.closest_hit(&mesh, &r), Brute.closest_hit(&mesh, &r));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// Closest, any and all hits of every structure built with spatial splits equal brute
    /// force's: the binary tree in both layouts, and the wide trees on every ISA.
    #[test]
    fn every_query_over_spatial_splits_is_brute_forces(seed in 0u64..1000, rays in rays(200)) {
        let mesh = slivers(seed, 600);
        let o = sbvh(30);
        let bvh = Bvh::build_primitives(&mesh, &o).unwrap();
        prop_assert!(bvh.order.len() > mesh.triangles.len());
        let mut structures: Vec<(String, Box<dyn Query<TriangleMesh>>)> = Vec::new();
        for (k, l) in [
            (AccelKind::Bvh2, Layout::Indexed),
            (AccelKind::Bvh2, Layout::Ordered),
        ] {
            structures.push((
                format!("{k:?} {l:?}"),
                Box::new(mesh.build_accel(k, &o, l).unwrap()),
            ));
        }
        for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
            let w4 = WideBvh::<4, TriangleBlocks>::over_triangles(&bvh, &mesh.triangles, isa);
            let w8 = WideBvh::<8, TriangleBlocks>::over_triangles(&bvh, &mesh.triangles, isa);
            w4.validate(&boxes(&mesh)).unwrap();
            w8.validate(&boxes(&mesh)).unwrap();
            structures.push((format!("bvh4 {isa}"), Box::new(w4)));
            structures.push((format!("bvh8 {isa}"), Box::new(w8)));
        }
        for r in rays.iter().chain(&rays_at(&mesh, seed, 4)) {
            let want = Brute.closest_hit(&mesh, r);
            for (name, s) in &structures {
                prop_assert_eq!(s.closest_hit(&mesh, r), want, "{}", name);
                prop_assert_eq!(s.any_hit(&mesh, r), want.is_some(), "{}", name);
            }
            // Each primitive once, though it may sit in several leaves.
            prop_assert_eq!(bvh.all_hits(&mesh, r, 64), Brute.all_hits(&mesh, r, 64));
        }
    }
}
