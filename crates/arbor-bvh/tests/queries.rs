//! Accelerated queries return what brute force returns.

mod common;

use arbor_bvh::{
    brute, Accel, AccelKind, BuildOptions, BuilderKind, Bvh, Ray, Sphere, Triangle, TriangleMesh,
    Vec3,
};
use proptest::prelude::*;

fn vec3(range: f32) -> impl Strategy<Value = Vec3> {
    (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

fn soup() -> impl Strategy<Value = Vec<Triangle>> {
    prop::collection::vec(
        (vec3(10.0), vec3(2.0), vec3(2.0)).prop_map(|(a, e1, e2)| Triangle::new(a, a + e1, a + e2)),
        0..300,
    )
}

fn ray() -> impl Strategy<Value = Ray> {
    (vec3(15.0), vec3(1.0), 0.0f32..2.0, prop::bool::ANY).prop_map(|(o, d, tmin, bounded)| {
        let tmax = if bounded { tmin + 8.0 } else { f32::INFINITY };
        Ray::segment(o, d, tmin, tmax)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn bvh_matches_brute_force(tris in soup(), rays in prop::collection::vec(ray(), 50)) {
        let mesh = TriangleMesh::new(tris);
        for &b in BuilderKind::ALL {
            let bvh = Bvh::build_primitives(&mesh, &BuildOptions::new(b)).unwrap();
            let boxes: Vec<_> = mesh.triangles.iter().map(|t| t.bounds()).collect();
            bvh.validate(&boxes).unwrap();
            for r in &rays {
                // Same primitive and bit-identical t: ties break by index in both.
                prop_assert_eq!(bvh.closest_hit(&mesh, r), brute::closest_hit(&mesh, r, None));
                prop_assert_eq!(bvh.any_hit(&mesh, r), brute::any_hit(&mesh, r, None));
            }
        }
    }
}

#[test]
fn zero_direction_and_nan_rays_find_nothing() {
    let mesh = common::closed_sphere(2);
    let accel = Accel::build(AccelKind::Bvh, &mesh, &BuildOptions::default()).unwrap();
    for r in [
        Ray::new(Vec3::ZERO, Vec3::ZERO),
        Ray::new(Vec3::new(f32::NAN, 0.0, 0.0), Vec3::X),
        Ray::new(Vec3::ZERO, Vec3::new(0.0, f32::NAN, 1.0)),
        Ray::segment(Vec3::ZERO, Vec3::X, 2.0, 1.0),
    ] {
        assert!(!r.is_valid());
        assert_eq!(accel.closest_hit(&mesh, &r), None);
        assert!(!accel.any_hit(&mesh, &r));
        assert_eq!(brute::closest_hit(&mesh, &r, None), None);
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
    assert!(brute::any_hit(&mesh, &r, Some(&mut brute_any)));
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
        fn intersect(&self, i: u32, r: &arbor_bvh::PreparedRay, hit: &mut arbor_bvh::Hit) -> bool {
            self.0[i as usize].intersect_hit(r, i, hit)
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
        assert_eq!(bvh.closest_hit(&s, &r), brute::closest_hit(&s, &r, None));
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
    assert!(Accel::build(AccelKind::Brute, &mesh, &BuildOptions::default()).is_err());
}
