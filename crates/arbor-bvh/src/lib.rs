//! # arbor-bvh
//!
//! Geometry (rays, boxes, triangles, spheres) and bounding volume hierarchies over any primitive
//! that has a box and a centroid.
//!
//! The pieces, in the order data flows through them:
//! - [`geometry`]: [`Ray`], [`Aabb`] with a robust slab test, a watertight [`Triangle`] test and
//!   a [`Sphere`].
//! - [`build`]: builders see only primitive boxes and centroids ([`BuildInput`]) and produce one
//!   tree type, [`Bvh`].
//! - [`bvh`]: the tree itself, a flat array of 32-byte [`Node`]s plus a primitive order, with
//!   [`Bvh::validate`] and statistics such as the SAH cost.
//! - [`traverse`]: closest-hit and any-hit queries over a [`Primitives`] set, with optional
//!   counters of box and primitive tests that compile away when not asked for.
//! - [`brute`]: the same queries by testing every primitive, the reference answers come from.
//! - [`accel`]: [`Accel`], one query interface over either.

pub mod accel;
pub mod brute;
pub mod build;
pub mod bvh;
pub mod geometry;
pub mod primitives;
pub mod traverse;

pub use accel::{Accel, AccelKind};
pub use build::{optimize, BuildError, BuildInput, BuildOptions, BuilderKind, DynamicBvh};
pub use bvh::{Bvh, BvhStats, LeafOrderedTriangles, Node, SahCosts, ValidationError};
pub use geometry::{Aabb, Hit, PreparedRay, Ray, Sphere, Triangle};
pub use primitives::{Primitives, TriangleMesh};
pub use traverse::TraversalStats;

/// Re-exported so users name the same vector type as the library.
pub use glam::Vec3;
