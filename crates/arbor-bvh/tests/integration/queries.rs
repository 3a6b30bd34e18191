//! Accelerated queries return what brute force returns.

use crate::common;

use arbor_bvh::{
    Aabb, Accel, AccelKind, BatchError, BatchOptions, Brute, BuildOptions, BuilderKind, Bvh,
    DynamicBvh, Hit, Indexed, Isa, Layout, Node, OrderedBvh, PreparedRay, Query, Ray, Sphere,
    Triangle, TriangleBlocks, TriangleMesh, ValidationError, Vec3, WideBvh, WindingNumbers,
};
use common::{boxes, rays, soup, Masked};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn bvh_matches_brute_force(tris in soup(0, 300), rays in rays(50)) {
        let mesh = TriangleMesh::new(tris);
        for &b in BuilderKind::ALL {
            let bvh = Bvh::build_primitives(&mesh, &BuildOptions::new(b)).unwrap();
            let boxes: Vec<_> = mesh.triangles.iter().map(|t| t.bounds()).collect();
            bvh.validate(&boxes).unwrap();
            for r in &rays {
                // Same primitive and bit-identical t: ties break by index in both.
                prop_assert_eq!(bvh.closest_hit(&mesh, r), Brute.closest_hit(&mesh, r));
                prop_assert_eq!(bvh.any_hit(&mesh, r), Brute.any_hit(&mesh, r));
            }
        }
    }

    /// Every structure behind the one interface gives brute force's answers: the tree in
    /// both layouts, the dynamic tree queried in place, and `Accel` over each.
    #[test]
    fn every_structure_matches_brute_force(tris in soup(0, 200), rays in rays(50)) {
        let mesh = TriangleMesh::new(tris);
        let o = BuildOptions::default();
        let bvh = Bvh::build_primitives(&mesh, &o).unwrap();
        let ordered = OrderedBvh::new(bvh.clone(), &mesh);
        let mut dynamic = DynamicBvh::new();
        for (i, b) in boxes(&mesh).into_iter().enumerate() {
            dynamic.insert(i as u32, b).unwrap();
        }
        let accels: Vec<Accel<TriangleMesh>> = [
            (AccelKind::Bvh2, Layout::Indexed),
            (AccelKind::Bvh2, Layout::Ordered),
            (AccelKind::Bvh4, Layout::Ordered),
            (AccelKind::Bvh8, Layout::Ordered),
            (AccelKind::Bvh, Layout::Ordered),
            (AccelKind::Brute, Layout::Ordered),
        ]
        .into_iter()
        .map(|(k, l)| mesh.build_accel(k, &o, l).unwrap())
        .collect();
        let mut structures: Vec<(String, &dyn Query<TriangleMesh>)> = vec![
            ("bvh".into(), &bvh),
            ("ordered".into(), &ordered),
            ("dynamic".into(), &dynamic),
        ];
        for a in &accels {
            structures.push(("accel".into(), a));
        }
        // Every width on every ISA this machine has, the scalar reference included.
        let isas: Vec<Isa> = Isa::ALL.into_iter().filter(|i| i.available()).collect();
        // Leaves of any primitive set, and triangles in SIMD blocks.
        let w4: Vec<WideBvh<4, Indexed<TriangleMesh>>> =
            isas.iter().map(|&i| WideBvh::new(&bvh, &mesh, i)).collect();
        let w8: Vec<WideBvh<8, Indexed<TriangleMesh>>> =
            isas.iter().map(|&i| WideBvh::new(&bvh, &mesh, i)).collect();
        let b4: Vec<WideBvh<4, TriangleBlocks>> = isas
            .iter()
            .map(|&i| WideBvh::over_triangles(&bvh, &mesh.triangles, i))
            .collect();
        let b8: Vec<WideBvh<8, TriangleBlocks>> = isas
            .iter()
            .map(|&i| WideBvh::over_triangles(&bvh, &mesh.triangles, i))
            .collect();
        for w in &w4 {
            w.validate(&boxes(&mesh)).unwrap();
            structures.push((format!("bvh4 {}", w.isa()), w));
        }
        for w in &w8 {
            w.validate(&boxes(&mesh)).unwrap();
            structures.push((format!("bvh8 {}", w.isa()), w));
        }
        for w in &b4 {
            w.validate(&boxes(&mesh)).unwrap();
            structures.push((format!("bvh4 blocks {}", w.isa()), w));
        }
        for w in &b8 {
            w.validate(&boxes(&mesh)).unwrap();
            structures.push((format!("bvh8 blocks {}", w.isa()), w));
        }
        for r in &rays {
            let want = Brute.closest_hit(&mesh, r);
            for (name, s) in &structures {
                prop_assert_eq!(s.closest_hit(&mesh, r), want, "{}", name);
                prop_assert_eq!(s.any_hit(&mesh, r), want.is_some(), "{}", name);
            }
        }
    }

    /// A query continued from another structure's hit finds the nearest over both: a tree
    /// over the first half of a mesh, then one over the second half, equals brute force over
    /// the whole.
    #[test]
    fn a_query_continues_from_a_given_hit(tris in soup(2, 200), rays in rays(50)) {
        let mesh = TriangleMesh::new(tris);
        let n = mesh.triangles.len();
        let first: Vec<bool> = (0..n).map(|i| i < n / 2).collect();
        let second: Vec<bool> = first.iter().map(|&p| !p).collect();
        let a = Masked { mesh: &mesh, present: &first };
        let b = Masked { mesh: &mesh, present: &second };
        let o = BuildOptions::default();
        let (ta, tb) = (
            Bvh::build_primitives(&a, &o).unwrap(),
            Bvh::build_primitives(&b, &o).unwrap(),
        );
        for r in &rays {
            let want = Brute.closest_hit(&mesh, r);
            let Some(p) = PreparedRay::new(r) else {
                prop_assert_eq!(want, None);
                continue;
            };
            let mut hit = p.no_hit();
            ta.closest_hit_from(&a, &p, &mut hit, None);
            tb.closest_hit_from(&b, &p, &mut hit, None);
            prop_assert_eq!(hit.is_hit().then(|| p.to_ray_units(hit)), want);
            // Any hit likewise: the second search is bounded by the first's hit.
            let mut any = p.no_hit();
            let found = ta.any_hit_from(&a, &p, &mut any, None)
                || tb.any_hit_from(&b, &p, &mut any, None);
            prop_assert_eq!(found, want.is_some());
        }
    }

    /// Batch answers are the single-ray answers, in input order, at any thread count.
    #[test]
    fn batches_answer_in_input_order(tris in soup(1, 200), rays in rays(300)) {
        let mesh = TriangleMesh::new(tris);
        let accel = mesh.build_accel(AccelKind::Bvh, &BuildOptions::default(), Layout::default()).unwrap();
        let closest: Vec<Option<Hit>> = rays.iter().map(|r| accel.closest_hit(&mesh, r)).collect();
        let any: Vec<bool> = rays.iter().map(|r| accel.any_hit(&mesh, r)).collect();
        let mut counted = None;
        for threads in [None, Some(1), Some(3)] {
            let o = BatchOptions {
                threads,
                ..BatchOptions::default()
            };
            prop_assert_eq!(&accel.closest_hits(&mesh, &rays, &o).unwrap().answers, &closest);
            prop_assert_eq!(&accel.any_hits(&mesh, &rays, &o).unwrap().answers, &any);
            let c = accel.closest_hits(&mesh, &rays, &o.counted()).unwrap();
            prop_assert_eq!(&c.answers, &closest);
            // The work counted does not depend on how the rays were split among threads.
            prop_assert_eq!(*counted.get_or_insert(c.stats), c.stats);
        }
    }
}

#[test]
fn a_batch_with_no_threads_is_an_error() {
    let mesh = common::closed_sphere(1);
    let accel = mesh
        .build_accel(AccelKind::Bvh, &BuildOptions::default(), Layout::default())
        .unwrap();
    let r = [Ray::new(Vec3::ZERO, Vec3::X)];
    let o = BatchOptions::threads(0);
    assert!(matches!(
        accel.closest_hits(&mesh, &r, &o),
        Err(BatchError::NoThreads)
    ));
    assert_eq!(
        accel
            .closest_hits(&mesh, &r, &BatchOptions::threads(2))
            .unwrap()
            .answers
            .len(),
        1
    );
}

#[test]
fn validate_finds_a_child_stored_before_its_parent() {
    // Root 0 has children 3 and 4; node 3 has children 1 and 2, stored before it. Every node
    // is reached once and every box encloses, so only the order is wrong, and refit (a
    // reverse sweep) would read node 3's children after writing node 3.
    let unit = Aabb::new(Vec3::ZERO, Vec3::ONE);
    let nodes = vec![
        Node::inner(unit, 3),
        Node::leaf(unit, 0, 1),
        Node::leaf(unit, 1, 1),
        Node::inner(unit, 1),
        Node::leaf(unit, 2, 1),
    ];
    let bvh = Bvh {
        nodes: nodes.into(),
        order: vec![0, 1, 2],
    };
    assert_eq!(
        bvh.validate(&[unit; 3]),
        Err(ValidationError::ChildBeforeParent {
            parent: 3,
            child: 1
        })
    );
    // The same tree stored parent first passes.
    let good = Bvh {
        nodes: vec![
            Node::inner(unit, 1),
            Node::inner(unit, 3),
            Node::leaf(unit, 2, 1),
            Node::leaf(unit, 0, 1),
            Node::leaf(unit, 1, 1),
        ]
        .into(),
        order: vec![0, 1, 2],
    };
    assert_eq!(good.validate(&[unit; 3]), Ok(()));
}

#[test]
fn zero_direction_and_nan_rays_find_nothing() {
    let mesh = common::closed_sphere(2);
    let accel = mesh
        .build_accel(AccelKind::Bvh, &BuildOptions::default(), Layout::default())
        .unwrap();
    for r in [
        Ray::new(Vec3::ZERO, Vec3::ZERO),
        Ray::new(Vec3::new(f32::NAN, 0.0, 0.0), Vec3::X),
        Ray::new(Vec3::ZERO, Vec3::new(0.0, f32::NAN, 1.0)),
        Ray::segment(Vec3::ZERO, Vec3::X, 2.0, 1.0),
    ] {
        assert!(!r.is_valid());
        assert_eq!(accel.closest_hit(&mesh, &r), None);
        assert!(!accel.any_hit(&mesh, &r));
        assert_eq!(Brute.closest_hit(&mesh, &r), None);
    }
}

#[test]
fn closest_hit_is_within_the_segment_only() {
    // A wall behind the origin and one beyond tmax: the infinite line meets both, the segment
    // neither. The reference tracer tested the line.
    let wall = |z: f32| {
        [Triangle::new(
            Vec3::new(-1.0, -1.0, z),
            Vec3::new(1.0, -1.0, z),
            Vec3::new(0.0, 1.0, z),
        )]
    };
    let mesh = TriangleMesh::new([wall(-2.0), wall(5.0)].concat());
    let bvh = Bvh::build_primitives(&mesh, &BuildOptions::default()).unwrap();
    let r = Ray::segment(Vec3::ZERO, Vec3::Z, 0.0, 4.0);
    assert_eq!(bvh.closest_hit(&mesh, &r), None);
    assert!(!bvh.any_hit(&mesh, &r));
    let r = Ray::segment(Vec3::ZERO, Vec3::Z, 0.0, 5.0);
    assert_eq!(bvh.closest_hit(&mesh, &r).map(|h| h.prim), Some(1));
    assert!(bvh.any_hit(&mesh, &r), "tmax is inclusive");
}

#[test]
fn any_hit_stops_at_the_first_hit() {
    // 200 parallel walls across the ray: closest hit must find the nearest, any hit may stop
    // at the first it meets and so tests far fewer primitives.
    let tris: Vec<Triangle> = (0..200)
        .map(|i| {
            let z = i as f32 * 0.1 + 1.0;
            Triangle::new(
                Vec3::new(-5.0, -5.0, z),
                Vec3::new(5.0, -5.0, z),
                Vec3::new(0.0, 5.0, z),
            )
        })
        .collect();
    let mesh = TriangleMesh::new(tris);
    let bvh = Bvh::build_primitives(&mesh, &BuildOptions::default()).unwrap();
    // From the far side, so the nearest wall is the last one in index order.
    let r = Ray::new(Vec3::new(0.0, 0.0, 30.0), -Vec3::Z);
    let (mut closest, mut any) = Default::default();
    let h = bvh.closest_hit_counted(&mesh, &r, &mut closest).unwrap();
    assert_eq!(h.prim, 199);
    assert!(bvh.any_hit_counted(&mesh, &r, &mut any));
    assert!(
        any.prim_tests <= 4,
        "any hit tested {} primitives",
        any.prim_tests
    );
    let mut brute_any = Default::default();
    assert!(Brute.any_hit_counted(&mesh, &r, &mut brute_any));
    assert_eq!(brute_any.prim_tests, 1);
    // The tree culls: the closest hit test visits nowhere near all 200.
    assert!(closest.prim_tests < 200);
}

#[test]
fn spheres_share_the_tree_type() {
    struct Spheres(Vec<Sphere>);
    impl arbor_bvh::Primitives for Spheres {
        fn len(&self) -> usize {
            self.0.len()
        }
        fn bounds(&self, i: usize) -> arbor_bvh::Aabb {
            self.0[i].bounds()
        }
        fn intersect_as(
            &self,
            i: u32,
            id: u32,
            r: &arbor_bvh::PreparedRay,
            hit: &mut arbor_bvh::Hit,
        ) -> bool {
            self.0[i as usize].intersect_hit(r, id, hit)
        }
    }
    let s = Spheres(
        (0..500)
            .map(|i| {
                let f = i as f32;
                Sphere::new(
                    Vec3::new(
                        (f * 0.618).fract(),
                        (f * 0.414).fract(),
                        (f * 0.732).fract(),
                    ) * 20.0,
                    0.3,
                )
            })
            .collect(),
    );
    let bvh = Bvh::build_primitives(&s, &BuildOptions::default()).unwrap();
    let boxes: Vec<_> = s.0.iter().map(|x| x.bounds()).collect();
    bvh.validate(&boxes).unwrap();
    for i in 0..400 {
        let f = i as f32;
        let r = Ray::new(
            Vec3::new(-5.0, (f * 0.37).fract() * 20.0, (f * 0.53).fract() * 20.0),
            Vec3::new(1.0, (f * 0.11).fract() - 0.5, (f * 0.77).fract() - 0.5),
        );
        assert_eq!(bvh.closest_hit(&s, &r), Brute.closest_hit(&s, &r));
    }
}

#[test]
fn nan_triangle_is_refused_with_its_index() {
    let mesh = TriangleMesh::new(vec![
        Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y),
        Triangle::new(Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 0.0), Vec3::Y),
    ]);
    let err = Bvh::build_primitives(&mesh, &BuildOptions::default()).unwrap_err();
    assert!(err.to_string().contains("primitive 1"), "{err}");
    assert!(mesh
        .build_accel(
            AccelKind::Brute,
            &BuildOptions::default(),
            Layout::default()
        )
        .is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Closest points by every tree equal brute force's (the same triangle, point and
    /// distance), one at a time and in batches; winding numbers are near the exact sum, and
    /// inside/outside agrees with it wherever it is clearly on one side of one half.
    #[test]
    fn point_queries_match_brute_force(
        tris in soup(0, 200),
        points in prop::collection::vec(common::vec3(15.0), 40),
        max in prop_oneof![Just(f32::INFINITY), 0.0f32..3.0],
    ) {
        let mesh = TriangleMesh::new(tris);
        let bvh = Bvh::build_primitives(&mesh, &BuildOptions::default()).unwrap();
        let w8 = WideBvh::<8, TriangleBlocks>::over_triangles(&bvh, &mesh.triangles, Isa::best());
        let w4 = WideBvh::<4, TriangleBlocks>::over_triangles(&bvh, &mesh.triangles, Isa::best());
        let want: Vec<_> = points.iter().map(|&p| Brute.closest_point(&mesh, p, max)).collect();
        for (i, &p) in points.iter().enumerate() {
            prop_assert_eq!(bvh.closest_point(&mesh, p, max), want[i]);
            prop_assert_eq!(w8.closest_point(&mesh, p, max), want[i]);
            prop_assert_eq!(w4.closest_point(&mesh, p, max), want[i]);
        }
        let o = BatchOptions::threads(2);
        prop_assert_eq!(&w8.closest_points(&mesh, &points, max, &o).unwrap().answers, &want);
        prop_assert_eq!(&bvh.closest_points(&mesh, &points, max, &o).unwrap().answers, &want);
        let winding = WindingNumbers::new(&bvh, &mesh);
        let inside = winding.contain(&points, &o).unwrap().answers;
        for (i, &p) in points.iter().enumerate() {
            let exact = Brute.winding_number(&mesh, p);
            let got = winding.at(p);
            prop_assert!((got - exact).abs() < 0.05, "{}: {} vs {}", p, got, exact);
            if (exact - 0.5).abs() > 0.05 {
                prop_assert_eq!(inside[i], exact > 0.5, "{}: {} vs {}", p, got, exact);
            }
        }
    }
}

/// Batches of point queries large enough to be split between threads (the space order's box,
/// codes and the answers' return to input order run in parallel tasks of thousands) answer
/// each point as the single query does, in input order, non-finite points included.
#[test]
fn large_point_batches_answer_in_input_order() {
    let mut rng = arbor_bvh::SplitMix64::new(7);
    let mut coordinate = || rng.next_f32() * 10.0;
    let tris: Vec<Triangle> = (0..300)
        .map(|_| {
            let c = Vec3::new(coordinate(), coordinate(), coordinate());
            Triangle::new(c, c + Vec3::X, c + Vec3::Y)
        })
        .collect();
    let mesh = TriangleMesh::new(tris);
    let bvh = Bvh::build_primitives(&mesh, &BuildOptions::default()).unwrap();
    let w8 = WideBvh::<8, TriangleBlocks>::over_triangles(&bvh, &mesh.triangles, Isa::best());
    let winding = WindingNumbers::new(&bvh, &mesh);
    let mut points: Vec<Vec3> = (0..20_000)
        .map(|_| Vec3::new(coordinate(), coordinate(), coordinate()) * 1.2 - 1.0)
        .collect();
    points[123] = Vec3::NAN;
    points[19_000] = Vec3::new(f32::INFINITY, 0.0, 0.0);
    for threads in [1, 2] {
        let o = BatchOptions::threads(threads);
        let near = w8
            .closest_points(&mesh, &points, f32::INFINITY, &o)
            .unwrap()
            .answers;
        let inside = winding.contain(&points, &o).unwrap().answers;
        let numbers = winding.at_points(&points, &o).unwrap().answers;
        for (i, &p) in points.iter().enumerate() {
            assert_eq!(
                near[i],
                w8.closest_point(&mesh, p, f32::INFINITY),
                "point {i}"
            );
            assert_eq!(inside[i], winding.contains(p), "point {i}");
            assert_eq!(numbers[i].to_bits(), winding.at(p).to_bits(), "point {i}");
        }
    }
}
