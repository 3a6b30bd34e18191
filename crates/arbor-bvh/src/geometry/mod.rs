//! Geometric primitives and the ray-box and ray-primitive tests.

mod aabb;
mod closest;
mod ray;
mod sphere;
mod triangle;

pub use aabb::Aabb;
pub(crate) use aabb::FAR_SCALE;
pub use closest::ClosestPoint;
pub use ray::{Hit, PreparedRay, Ray};
pub use sphere::Sphere;
pub use triangle::Triangle;
