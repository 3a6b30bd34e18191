//! Integrators: how a camera ray becomes a colour. The image loop ([`crate::render()`]) asks
//! an [`Integrator`] for the light along each camera ray; Whitted's is the first.

mod offset;
mod whitted;

use arbor_bvh::{Ray, Vec3};

use arbor_bvh::SplitMix64;

pub use offset::offset_ray_origin;
pub use whitted::Whitted;

/// A way to compute the light arriving along a ray.
pub trait Integrator: Sync {
    /// The radiance arriving along a camera ray. `rng` is the pixel's own stream, so an image
    /// does not depend on how pixels are spread over threads.
    fn radiance(&self, ray: &Ray, rng: &mut SplitMix64) -> Vec3;
}
