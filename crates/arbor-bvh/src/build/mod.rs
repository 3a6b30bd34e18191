//! Builders. Each sees only primitive boxes and centroids ([`BuildInput`]) and produces the
//! same [`Bvh`], so one tree type serves triangles, spheres and any later primitive.

mod arena;
mod insertion;
mod lbvh;
mod median;
mod midpoint;
mod morton;
mod optimize;
mod ploc;
mod sah;
mod sweep;
mod topdown;

pub use insertion::DynamicBvh;
pub use optimize::optimize;
pub use sah::MAX_BINS;

use std::fmt;
use std::str::FromStr;

use glam::Vec3;

use crate::{Aabb, Bvh, Primitives, SahCosts};

/// What builders see of the primitives.
#[derive(Clone, Debug, Default)]
pub struct BuildInput {
    pub boxes: Vec<Aabb>,
    pub centroids: Vec<Vec3>,
}

/// Why a tree could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BuildError {
    #[error("primitive {index} has a non-finite bounding box ({bounds:?}): NaN or infinite coordinates cannot be placed in a tree")]
    NonFiniteBox { index: usize, bounds: Aabb },
    #[error("primitive {index} has an empty bounding box ({bounds:?})")]
    EmptyBox { index: usize, bounds: Aabb },
    #[error("{boxes} boxes but {centroids} centroids")]
    LengthMismatch { boxes: usize, centroids: usize },
    #[error("{0} primitives is more than a tree indexes (u32)")]
    TooMany(usize),
}

impl BuildInput {
    /// Checked input: every box finite and non-empty, one centroid per box.
    pub fn new(boxes: Vec<Aabb>, centroids: Vec<Vec3>) -> Result<Self, BuildError> {
        if boxes.len() != centroids.len() {
            return Err(BuildError::LengthMismatch {
                boxes: boxes.len(),
                centroids: centroids.len(),
            });
        }
        if boxes.len() >= u32::MAX as usize {
            return Err(BuildError::TooMany(boxes.len()));
        }
        for (index, (b, c)) in boxes.iter().zip(&centroids).enumerate() {
            if !b.is_finite() || !c.is_finite() {
                return Err(BuildError::NonFiniteBox { index, bounds: *b });
            }
            if b.is_empty() {
                return Err(BuildError::EmptyBox { index, bounds: *b });
            }
        }
        Ok(Self { boxes, centroids })
    }

    /// The boxes and centroids of a primitive set.
    pub fn from_primitives<P: Primitives + ?Sized>(prims: &P) -> Result<Self, BuildError> {
        let n = prims.len();
        Self::new(
            (0..n).map(|i| prims.bounds(i)).collect(),
            (0..n).map(|i| prims.centroid(i)).collect(),
        )
    }

    pub fn len(&self) -> usize {
        self.boxes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.boxes.is_empty()
    }
}

/// The construction methods.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BuilderKind {
    /// Split at the midpoint of the centroid bounds on their longest axis, leaves of at most
    /// `max_leaf_size` primitives: the method of the reference tracer, with its faults fixed.
    Midpoint,
    /// Object median on the longest axis; leaf size by the SAH.
    Median,
    /// Binned SAH over `bins` equal-width bins per axis.
    Sah,
    /// Full-sweep SAH over the sorted centroids.
    Sweep,
    /// Morton codes, radix sort, Karras' radix tree; leaves collapsed by the SAH.
    Lbvh,
    /// Parallel locally-ordered clustering over the Morton order.
    Ploc,
    /// One primitive at a time into the cheapest place (branch and bound).
    Insertion,
}

impl BuilderKind {
    /// Every builder, in the order tables list them.
    pub const ALL: &'static [BuilderKind] = &[
        BuilderKind::Midpoint,
        BuilderKind::Median,
        BuilderKind::Sah,
        BuilderKind::Sweep,
        BuilderKind::Lbvh,
        BuilderKind::Ploc,
        BuilderKind::Insertion,
    ];

    pub fn name(self) -> &'static str {
        match self {
            BuilderKind::Midpoint => "midpoint",
            BuilderKind::Median => "median",
            BuilderKind::Sah => "sah",
            BuilderKind::Sweep => "sweep",
            BuilderKind::Lbvh => "lbvh",
            BuilderKind::Ploc => "ploc",
            BuilderKind::Insertion => "insertion",
        }
    }
}

impl fmt::Display for BuilderKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for BuilderKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .iter()
            .copied()
            .find(|b| b.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Self::ALL.iter().map(|b| b.name()).collect();
                format!("unknown builder `{s}`; known: {}", names.join(", "))
            })
    }
}

/// A build preset: which builder and its parameters, as plain data.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildOptions {
    pub builder: BuilderKind,
    /// Largest leaf the builder makes. `midpoint` makes every leaf it can this large; the
    /// SAH-driven builders make smaller leaves where the SAH says so.
    pub max_leaf_size: usize,
    /// Bins per axis of `sah` (2 to [`MAX_BINS`]).
    pub bins: usize,
    /// The SAH constants the cost-driven builders optimise for.
    pub costs: SahCosts,
    /// How many clusters on either side `ploc` searches for a nearest neighbour.
    pub ploc_radius: usize,
    /// Run the insertion-based optimiser on the built tree.
    pub optimize: bool,
}

impl Default for BuildOptions {
    fn default() -> Self {
        Self::new(BuilderKind::Midpoint)
    }
}

impl BuildOptions {
    /// The default preset of a builder.
    pub fn new(builder: BuilderKind) -> Self {
        Self {
            builder,
            max_leaf_size: match builder {
                BuilderKind::Midpoint => 3,
                _ => 8,
            },
            bins: 32,
            costs: SahCosts::default(),
            ploc_radius: 16,
            optimize: false,
        }
    }
}

impl Bvh {
    /// Build a tree over checked input.
    pub fn build(input: &BuildInput, options: &BuildOptions) -> Bvh {
        let bvh = Self::build_unoptimized(input, options);
        if options.optimize {
            optimize(&bvh, options.costs).0
        } else {
            bvh
        }
    }

    fn build_unoptimized(input: &BuildInput, options: &BuildOptions) -> Bvh {
        match options.builder {
            BuilderKind::Midpoint => topdown::build(input, &midpoint::Midpoint { options }),
            BuilderKind::Median => topdown::build(input, &median::Median { options }),
            BuilderKind::Sah => topdown::build(input, &sah::BinnedSah { options }),
            BuilderKind::Sweep => topdown::build(input, &sweep::Sweep { options }),
            BuilderKind::Lbvh => lbvh::build(input, options),
            BuilderKind::Ploc => ploc::build(input, options),
            BuilderKind::Insertion => insertion::build(input, options),
        }
    }

    /// Build a tree over a primitive set, refusing non-finite boxes.
    pub fn build_primitives<P: Primitives + ?Sized>(
        prims: &P,
        options: &BuildOptions,
    ) -> Result<Bvh, BuildError> {
        Ok(Self::build(&BuildInput::from_primitives(prims)?, options))
    }
}

#[cfg(test)]
mod tests;
