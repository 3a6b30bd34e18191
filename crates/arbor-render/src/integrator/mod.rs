//! Integrators: how a camera ray becomes a colour. The image loop ([`crate::render()`]) asks
//! an [`Integrator`] for the light along each camera ray; Whitted's is the first.

mod offset;
mod whitted;

use arbor_bvh::{Hit, Query, Ray, SplitMix64, Vec3};

use crate::SceneGeometry;

pub use offset::offset_ray_origin;
pub use whitted::Whitted;

/// A camera ray's radiance between [`Integrator::begin`] and [`Integrator::finish`].
#[derive(Clone, Debug)]
pub struct Pending {
    pub ray: Ray,
    pub hit: Option<Hit>,
    /// Each shadow ray's light sample: the unit direction to it and the irradiance it gives.
    pub lights: Vec<(Vec3, Vec3)>,
    /// Where its shadow rays are in the list `begin` pushed them onto.
    pub shadows: std::ops::Range<usize>,
}

/// A way to compute the light arriving along a camera ray. The image loop finds the camera
/// rays' closest hits itself, a tile at a time with the library's batch queries, and asks
/// the integrator for the light given each hit.
pub trait Integrator: Sync {
    /// The structure and primitives the camera rays are traced against.
    fn scene(&self) -> (&dyn Query<SceneGeometry>, &SceneGeometry);

    /// The radiance arriving along a camera ray whose closest hit is `hit` (`None`: the ray
    /// leaves the scene). `rng` is the pixel's own stream, so an image does not depend on
    /// how pixels are spread over threads.
    fn radiance_of(&self, ray: &Ray, hit: Option<&Hit>, rng: &mut SplitMix64) -> Vec3;

    /// What shadow rays are traced against: the whole scene by default.
    fn shadow_scene(&self) -> (&dyn Query<SceneGeometry>, &SceneGeometry) {
        self.scene()
    }

    /// [`Integrator::radiance_of`] in two steps, so that the image loop can trace the shadow
    /// rays of many camera rays together (as packets): `begin` draws what the radiance needs
    /// before its shadow rays (from `rng`, as `radiance_of` would) and pushes those rays onto
    /// `shadows`; [`Integrator::finish`] takes whether each was blocked and goes on. By
    /// default no shadow ray is pushed and `finish` is `radiance_of`. The radiance is the
    /// same, bit for bit, however the shadow rays were traced.
    fn begin(
        &self,
        ray: &Ray,
        hit: Option<&Hit>,
        rng: &mut SplitMix64,
        shadows: &mut Vec<Ray>,
    ) -> Pending {
        let _ = (rng, shadows);
        Pending {
            ray: *ray,
            hit: hit.copied(),
            lights: Vec::new(),
            shadows: 0..0,
        }
    }

    /// The radiance of a camera ray [`Integrator::begin`] started: `blocked[i]` says whether
    /// shadow ray `i` of those `begin` pushed hit something.
    fn finish(&self, pending: Pending, blocked: &[bool], rng: &mut SplitMix64) -> Vec3 {
        let _ = blocked;
        self.radiance_of(&pending.ray, pending.hit.as_ref(), rng)
    }

    /// The radiance arriving along a camera ray.
    fn radiance(&self, ray: &Ray, rng: &mut SplitMix64) -> Vec3 {
        let (accel, prims) = self.scene();
        let hit = accel.closest_hit(prims, ray);
        self.radiance_of(ray, hit.as_ref(), rng)
    }
}
