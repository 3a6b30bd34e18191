//! Integrators: how a camera ray becomes a colour. The image loop ([`crate::render()`]) asks
//! an [`Integrator`] for the light along each camera ray; Whitted's is the first.

mod offset;
mod whitted;

use arbor_bvh::{Hit, Query, Ray, SplitMix64, Vec3};

use crate::SceneGeometry;

pub use offset::offset_ray_origin;
pub use whitted::Whitted;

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

    /// The radiance arriving along a camera ray.
    fn radiance(&self, ray: &Ray, rng: &mut SplitMix64) -> Vec3 {
        let (accel, prims) = self.scene();
        let hit = accel.closest_hit(prims, ray);
        self.radiance_of(ray, hit.as_ref(), rng)
    }
}
