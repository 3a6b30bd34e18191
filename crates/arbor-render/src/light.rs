//! Light sources.

use glam::Vec3;

use arbor_bvh::SplitMix64;

/// A light. Point and directional lights cast hard shadows; an area light, sampled at
/// several points per shading point, casts soft ones.
#[derive(Clone, Debug, PartialEq)]
pub enum Light {
    /// Radiates `intensity` (colour times power) from a point, falling off with distance
    /// squared.
    Point { position: Vec3, intensity: Vec3 },
    /// Light from infinitely far away, arriving along `direction` (pointing from the light
    /// into the scene), with `radiance` per unit area facing it.
    Directional { direction: Vec3, radiance: Vec3 },
    /// A parallelogram `corner + s u + t v` (s, t in [0, 1]) emitting `radiance` from the side
    /// its normal `u x v` faces, sampled on a `samples x samples` jittered grid.
    Area {
        corner: Vec3,
        u: Vec3,
        v: Vec3,
        radiance: Vec3,
        samples: u32,
    },
}

impl Light {
    /// The irradiance this light gives a surface at `p` with unit normal `n`, before the
    /// division by pi of a Lambertian surface. `visible(dir, tmax)` tells whether the shadow
    /// segment `p + t dir`, `0 <= t <= tmax`, is free (the caller offsets `p` and traces);
    /// `rng` jitters an area light's samples within their cells of the grid.
    pub fn irradiance(
        &self,
        p: Vec3,
        n: Vec3,
        rng: &mut SplitMix64,
        mut visible: impl FnMut(Vec3, f32) -> bool,
    ) -> Vec3 {
        match *self {
            Light::Point {
                position,
                intensity,
            } => {
                let to = position - p;
                let cos = n.dot(to);
                if cos > 0.0 && visible(to, 1.0) {
                    let r2 = to.length_squared();
                    intensity * (cos / r2.sqrt()) / r2
                } else {
                    Vec3::ZERO
                }
            }
            Light::Directional {
                direction,
                radiance,
            } => {
                let cos = -n.dot(direction);
                if cos > 0.0 && visible(-direction, f32::INFINITY) {
                    radiance * cos
                } else {
                    Vec3::ZERO
                }
            }
            Light::Area {
                corner,
                u,
                v,
                radiance,
                samples,
            } => {
                // A stratified estimate: one jittered sample per cell of a k x k grid, each
                // weighted by the solid angle its cell subtends (cos at both ends over r^2).
                let area_n = u.cross(v);
                let area = area_n.length();
                let ln = area_n / area;
                let k = samples as f32;
                let mut e = Vec3::ZERO;
                for i in 0..samples {
                    for j in 0..samples {
                        let a = (i as f32 + rng.next_f32()) / k;
                        let b = (j as f32 + rng.next_f32()) / k;
                        let to = corner + u * a + v * b - p;
                        let r2 = to.length_squared();
                        let r = r2.sqrt();
                        let cos_s = n.dot(to) / r;
                        let cos_l = -ln.dot(to) / r;
                        // Stop short of the light's own surface, where a lamp panel may be.
                        if cos_s > 0.0 && cos_l > 0.0 && visible(to, 1.0 - 1e-4) {
                            e += radiance * (cos_s * cos_l / r2);
                        }
                    }
                }
                e * (area / (k * k))
            }
        }
    }
}
