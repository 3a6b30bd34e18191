//! Trees that change: insertion and removal, refit after deformation, and the optimiser.

use crate::common;

use arbor_bvh::{
    optimize, Aabb, Brute, BuildOptions, BuilderKind, Bvh, DynamicBvh, Primitives, Query, SahCosts,
    Triangle, TriangleMesh, Vec3,
};
use common::{boxes, rays, soup, vec3, Masked};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn insertion_and_removal_answer_as_brute_force(
        tris in soup(1, 200),
        removals in prop::collection::vec(any::<prop::sample::Index>(), 0..100),
        shift in vec3(3.0),
        rays in rays(40),
    ) {
        let mut mesh = TriangleMesh::new(tris);
        let n = mesh.len();
        let mut t = DynamicBvh::new();
        for (i, b) in boxes(&mesh).into_iter().enumerate() {
            t.insert(i as u32, b).unwrap();
        }
        t.validate().unwrap();
        let mut present = vec![true; n];
        for r in &removals {
            let i = r.index(n);
            prop_assert_eq!(t.remove(i as u32), present[i]);
            present[i] = false;
        }
        t.validate().unwrap();
        prop_assert_eq!(t.len(), present.iter().filter(|&&p| p).count());
        let masked = Masked { mesh: &mesh, present: &present };
        let bvh = t.to_bvh(SahCosts::default(), 4);
        for r in &rays {
            prop_assert_eq!(bvh.closest_hit(&masked, r), Brute.closest_hit(&masked, r));
            prop_assert_eq!(bvh.any_hit(&masked, r), Brute.any_hit(&masked, r));
        }
        // Put the removed ones back somewhere else: the tree holds all again and validates.
        for (i, p) in present.iter().enumerate() {
            if !p {
                let tri = &mut mesh.triangles[i];
                tri.v = tri.v.map(|v| v + shift);
                t.insert(i as u32, tri.bounds()).unwrap();
            }
        }
        t.validate().unwrap();
        let bvh = t.to_bvh(SahCosts::default(), 4);
        bvh.validate(&boxes(&mesh)).unwrap();
        for r in &rays {
            prop_assert_eq!(bvh.closest_hit(&mesh, r), Brute.closest_hit(&mesh, r));
        }
    }

    #[test]
    fn refit_after_deformation_answers_as_brute_force(
        tris in soup(1, 200),
        moves in prop::collection::vec(vec3(4.0), 200),
        rays in rays(40),
    ) {
        let original = TriangleMesh::new(tris);
        let mut moved = original.clone();
        for (t, d) in moved.triangles.iter_mut().zip(&moves) {
            t.v = [t.v[0] + *d, t.v[1] - *d * 0.5, t.v[2] + Vec3::new(d.z, d.y, d.x)];
        }
        for &b in BuilderKind::ALL {
            let mut bvh = Bvh::build_primitives(&original, &BuildOptions::new(b)).unwrap();
            bvh.refit_primitives(&moved);
            bvh.validate(&boxes(&moved)).unwrap();
            for r in &rays {
                prop_assert_eq!(bvh.closest_hit(&moved, r), Brute.closest_hit(&moved, r));
                prop_assert_eq!(bvh.any_hit(&moved, r), Brute.any_hit(&moved, r));
            }
        }
        // The dynamic tree refits too.
        let mut t = DynamicBvh::new();
        for (i, b) in boxes(&original).into_iter().enumerate() {
            t.insert(i as u32, b).unwrap();
        }
        t.refit(&boxes(&moved));
        t.validate().unwrap();
    }

    #[test]
    fn optimised_trees_answer_as_brute_force(tris in soup(1, 300), rays in rays(40)) {
        let mesh = TriangleMesh::new(tris);
        for &b in BuilderKind::ALL {
            let mut o = BuildOptions::new(b);
            o.optimize = true;
            let bvh = Bvh::build_primitives(&mesh, &o).unwrap();
            bvh.validate(&boxes(&mesh)).unwrap();
            for r in &rays {
                prop_assert_eq!(bvh.closest_hit(&mesh, r), Brute.closest_hit(&mesh, r));
            }
        }
    }
}

#[test]
fn optimiser_does_not_make_the_tree_worse() {
    let tris: Vec<Triangle> = (0..3000)
        .map(|i| {
            let f = i as f32;
            let c = Vec3::new(
                (f * 0.618).fract(),
                (f * 0.414).fract(),
                (f * 0.732).fract(),
            ) * 50.0;
            Triangle::new(c, c + Vec3::X, c + Vec3::Y)
        })
        .collect();
    let mesh = TriangleMesh::new(tris);
    for &b in BuilderKind::ALL {
        let bvh = Bvh::build_primitives(&mesh, &BuildOptions::new(b)).unwrap();
        let arbor_bvh::Optimized {
            bvh: opt,
            cost_before: before,
            cost_after: after,
        } = optimize(&bvh, SahCosts::default());
        assert!((before - bvh.sah_cost(SahCosts::default())).abs() < 1e-6 * before);
        assert!(after <= before * (1.0 + 1e-6), "{b}: {before} -> {after}");
        assert!((opt.sah_cost(SahCosts::default()) - after).abs() < 1e-3 * after);
        opt.validate(&boxes(&mesh)).unwrap();
    }
}

#[test]
fn dynamic_tree_refuses_bad_boxes_and_handles_absent_primitives() {
    let mut t = DynamicBvh::new();
    assert!(t
        .insert(0, Aabb::new(Vec3::ZERO, Vec3::splat(f32::NAN)))
        .is_err());
    assert!(t.insert(0, Aabb::EMPTY).is_err());
    assert!(!t.remove(5));
    t.insert(3, Aabb::new(Vec3::ZERO, Vec3::ONE)).unwrap();
    t.insert(3, Aabb::new(Vec3::ONE, Vec3::splat(2.0))).unwrap(); // moves it
    assert_eq!(t.len(), 1);
    t.validate().unwrap();
    assert!(t.remove(3));
    assert!(t.is_empty());
    t.validate().unwrap();
    assert!(t.to_bvh(SahCosts::default(), 4).nodes.is_empty());
}
