//! # arbor-bvh
//!
//! Geometry (rays, boxes, triangles, spheres) and bounding volume hierarchies over any primitive
//! that has a box and a centroid. Every public item is named at the crate root, once.
//!
//! The pieces, in the order data flows through them:
//! - Geometry: [`Ray`], [`Aabb`] with a robust slab test, a watertight [`Triangle`] test and a
//!   [`Sphere`]; [`Primitives`] is what a tree indexes ([`TriangleMesh`] is the plain one).
//! - Builders see only primitive boxes and centroids ([`BuildInput`]) and produce one tree
//!   type, [`Bvh`], chosen by a [`BuildOptions`] preset; [`optimize`] improves any tree, and
//!   [`DynamicBvh`] grows and shrinks one primitive at a time.
//! - The tree: a flat array of 32-byte [`Node`]s plus a primitive order, with
//!   [`Bvh::validate`], [`Bvh::refit`] and statistics such as the SAH cost.
//! - Queries: one interface, [`Query`], that every structure ([`Bvh`], [`DynamicBvh`],
//!   [`OrderedBvh`], [`Brute`], [`Accel`]) implements once: closest and any hit for a ray,
//!   continuing from a given hit, with an optional [`TraversalStats`] sink, and batch queries
//!   over slices of rays in parallel ([`BatchOptions`]).
//! - [`Layout`]: whether a tree reads the caller's primitives or a leaf-ordered copy.
//! - [`WideBvh`]: 4- or 8-wide trees collapsed from any binary tree, their child boxes
//!   tested in SIMD on the [`Isa`] chosen at run time (`ARBOR_ISA` forces one).
//! - [`Instances`]: copies of whole trees ([`BottomLevel`]s) placed by transforms, a primitive
//!   set whose tree is the top level of a two-level structure.
//! - [`Accel`]: any structure behind one type, chosen at run time by [`AccelKind`].
//! - [`Updater`]: a tree kept fit for moving primitives by an [`UpdateStrategy`] (refit,
//!   refit and reinsertion, rebuild, or a policy that rebuilds when refitting has decayed it).
//! - [`SplitMix64`]: the seeded random stream of the benchmark's rays, the procedural scenes
//!   and the renderer's samples.

mod accel;
mod brute;
mod builders;
mod bvh;
mod dynamic;
mod geometry;
mod instances;
mod layout;
mod named;
mod prefetch;
mod primitives;
mod query;
mod rng;
mod update;
mod wide;

pub use accel::{Accel, AccelKind, Structure};
pub use brute::Brute;
pub use builders::{
    optimize, optimize_rounds, BuildError, BuildInput, BuildOptions, Builder, BuilderKind,
    Optimized, MAX_BINS,
};
pub use bvh::{Bvh, BvhStats, Node, Nodes, SahCosts, ValidationError, MAX_DEPTH};
pub use dynamic::DynamicBvh;
pub use geometry::{Aabb, ClosestPoint, Hit, PreparedRay, Ray, Sphere, Triangle};
pub use instances::{BottomLevel, Instance, InstanceError, Instances};
pub use layout::{Layout, LeafOrdered, OrderedBvh};
pub use primitives::{triangle_bounds, Permute, Primitives, TriangleMesh};
pub use query::{
    BatchError, BatchOptions, Batched, ClosestPointTree, ClosestPoints, PointHit, Query,
    TraversalStats, WindingNumbers, DEFAULT_BETA,
};
pub use rng::SplitMix64;
pub use update::{UpdateReport, UpdateStrategy, UpdatedTree, Updater, WideUpdater};
pub use wide::{
    Indexed, Isa, Leaves, TriangleBlocks, WideBvh, WideNode, WideValidationError, PACKET_SIZES,
};

/// Re-exported so users name the same vector type as the library.
pub use glam::Vec3;
