//! Light sources.

use glam::Vec3;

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
