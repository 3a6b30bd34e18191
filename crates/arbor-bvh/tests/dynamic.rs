//! Trees that change: insertion and removal, refit after deformation, and the optimiser.

use arbor_bvh::{
    brute, optimize, Aabb, BuildOptions, BuilderKind, Bvh, DynamicBvh, Hit, PreparedRay,
    Primitives, Ray, SahCosts, Triangle, TriangleMesh, Vec3,
};
use proptest::prelude::*;

fn vec3(range: f32) -> impl Strategy<Value = Vec3> {
    (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

fn soup(max: usize) -> impl Strategy<Value = Vec<Triangle>> {
    prop::collection::vec(
        (vec3(10.0), vec3(2.0), vec3(2.0)).prop_map(|(a, e1, e2)| Triangle::new(a, a + e1, a + e2)),
        1..max,
    )
}

fn rays() -> impl Strategy<Value = Vec<Ray>> {
    prop::collection::vec(
        (vec3(15.0), vec3(1.0)).prop_map(|(o, d)| Ray::new(o, d)),
        40,
    )
}

fn boxes(m: &TriangleMesh) -> Vec<Aabb> {
    m.triangles.iter().map(|t| t.bounds()).collect()
}

/// A mesh where only some triangles take part.
struct Masked<'a> {
    mesh: &'a TriangleMesh,
    present: &'a [bool],
}

impl Primitives for Masked<'_> {
    fn len(&self) -> usize {
        self.mesh.len()
    }
    fn bounds(&self, i: usize) -> Aabb {
        self.mesh.bounds(i)
    }
    fn intersect(&self, i: u32, r: &PreparedRay, hit: &mut Hit) -> bool {
        self.present[i as usize] && self.mesh.intersect(i, r, hit)
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn insertion_and_removal_answer_as_brute_force(
        tris in soup(200),
        removals in prop::collection::vec(any::<prop::sample::Index>(), 0..100),
        shift in vec3(3.0),
        rays in rays(),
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
            prop_assert_eq!(bvh.closest_hit(&masked, r), brute::closest_hit(&masked, r, None));
            prop_assert_eq!(bvh.any_hit(&masked, r), brute::any_hit(&masked, r, None));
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
            prop_assert_eq!(bvh.closest_hit(&mesh, r), brute::closest_hit(&mesh, r, None));
        }
    }

    #[test]
    fn refit_after_deformation_answers_as_brute_force(
        tris in soup(200),
        moves in prop::collection::vec(vec3(4.0), 200),
        rays in rays(),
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
                prop_assert_eq!(bvh.closest_hit(&moved, r), brute::closest_hit(&moved, r, None));
                prop_assert_eq!(bvh.any_hit(&moved, r), brute::any_hit(&moved, r, None));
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
    fn optimised_trees_answer_as_brute_force(tris in soup(300), rays in rays()) {
        let mesh = TriangleMesh::new(tris);
        for &b in BuilderKind::ALL {
            let mut o = BuildOptions::new(b);
            o.optimize = true;
            let bvh = Bvh::build_primitives(&mesh, &o).unwrap();
            bvh.validate(&boxes(&mesh)).unwrap();
            for r in &rays {
                prop_assert_eq!(bvh.closest_hit(&mesh, r), brute::closest_hit(&mesh, r, None));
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
        let (opt, before, after) = optimize(&bvh, SahCosts::default());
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
