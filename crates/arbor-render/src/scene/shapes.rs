//! Triangle meshes made in code, for built-in scenes.

use arbor_bvh::{Triangle, Vec3};

/// A torus around the y axis: `major` radius of the ring, `minor` of the tube.
pub fn torus(major: f32, minor: f32, rings: u32, sides: u32) -> Vec<Triangle> {
    let p = |i: u32, j: u32| {
        let a = i as f32 / rings as f32 * std::f32::consts::TAU;
        let b = j as f32 / sides as f32 * std::f32::consts::TAU;
        let r = major + minor * b.cos();
        Vec3::new(r * a.cos(), minor * b.sin(), r * a.sin())
    };
    grid(rings, sides, p)
}

/// A latitude-longitude sphere mesh.
pub fn uv_sphere(radius: f32, rings: u32, sides: u32) -> Vec<Triangle> {
    let p = |i: u32, j: u32| {
        let theta = i as f32 / rings as f32 * std::f32::consts::PI;
        let phi = j as f32 / sides as f32 * std::f32::consts::TAU;
        radius
            * Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            )
    };
    grid(rings, sides, p)
        .into_iter()
        .filter(|t| !t.is_degenerate())
        .collect()
}

/// Two triangles per cell of a closed `(i, j)` parameter grid.
fn grid(n: u32, m: u32, p: impl Fn(u32, u32) -> Vec3) -> Vec<Triangle> {
    let mut out = Vec::with_capacity((2 * n * m) as usize);
    for i in 0..n {
        for j in 0..m {
            let (a, b) = (p(i, j), p(i + 1, j));
            let (c, d) = (p(i + 1, j + 1), p(i, j + 1));
            out.push(Triangle::new(a, b, c));
            out.push(Triangle::new(a, c, d));
        }
    }
    out
}
