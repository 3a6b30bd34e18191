//! What the integration tests share: proptest strategies for scenes and rays, a closed mesh,
//! and a primitive set that hides some of a mesh's triangles.
#![allow(dead_code)]
use arbor_bvh::{Aabb, Hit, PreparedRay, Primitives, Ray, Triangle, TriangleMesh, Vec3};
use proptest::prelude::*;

/// A point in the cube `[-range, range]^3`.
pub fn vec3(range: f32) -> impl Strategy<Value = Vec3> {
    (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

/// Between `min` and `max - 1` small random triangles in a 20-unit box.
pub fn soup(min: usize, max: usize) -> impl Strategy<Value = Vec<Triangle>> {
    prop::collection::vec(
        (vec3(10.0), vec3(2.0), vec3(2.0)).prop_map(|(a, e1, e2)| Triangle::new(a, a + e1, a + e2)),
        min..max,
    )
}

/// A ray from around the soup, in any direction (a zero one now and then), over a segment
/// that may start past 0 and may be bounded.
pub fn ray() -> impl Strategy<Value = Ray> {
    (vec3(15.0), vec3(1.0), 0.0f32..2.0, prop::bool::ANY).prop_map(|(o, d, tmin, bounded)| {
        let tmax = if bounded { tmin + 8.0 } else { f32::INFINITY };
        Ray::segment(o, d, tmin, tmax)
    })
}

/// `n` rays of [`ray`].
pub fn rays(n: usize) -> impl Strategy<Value = Vec<Ray>> {
    prop::collection::vec(ray(), n)
}

/// The boxes of a mesh's triangles, as [`arbor_bvh::Bvh::validate`] takes them.
pub fn boxes(m: &TriangleMesh) -> Vec<Aabb> {
    m.triangles.iter().map(|t| t.bounds()).collect()
}

/// A mesh where only some triangles take part.
pub struct Masked<'a> {
    pub mesh: &'a TriangleMesh,
    pub present: &'a [bool],
}

impl Primitives for Masked<'_> {
    fn len(&self) -> usize {
        self.mesh.len()
    }
    fn bounds(&self, i: usize) -> Aabb {
        self.mesh.bounds(i)
    }
    fn intersect_as(&self, i: u32, id: u32, r: &PreparedRay, hit: &mut Hit) -> bool {
        self.present[i as usize] && self.mesh.intersect_as(i, id, r, hit)
    }
}

/// A closed, consistently wound sphere mesh: a subdivided octahedron pushed onto the unit sphere.
pub fn closed_sphere(subdivisions: u32) -> TriangleMesh {
    let mut verts = vec![Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
    let mut faces: Vec<[usize; 3]> = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    for _ in 0..subdivisions {
        let mut mid = std::collections::HashMap::new();
        let mut next = Vec::new();
        let mut midpoint = |a: usize, b: usize, verts: &mut Vec<Vec3>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                verts.push(((verts[a] + verts[b]) * 0.5).normalize());
                verts.len() - 1
            })
        };
        for [a, b, c] in faces {
            let ab = midpoint(a, b, &mut verts);
            let bc = midpoint(b, c, &mut verts);
            let ca = midpoint(c, a, &mut verts);
            next.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
        }
        faces = next;
    }
    TriangleMesh::new(
        faces
            .iter()
            .map(|f| Triangle::new(verts[f[0]], verts[f[1]], verts[f[2]]))
            .collect(),
    )
}
