//! Packets of rays answer exactly as single rays do: every packet size, width, leaf kind and
//! ISA, for closest and any hits, on coherent rays (a small camera's), rays that straddle
//! octants or the watertight test's axes, invalid rays among valid ones, and rays through
//! the shared edges and corners of a grid (the double-precision lanes).

use crate::common;

use arbor_bvh::{
    AccelKind, BatchError, BatchOptions, Brute, BuildOptions, Bvh, Hit, Indexed, Isa, Layout,
    Query, Ray, Triangle, TriangleMesh, Vec3, WideBvh, PACKET_SIZES,
};
use common::soup;
use proptest::prelude::*;

/// Every wide structure over `mesh` on every ISA this machine has, named.
fn wide_trees(mesh: &TriangleMesh) -> Vec<(String, Box<dyn Query<TriangleMesh>>)> {
    let bvh = Bvh::build_primitives(mesh, &BuildOptions::default()).unwrap();
    let mut out: Vec<(String, Box<dyn Query<TriangleMesh>>)> = Vec::new();
    for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
        out.push((
            format!("bvh8 blocks {isa}"),
            Box::new(WideBvh::<8, _>::over_triangles(&bvh, &mesh.triangles, isa)),
        ));
        out.push((
            format!("bvh4 blocks {isa}"),
            Box::new(WideBvh::<4, _>::over_triangles(&bvh, &mesh.triangles, isa)),
        ));
        out.push((
            format!("bvh8 indexed {isa}"),
            Box::new(WideBvh::<8, Indexed<TriangleMesh>>::new(&bvh, mesh, isa)),
        ));
    }
    out
}

/// The packet answers of every structure equal brute force's single-ray answers.
fn check(mesh: &TriangleMesh, rays: &[Ray]) -> Result<(), TestCaseError> {
    let closest: Vec<Option<Hit>> = rays.iter().map(|r| Brute.closest_hit(mesh, r)).collect();
    let any: Vec<bool> = closest.iter().map(|h| h.is_some()).collect();
    for (name, tree) in wide_trees(mesh) {
        for k in PACKET_SIZES {
            let mut got = vec![None; rays.len()];
            tree.closest_hits_packed_into(mesh, rays, &mut got, k);
            for (i, (g, w)) in got.iter().zip(&closest).enumerate() {
                prop_assert_eq!(g, w, "{} packets of {}, ray {}: {:?}", name, k, i, rays[i]);
            }
            let mut got = vec![false; rays.len()];
            tree.any_hits_packed_into(mesh, rays, &mut got, k);
            prop_assert_eq!(&got, &any, "{} any-hit packets of {}", name, k);
        }
    }
    Ok(())
}

/// Rays of a pinhole camera at `eye` looking at `at`: a `w x h` grid over a field of view of
/// `spread` (so the rays of a packet are coherent, and a wide view straddles octants), in
/// tiles of 4 x 4 (so 16 consecutive rays are neighbours), with some rays made invalid.
fn camera(eye: Vec3, at: Vec3, spread: f32, w: usize, h: usize, broken: &[usize]) -> Vec<Ray> {
    let f = (at - eye).normalize();
    let r = f.cross(Vec3::Y).normalize_or(Vec3::X);
    let u = r.cross(f);
    let mut rays = Vec::new();
    for ty in (0..h).step_by(4) {
        for tx in (0..w).step_by(4) {
            for y in ty..(ty + 4).min(h) {
                for x in tx..(tx + 4).min(w) {
                    let (sx, sy) = (x as f32 / w as f32 - 0.5, y as f32 / h as f32 - 0.5);
                    rays.push(Ray::new(eye, f + (r * sx + u * sy) * spread));
                }
            }
        }
    }
    for &b in broken {
        let n = rays.len();
        match b % 3 {
            0 => rays[b % n].dir = Vec3::ZERO,
            1 => rays[b % n].origin.x = f32::NAN,
            _ => rays[b % n].tmin = f32::INFINITY,
        }
    }
    rays
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn packets_answer_as_single_rays(
        tris in soup(1, 400),
        eye in common::vec3(15.0),
        spread in prop_oneof![Just(0.05f32), Just(0.6f32), Just(3.0f32)],
        broken in prop::collection::vec(0usize..1000, 0..6),
        tmax in prop_oneof![Just(f32::INFINITY), 5.0f32..30.0],
    ) {
        let mesh = TriangleMesh::new(tris);
        let mut rays = camera(eye, Vec3::ZERO, spread, 13, 9, &broken);
        for r in &mut rays {
            r.tmax = tmax;
        }
        check(&mesh, &rays)?;
    }

    /// Incoherent rays in packets: every packet mixes octants and axes.
    #[test]
    fn incoherent_packets_answer_as_single_rays(tris in soup(1, 300), rays in common::rays(70)) {
        check(&TriangleMesh::new(tris), &rays)?;
    }
}

/// A grid of unit squares in the plane z = 0, two triangles each: rays through its corners
/// and edges meet edge functions of zero, which every lane redoes in double precision.
#[test]
fn packets_through_shared_edges_answer_as_single_rays() {
    let n = 8;
    let mut tris = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let p = |a: usize, b: usize| Vec3::new(a as f32, b as f32, 0.0);
            tris.push(Triangle::new(p(i, j), p(i + 1, j), p(i + 1, j + 1)));
            tris.push(Triangle::new(p(i, j), p(i + 1, j + 1), p(i, j + 1)));
        }
    }
    let mesh = TriangleMesh::new(tris);
    let mut rays = Vec::new();
    for y in 0..=2 * n {
        for x in 0..=2 * n {
            // Half-unit steps: corners, edge midpoints and diagonals.
            let target = Vec3::new(x as f32 * 0.5, y as f32 * 0.5, 0.0);
            rays.push(Ray::new(
                target + Vec3::new(0.0, 0.0, 5.0),
                Vec3::new(0.0, 0.0, -1.0),
            ));
            let eye = Vec3::new(4.0, 4.0, 9.0);
            rays.push(Ray::new(eye, target - eye));
        }
    }
    check(&mesh, &rays).unwrap();
}

/// The batch queries take a packet size, trace the same answers with it, and refuse sizes no
/// structure traces.
#[test]
fn batches_in_packets_answer_as_single_rays() {
    let mesh = common::closed_sphere(3);
    let rays = camera(
        Vec3::new(0.3, 0.2, 4.0),
        Vec3::ZERO,
        0.8,
        37,
        29,
        &[5, 100, 301],
    );
    let accel = mesh
        .build_accel(AccelKind::Bvh, &BuildOptions::default(), Layout::default())
        .unwrap();
    let single = BatchOptions::threads(2);
    let want = accel.closest_hits(&mesh, &rays, &single).unwrap().answers;
    let want_any = accel.any_hits(&mesh, &rays, &single).unwrap().answers;
    assert!(
        want.iter().filter(|h| h.is_some()).count() > 100,
        "the camera sees the sphere"
    );
    for k in [0, 1, 8, 16] {
        let o = single.packets(k);
        assert_eq!(
            accel.closest_hits(&mesh, &rays, &o).unwrap().answers,
            want,
            "{k}"
        );
        assert_eq!(
            accel.any_hits(&mesh, &rays, &o).unwrap().answers,
            want_any,
            "{k}"
        );
    }
    // The same camera's rays row-major, as an image 37 wide: gathered into tiles inside the
    // batch (37 is not a multiple of 4, nor 29 of the tile's height), answers in input order.
    let mut row_major = Vec::new();
    for y in 0..29 {
        for x in 0..37 {
            let f = (Vec3::ZERO - Vec3::new(0.3, 0.2, 4.0)).normalize();
            let d = f + Vec3::new(x as f32 / 37.0 - 0.5, y as f32 / 29.0 - 0.5, 0.0) * 0.8;
            row_major.push(Ray::new(Vec3::new(0.3, 0.2, 4.0), d));
        }
    }
    row_major[40].dir = Vec3::ZERO;
    let want = accel
        .closest_hits(&mesh, &row_major, &single)
        .unwrap()
        .answers;
    let want_any = accel.any_hits(&mesh, &row_major, &single).unwrap().answers;
    for k in [8, 16] {
        for threads in [1, 2] {
            let o = BatchOptions::threads(threads).packets(k).image(37);
            assert_eq!(
                accel.closest_hits(&mesh, &row_major, &o).unwrap().answers,
                want,
                "{k}"
            );
            assert_eq!(
                accel.any_hits(&mesh, &row_major, &o).unwrap().answers,
                want_any,
                "{k}"
            );
        }
    }
    for k in [2, 4, 32] {
        let e = accel
            .closest_hits(&mesh, &rays, &single.packets(k))
            .unwrap_err();
        assert!(matches!(e, BatchError::PacketSize(n) if n == k), "{e}");
        assert!(e.to_string().contains("1, 8 or 16"), "{e}");
    }
}
