//! Whitted-style ray tracing (Whitted 1980): direct light from point, directional, area and
//! disk lights with shadow rays, shaded by the Phong model, mirror reflection, and Fresnel-weighted reflection and refraction
//! for glass, recursively up to a depth limit.

use arbor_bvh::{Hit, Query, Ray, SplitMix64, Triangle, Vec3};

use super::{offset_ray_origin, Integrator, Pending};
use crate::{Material, Scene, SceneGeometry};

/// The Whitted integrator over a scene and any structure built over its geometry.
pub struct Whitted<'a> {
    pub scene: &'a Scene,
    pub accel: &'a dyn Query<SceneGeometry>,
    pub max_depth: u32,
    /// What shadow rays are traced against when it is not the whole scene: a structure over
    /// [`Scene::shadow_casters`].
    pub shadows: Option<(&'a dyn Query<SceneGeometry>, &'a SceneGeometry)>,
}

impl Integrator for Whitted<'_> {
    fn scene(&self) -> (&dyn Query<SceneGeometry>, &SceneGeometry) {
        (self.accel, &self.scene.geometry)
    }

    fn radiance_of(&self, ray: &Ray, hit: Option<&Hit>, rng: &mut SplitMix64) -> Vec3 {
        self.shade(ray, hit, 0, rng)
    }

    fn shadow_scene(&self) -> (&dyn Query<SceneGeometry>, &SceneGeometry) {
        self.shadows.unwrap_or((self.accel, &self.scene.geometry))
    }

    fn begin(
        &self,
        ray: &Ray,
        hit: Option<&Hit>,
        rng: &mut SplitMix64,
        shadows: &mut Vec<Ray>,
    ) -> Pending {
        let first = shadows.len();
        let mut lights = Vec::new();
        if let Some(h) = hit {
            let s = self.surface(ray, h);
            if lit(s.material) {
                self.light_samples(&s, rng, |shadow, l, e| {
                    shadows.push(shadow);
                    lights.push((l, e));
                });
            }
        }
        Pending {
            ray: *ray,
            hit: hit.copied(),
            lights,
            shadows: first..shadows.len(),
        }
    }

    fn finish(&self, pending: Pending, blocked: &[bool], rng: &mut SplitMix64) -> Vec3 {
        let samples = pending.lights.iter().zip(&blocked[pending.shadows.clone()]);
        self.shade_with(
            &pending.ray,
            pending.hit.as_ref(),
            0,
            rng,
            &mut |s, view, _| {
                let mut sum = Reflected::default();
                for (&(l, e), _) in samples.clone().filter(|(_, &b)| !b) {
                    sum.add(s, view, l, e);
                }
                sum.light(s)
            },
        )
    }
}

/// Whether a material reflects light from the lights (so its shading traces shadow rays).
fn lit(m: &Material) -> bool {
    m.diffuse != Vec3::ZERO || m.specular != Vec3::ZERO
}

/// What shading needs to know of a hit.
struct Surface<'a> {
    /// The hit point, computed from the primitive (not from `o + t d`, which loses precision).
    p: Vec3,
    /// Unit geometric normal, facing the side the ray came from.
    n: Vec3,
    /// Whether the ray hit the side the primitive's own normal faces (outside).
    front: bool,
    material: &'a Material,
}

impl Whitted<'_> {
    /// The light arriving along `ray` at recursion depth `depth`. `rng` supplies the
    /// area-light samples.
    pub fn trace(&self, ray: &Ray, depth: u32, rng: &mut SplitMix64) -> Vec3 {
        let hit = self.accel.closest_hit(&self.scene.geometry, ray);
        self.shade(ray, hit.as_ref(), depth, rng)
    }

    /// The light arriving along `ray`, whose closest hit is `hit` (`None`: it leaves the
    /// scene).
    fn shade(&self, ray: &Ray, hit: Option<&Hit>, depth: u32, rng: &mut SplitMix64) -> Vec3 {
        self.shade_with(ray, hit, depth, rng, &mut |s, view, rng| {
            self.direct(s, view, rng)
        })
    }

    /// [`Whitted::shade`] with the direct light at the hit given by `direct(surface, view,
    /// rng)`: traced there and then, or from shadow rays traced before.
    fn shade_with(
        &self,
        ray: &Ray,
        hit: Option<&Hit>,
        depth: u32,
        rng: &mut SplitMix64,
        direct: &mut dyn FnMut(&Surface, Vec3, &mut SplitMix64) -> Vec3,
    ) -> Vec3 {
        let Some(hit) = hit else {
            return self.scene.settings.background;
        };
        let s = self.surface(ray, hit);
        let m = s.material;
        let mut color = m.emission + m.ambient.unwrap_or(m.diffuse) * self.scene.settings.ambient;
        if lit(m) {
            color += direct(&s, -ray.dir.normalize(), rng);
        }
        if depth >= self.max_depth.min(crate::render::MAX_RENDER_DEPTH) {
            return color;
        }
        let d = ray.dir;
        if m.mirror != Vec3::ZERO {
            color += m.mirror * self.trace(&spawn(s.p, s.n, reflect(d, s.n)), depth + 1, rng);
        }
        if let Some(ior) = m.ior {
            let (n1, n2) = if s.front { (1.0, ior) } else { (ior, 1.0) };
            let cos_i = -d.dot(s.n);
            let (r, refracted) = fresnel(d, s.n, cos_i, n1 / n2);
            color += r * self.trace(&spawn(s.p, s.n, reflect(d, s.n)), depth + 1, rng);
            if let Some(t) = refracted {
                let through = self.trace(&spawn(s.p, -s.n, t), depth + 1, rng);
                color += (1.0 - r) * m.transmission * through;
            }
        }
        color
    }

    fn surface(&self, ray: &Ray, hit: &Hit) -> Surface<'_> {
        let g = &self.scene.geometry;
        let i = hit.prim as usize;
        let on_triangle = |t: &Triangle| {
            let [a, b, c] = t.v;
            a * (1.0 - hit.u - hit.v) + b * hit.u + c * hit.v
        };
        let (p, outward, material) = if let Some(inst) = g.instances.instance(hit.instance) {
            // A triangle of an instanced mesh: found in the mesh's own space, shaded in the
            // scene's.
            let t = &g.instances.bottom_levels()[inst.object as usize]
                .prims
                .triangles[i];
            let m = self.scene.instance_materials[inst.object as usize][i];
            (
                inst.point(on_triangle(t)),
                inst.normal(t.normal()).normalize(),
                m,
            )
        } else {
            let m = self.scene.material_of[i];
            match g.triangles.get(i) {
                Some(t) => (on_triangle(t), t.normal().normalize(), m),
                None => {
                    let sph = &g.spheres[i - g.triangles.len()];
                    let n = (ray.at(hit.t) - sph.center).normalize();
                    (sph.center + n * sph.radius, n, m)
                }
            }
        };
        let front = outward.dot(ray.dir) < 0.0;
        Surface {
            p,
            n: if front { outward } else { -outward },
            front,
            material: &self.scene.materials[material as usize],
        }
    }

    /// The light the surface reflects towards `view` (unit, towards the viewer) from every
    /// light, with shadow rays: the Phong model of [`crate::material`].
    fn direct(&self, s: &Surface, view: Vec3, rng: &mut SplitMix64) -> Vec3 {
        let (blockers, g) = self.shadow_scene();
        let mut sum = Reflected::default();
        self.light_samples(s, rng, |shadow, l, e| {
            if !blockers.any_hit(g, &shadow) {
                sum.add(s, view, l, e);
            }
        });
        sum.light(s)
    }

    /// Every light's samples at the surface, in order: `each(shadow ray, l, e)` for each
    /// sample in front of it ([`crate::Light::samples`], which draws from `rng` the same
    /// whatever the shadow rays find).
    fn light_samples(
        &self,
        s: &Surface,
        rng: &mut SplitMix64,
        mut each: impl FnMut(Ray, Vec3, Vec3),
    ) {
        let origin = offset_ray_origin(s.p, s.n);
        for light in &self.scene.lights {
            // The sample's ray, between `samples` asking whether it is free and handing over
            // the sample (it asks, then hands over, for each sample in front).
            let shadow = std::cell::Cell::new(None);
            light.samples(
                s.p,
                s.n,
                rng,
                |dir, tmax| {
                    shadow.set(Some(Ray::segment(origin, dir, 0.0, tmax)));
                    true
                },
                |l, e| each(shadow.take().expect("a sample's ray"), l, e),
            );
        }
    }
}

/// The Phong model's sums over a surface's visible light samples, added in order.
#[derive(Default)]
struct Reflected {
    diffuse: Vec3,
    specular: Vec3,
}

impl Reflected {
    /// Add a visible sample: `l` the unit direction to it, `e` its irradiance; `view` the
    /// unit direction towards the viewer.
    fn add(&mut self, s: &Surface, view: Vec3, l: Vec3, e: Vec3) {
        let cos = s.n.dot(l);
        self.diffuse += e * cos;
        if s.material.specular != Vec3::ZERO {
            let r = s.n * (2.0 * cos) - l;
            self.specular += e * r.dot(view).max(0.0).powf(s.material.shininess);
        }
    }

    /// The light the surface reflects towards the viewer.
    fn light(&self, s: &Surface) -> Vec3 {
        let m = s.material;
        (m.diffuse * self.diffuse + m.specular * self.specular) / std::f32::consts::PI
    }
}

/// A ray leaving a surface at `p` towards the side of `n`.
fn spawn(p: Vec3, n: Vec3, dir: Vec3) -> Ray {
    let n = if n.dot(dir) >= 0.0 { n } else { -n };
    Ray::new(offset_ray_origin(p, n), dir)
}

fn reflect(d: Vec3, n: Vec3) -> Vec3 {
    d - n * (2.0 * d.dot(n))
}

/// Fresnel reflectance of a dielectric boundary for unpolarised light, and the refracted
/// direction (`None` on total internal reflection). `n` faces the incoming side,
/// `cos_i = -d.n`, `eta = n1 / n2`.
fn fresnel(d: Vec3, n: Vec3, cos_i: f32, eta: f32) -> (f32, Option<Vec3>) {
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i).max(0.0);
    if sin2_t >= 1.0 {
        return (1.0, None);
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    let r = 0.5 * (rs * rs + rp * rp);
    let t = (d * eta + n * (eta * cos_i - cos_t)).normalize();
    (r, Some(t))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresnel_limits() {
        // Normal incidence on glass: ((1 - 1.5) / (1 + 1.5))^2 = 0.04.
        let (r, t) = fresnel(-Vec3::Z, Vec3::Z, 1.0, 1.0 / 1.5);
        assert!((r - 0.04).abs() < 1e-5);
        assert!((t.unwrap() + Vec3::Z).length() < 1e-5);
        // Grazing exit from glass beyond the critical angle: total internal reflection.
        let d = Vec3::new(0.9, 0.0, -(1.0f32 - 0.81).sqrt());
        let (r, t) = fresnel(d, Vec3::Z, -d.z, 1.5);
        assert_eq!(r, 1.0);
        assert!(t.is_none());
    }
}
