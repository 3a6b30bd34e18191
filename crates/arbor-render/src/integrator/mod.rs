//! Integrators: how a camera ray becomes a colour.

mod offset;
mod whitted;

pub use offset::offset_ray_origin;
pub use whitted::Whitted;
