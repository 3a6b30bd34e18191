//! Light sources.
//!
//! A light gives a shading point a few *samples*: a unit direction towards the light and the
//! irradiance that sample gives a surface facing it squarely. The integrator weighs each by
//! the surface's response (the cosine for a diffuse surface, a Phong lobe for a glossy one),
//! so every material sees the same samples.

use glam::Vec3;

use arbor_bvh::SplitMix64;

/// How a point light dims with distance `d`: `1 / (constant + linear d + quadratic d^2)`, the
/// classic fixed-function falloff (OpenGL's `GL_*_ATTENUATION`). Without one a point light
/// falls off with `1 / d^2`, as a physical one does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Attenuation {
    pub constant: f32,
    pub linear: f32,
    pub quadratic: f32,
}

impl Attenuation {
    /// The factor at distance `d`.
    pub fn at(&self, d: f32) -> f32 {
        1.0 / (self.constant + self.linear * d + self.quadratic * d * d)
    }

    /// Whether the factor is finite and positive at every distance: no coefficient is
    /// negative or NaN and the constant or another term is positive.
    pub fn check(&self) -> Result<(), String> {
        let [c, l, q] = [self.constant, self.linear, self.quadratic];
        if !(c.is_finite() && l.is_finite() && q.is_finite() && c >= 0.0 && l >= 0.0 && q >= 0.0) {
            return Err(format!(
                "attenuation [{c}, {l}, {q}] must be three non-negative numbers"
            ));
        }
        if c <= 0.0 {
            return Err(format!(
                "attenuation [{c}, {l}, {q}] needs a positive constant term, \
                 or the light is infinitely bright at its own position"
            ));
        }
        Ok(())
    }
}

/// What a disk light gives off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DiskEmission {
    /// A lamp of this radiance on the side the disk's normal faces: each sample gives
    /// `radiance cos_light area / (samples d^2)`, like [`Light::Area`].
    Radiance(Vec3),
    /// The reference tracer's disk: its samples are point lights that share `intensity`,
    /// shine to both sides and dim by `attenuation`.
    Points {
        intensity: Vec3,
        attenuation: Attenuation,
    },
}

/// A light. Point and directional lights cast hard shadows; an area or disk light, sampled at
/// several points per shading point, casts soft ones.
#[derive(Clone, Debug, PartialEq)]
pub enum Light {
    /// Radiates `intensity` (colour times power) from a point, falling off with distance
    /// squared or by `attenuation`.
    Point {
        position: Vec3,
        intensity: Vec3,
        attenuation: Option<Attenuation>,
    },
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
    /// A disk around `center` facing the unit `normal`, sampled at `samples` points stratified
    /// over its area (below).
    Disk {
        center: Vec3,
        normal: Vec3,
        radius: f32,
        emission: DiskEmission,
        samples: u32,
    },
}

impl Light {
    /// The samples this light gives a surface at `p` with unit normal `n`: `each(l, e)` is
    /// called for every sample on the side `n` faces whose shadow segment is free, with `l`
    /// the unit direction towards it and `e` the irradiance it gives a surface facing `l`
    /// (before the division by pi of a Lambertian surface). `visible(dir, tmax)` tells
    /// whether the segment `p + t dir`, `0 <= t <= tmax`, is free (the caller offsets `p`
    /// and traces); `rng` places an area or disk light's samples within their strata.
    pub fn samples(
        &self,
        p: Vec3,
        n: Vec3,
        rng: &mut SplitMix64,
        mut visible: impl FnMut(Vec3, f32) -> bool,
        mut each: impl FnMut(Vec3, Vec3),
    ) {
        // A sample at `to` from p, of irradiance `e` (a function of the distance), if it is
        // in front of the surface and nothing blocks it; `reach` is the segment's end, short
        // of the light's own surface, where a lamp panel may be.
        let mut toward = |to: Vec3, reach: f32, e: &dyn Fn(f32) -> Vec3| {
            let d = to.length();
            let l = to / d;
            if n.dot(l) > 0.0 && visible(to, reach) {
                each(l, e(d));
            }
        };
        match *self {
            Light::Point {
                position,
                intensity,
                attenuation,
            } => toward(position - p, 1.0, &|d| {
                intensity * attenuation.map_or(1.0 / (d * d), |a| a.at(d))
            }),
            Light::Directional {
                direction,
                radiance,
            } => {
                if -n.dot(direction) > 0.0 && visible(-direction, f32::INFINITY) {
                    each(-direction, radiance);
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
                // weighted by the solid angle its cell subtends (cos at the light over r^2).
                let area_n = u.cross(v);
                let area = area_n.length();
                let ln = area_n / area;
                let k = samples as f32;
                let cell = radiance * (area / (k * k));
                for i in 0..samples {
                    for j in 0..samples {
                        let a = (i as f32 + rng.next_f32()) / k;
                        let b = (j as f32 + rng.next_f32()) / k;
                        let to = corner + u * a + v * b - p;
                        let cos_l = -ln.dot(to);
                        if cos_l > 0.0 {
                            toward(to, 1.0 - 1e-4, &|d| cell * (cos_l / (d * d * d)));
                        }
                    }
                }
            }
            Light::Disk {
                center,
                normal,
                radius,
                emission,
                samples,
            } => {
                let (t, b) = normal.any_orthonormal_pair();
                let shift = (rng.next_f32(), rng.next_f32());
                for i in 0..samples {
                    let (x, y) = concentric_disk(hammersley(i, samples, shift));
                    let to = center + (t * x + b * y) * radius - p;
                    match emission {
                        DiskEmission::Radiance(radiance) => {
                            let cos_l = -normal.dot(to);
                            if cos_l > 0.0 {
                                let cell = radiance
                                    * (std::f32::consts::PI * radius * radius / samples as f32);
                                toward(to, 1.0 - 1e-4, &|d| cell * (cos_l / (d * d * d)));
                            }
                        }
                        DiskEmission::Points {
                            intensity,
                            attenuation,
                        } => toward(to, 1.0, &|d| {
                            intensity * (attenuation.at(d) / samples as f32)
                        }),
                    }
                }
            }
        }
    }

    /// The irradiance this light gives a surface at `p` with unit normal `n`, before the
    /// division by pi of a Lambertian surface: the sum of its [`Light::samples`], each
    /// weighted by the cosine at the surface.
    pub fn irradiance(
        &self,
        p: Vec3,
        n: Vec3,
        rng: &mut SplitMix64,
        visible: impl FnMut(Vec3, f32) -> bool,
    ) -> Vec3 {
        let mut sum = Vec3::ZERO;
        self.samples(p, n, rng, visible, |l, e| sum += e * n.dot(l));
        sum
    }
}

/// Point `i` of an `n`-point Hammersley set in the unit square (x = i / n, y = the base-2
/// radical inverse of i), moved by `shift` modulo 1 (a Cranley-Patterson rotation, so every
/// shading point gets a different set). The set is stratified for any `n`, where a jittered
/// grid needs a square count.
fn hammersley(i: u32, n: u32, shift: (f32, f32)) -> (f32, f32) {
    let x = (i as f32 + 0.5) / n as f32;
    let y = i.reverse_bits() as f32 * (1.0 / 4_294_967_296.0);
    let wrap = |v: f32| {
        let v = v.fract();
        // fract of a value just under 1 can round to 1.0 in f32.
        if v >= 1.0 {
            0.0
        } else {
            v
        }
    };
    (wrap(x + shift.0), wrap(y + shift.1))
}

/// The concentric map of the unit square onto the unit disk (Shirley and Chiu 1997, "A
/// Low Distortion Map Between Disk and Square"): strata of the square stay compact on the
/// disk, unlike the polar map, which stretches them near the centre.
fn concentric_disk((u, v): (f32, f32)) -> (f32, f32) {
    let (a, b) = (2.0 * u - 1.0, 2.0 * v - 1.0);
    if a == 0.0 && b == 0.0 {
        return (0.0, 0.0);
    }
    let quarter = std::f32::consts::FRAC_PI_4;
    let (r, phi) = if a.abs() > b.abs() {
        (a, quarter * (b / a))
    } else {
        (b, 2.0 * quarter - quarter * (a / b))
    };
    (r * phi.cos(), r * phi.sin())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn concentric_map_stays_in_the_disk_and_covers_it() {
        let n = 64;
        let mut quadrants = [0; 4];
        for i in 0..n {
            let (x, y) = concentric_disk(hammersley(i, n, (0.3, 0.7)));
            assert!(x * x + y * y <= 1.0 + 1e-6, "({x}, {y}) is outside");
            quadrants[(x >= 0.0) as usize * 2 + (y >= 0.0) as usize] += 1;
        }
        // Stratified: every quadrant of the disk gets a quarter of the samples, give or take.
        for q in quadrants {
            assert!((12..=20).contains(&q), "{quadrants:?}");
        }
    }

    #[test]
    fn attenuation_replaces_the_inverse_square() {
        let light = |attenuation| Light::Point {
            position: Vec3::new(0.0, 4.0, 0.0),
            intensity: Vec3::ONE,
            attenuation,
        };
        let at = |l: &Light| {
            let mut rng = SplitMix64::new(1);
            l.irradiance(Vec3::ZERO, Vec3::Y, &mut rng, |_, _| true).x
        };
        assert!((at(&light(None)) - 1.0 / 16.0).abs() < 1e-7);
        let a = Attenuation {
            constant: 0.5,
            linear: 0.25,
            quadratic: 0.125,
        };
        // 1 / (0.5 + 1 + 2) at distance 4.
        assert!((at(&light(Some(a))) - 1.0 / 3.5).abs() < 1e-6);
        assert!(a.check().is_ok());
        let zero = Attenuation { constant: 0.0, ..a };
        assert!(zero.check().unwrap_err().contains("constant"));
    }

    #[test]
    fn a_small_disk_lamp_is_a_point_light_of_its_intensity() {
        // A disk of radiance L and area A, far away and facing the point, gives L A / d^2.
        let r = 0.01;
        let disk = Light::Disk {
            center: Vec3::new(0.0, 10.0, 0.0),
            normal: -Vec3::Y,
            radius: r,
            emission: DiskEmission::Radiance(Vec3::ONE),
            samples: 8,
        };
        let mut rng = SplitMix64::new(7);
        let e = disk
            .irradiance(Vec3::ZERO, Vec3::Y, &mut rng, |_, _| true)
            .x;
        let expect = std::f32::consts::PI * r * r / 100.0;
        assert!((e / expect - 1.0).abs() < 1e-3, "{e} vs {expect}");
        // Seen from above, its back, it gives nothing.
        let e = disk
            .irradiance(Vec3::new(0.0, 20.0, 0.0), -Vec3::Y, &mut rng, |_, _| true)
            .x;
        assert_eq!(e, 0.0);
    }
}
