//! Builders. Each sees only primitive boxes and centroids ([`BuildInput`]) and produces the
//! same [`Bvh`], so one tree type serves triangles, spheres and any later primitive.

pub(crate) mod arena;
mod assemble;
mod insertion;
mod lbvh;
mod median;
mod midpoint;
mod morton;
mod optimize;
mod ploc;
pub(crate) mod reinsert;
mod sah;
mod sbvh;
mod sweep;
mod topdown;

pub use optimize::{optimize, optimize_rounds, Optimized};
pub use sah::MAX_BINS;

use glam::Vec3;
use rayon::prelude::*;

use crate::{Aabb, Bvh, Primitives, SahCosts};

/// Inputs at least this large are read and checked in parallel, in chunks this large.
const PARALLEL_INPUT: usize = 1 << 14;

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
    #[error("primitive {index} has a non-finite centroid ({centroid:?}) in a finite box")]
    NonFiniteCentroid { index: usize, centroid: Vec3 },
    #[error("primitive {index} has an empty bounding box ({bounds:?})")]
    EmptyBox { index: usize, bounds: Aabb },
    #[error("{boxes} boxes but {centroids} centroids")]
    LengthMismatch { boxes: usize, centroids: usize },
    #[error("{0} primitives is more than a tree indexes (u32)")]
    TooMany(usize),
    #[error("{0}")]
    Isa(String),
    #[error(transparent)]
    Instances(#[from] crate::InstanceError),
    #[error("the primitives no longer hold triangles only, which an 8-wide tree of triangle blocks needs")]
    NotTriangles,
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
        let check = |(index, (b, c)): (usize, (&Aabb, &Vec3))| {
            if !b.is_finite() {
                Err(BuildError::NonFiniteBox { index, bounds: *b })
            } else if !c.is_finite() {
                Err(BuildError::NonFiniteCentroid {
                    index,
                    centroid: *c,
                })
            } else if b.is_empty() {
                Err(BuildError::EmptyBox { index, bounds: *b })
            } else {
                Ok(())
            }
        };
        // The first bad primitive is reported, however the work was split.
        if let Some(e) = boxes
            .par_iter()
            .zip(&centroids)
            .enumerate()
            .with_min_len(PARALLEL_INPUT)
            .map(check)
            .find_map_first(Result::err)
        {
            return Err(e);
        }
        Ok(Self { boxes, centroids })
    }

    /// The boxes and centroids of a primitive set.
    pub fn from_primitives<P: Primitives + ?Sized>(prims: &P) -> Result<Self, BuildError> {
        let n = prims.len();
        let (boxes, centroids) = (0..n)
            .into_par_iter()
            .with_min_len(PARALLEL_INPUT)
            .map(|i| prims.bounds_and_centroid(i))
            .unzip();
        Self::new(boxes, centroids)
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
    /// Binned SAH with spatial splits (Stich, Friedrich and Dietrich 2009): a primitive may be
    /// cut between children, so it can sit in several leaves.
    Sbvh,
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
        BuilderKind::Sbvh,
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
            BuilderKind::Sbvh => "sbvh",
            BuilderKind::Lbvh => "lbvh",
            BuilderKind::Ploc => "ploc",
            BuilderKind::Insertion => "insertion",
        }
    }
}

crate::named_enum!(BuilderKind, "builder");

/// A builder with the parameters that only it takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Builder {
    Midpoint,
    Median,
    /// Binned SAH over `bins` equal-width bins per axis (2 to [`MAX_BINS`]).
    Sah {
        bins: usize,
    },
    Sweep,
    /// Binned SAH with spatial splits, adding at most `duplication` percent more references
    /// than primitives.
    Sbvh {
        duplication: u32,
    },
    Lbvh,
    /// PLOC, each cluster searching `radius` neighbours on either side.
    Ploc {
        radius: usize,
    },
    Insertion,
}

impl Builder {
    /// Bins per axis of `sah` unless told otherwise: Wald (2007) finds 16 to 32 bins lose
    /// almost nothing against a full sweep.
    pub const DEFAULT_BINS: usize = 32;
    /// The neighbourhood of `ploc` unless told otherwise: Meister and Bittner (2018) find
    /// radii from 10 to 25 give about the same quality.
    pub const DEFAULT_PLOC_RADIUS: usize = 16;
    /// The reference budget of `sbvh` unless told otherwise, in percent of the primitives:
    /// about what the issue asked for and Embree's high quality allows (its default split
    /// factor lets a build grow by 20 to 30 %).
    pub const DEFAULT_DUPLICATION: u32 = 30;

    /// A builder with its default parameters.
    pub fn new(kind: BuilderKind) -> Self {
        match kind {
            BuilderKind::Midpoint => Builder::Midpoint,
            BuilderKind::Median => Builder::Median,
            BuilderKind::Sah => Builder::Sah {
                bins: Self::DEFAULT_BINS,
            },
            BuilderKind::Sweep => Builder::Sweep,
            BuilderKind::Sbvh => Builder::Sbvh {
                duplication: Self::DEFAULT_DUPLICATION,
            },
            BuilderKind::Lbvh => Builder::Lbvh,
            BuilderKind::Ploc => Builder::Ploc {
                radius: Self::DEFAULT_PLOC_RADIUS,
            },
            BuilderKind::Insertion => Builder::Insertion,
        }
    }

    /// The builder's name, without its parameters.
    pub fn kind(&self) -> BuilderKind {
        match self {
            Builder::Midpoint => BuilderKind::Midpoint,
            Builder::Median => BuilderKind::Median,
            Builder::Sah { .. } => BuilderKind::Sah,
            Builder::Sweep => BuilderKind::Sweep,
            Builder::Sbvh { .. } => BuilderKind::Sbvh,
            Builder::Lbvh => BuilderKind::Lbvh,
            Builder::Ploc { .. } => BuilderKind::Ploc,
            Builder::Insertion => BuilderKind::Insertion,
        }
    }
}

/// A build preset: which builder and its parameters, as plain data.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildOptions {
    pub builder: Builder,
    /// Largest leaf the builder makes. `midpoint` makes every leaf it can this large; the
    /// SAH-driven builders make smaller leaves where the SAH says so.
    pub max_leaf_size: usize,
    /// The SAH constants the cost-driven builders optimise for.
    pub costs: SahCosts,
    /// Run the insertion-based optimiser on the built tree.
    pub optimize: bool,
}

impl Default for BuildOptions {
    /// The builder whose trees trace fastest on the shared scenes: binned SAH.
    fn default() -> Self {
        Self::new(BuilderKind::Sah)
    }
}

impl BuildOptions {
    /// The default preset of a builder.
    pub fn new(kind: BuilderKind) -> Self {
        Self {
            builder: Builder::new(kind),
            max_leaf_size: match kind {
                BuilderKind::Midpoint => 3,
                _ => 8,
            },
            costs: SahCosts::default(),
            optimize: false,
        }
    }

    /// The fastest build, for geometry that changes every frame: `lbvh`.
    pub fn fast() -> Self {
        Self::new(BuilderKind::Lbvh)
    }

    /// The best trees, for geometry built once and traced long: `sah` and the optimiser.
    pub fn quality() -> Self {
        Self {
            optimize: true,
            ..Self::new(BuilderKind::Sah)
        }
    }

    /// The reference tracer's method, with its faults fixed: `midpoint`.
    pub fn reference() -> Self {
        Self::new(BuilderKind::Midpoint)
    }

    /// The builder's name.
    pub fn kind(&self) -> BuilderKind {
        self.builder.kind()
    }
}

impl Bvh {
    /// Build a tree over checked input. `sbvh` sees only boxes here, so it cuts a box, not
    /// the primitive in it: [`Bvh::build_primitives`] clips triangles.
    pub fn build(input: &BuildInput, options: &BuildOptions) -> Bvh {
        Self::build_split(input, options, Target::Binary, &|_, axis, pos, within| {
            Some(within.split_at(axis, pos))
        })
    }

    fn build_split(
        input: &BuildInput,
        options: &BuildOptions,
        target: Target,
        split: &sbvh::SplitFn,
    ) -> Bvh {
        Self::finished(
            Self::build_unoptimized(input, options, target, split),
            options,
        )
    }

    fn build_unoptimized(
        input: &BuildInput,
        options: &BuildOptions,
        target: Target,
        split: &sbvh::SplitFn,
    ) -> Bvh {
        if let Some(rule) = split_rule(options, target) {
            return topdown::build(input, &*rule);
        }
        let whole = target.whole(options);
        match options.builder {
            Builder::Sbvh { duplication } => {
                sbvh::build(input, options, Builder::DEFAULT_BINS, duplication, split)
            }
            Builder::Lbvh => lbvh::build(input, options, whole),
            Builder::Ploc { radius } => ploc::build(input, options, radius),
            Builder::Insertion => insertion::build(input, options),
            Builder::Midpoint | Builder::Median | Builder::Sah { .. } | Builder::Sweep => {
                unreachable!("a top-down builder, built by its split rule above")
            }
        }
    }

    /// `bvh`, optimised when the options ask for it.
    fn finished(bvh: Bvh, options: &BuildOptions) -> Bvh {
        if options.optimize {
            optimize(&bvh, options.costs).bvh
        } else {
            bvh
        }
    }

    /// Build a tree over a primitive set, refusing non-finite boxes. `sbvh` cuts primitives
    /// by [`Primitives::split_bounds`].
    pub fn build_primitives<P: Primitives + ?Sized>(
        prims: &P,
        options: &BuildOptions,
    ) -> Result<Bvh, BuildError> {
        Self::build_primitives_for(prims, options, Target::Binary)
    }

    /// The binary tree to collapse into a wide one ([`crate::WideBvh`], the `bvh4` and
    /// `bvh8` accelerators): as [`Bvh::build_primitives`], but `sah` leaves ranges of three
    /// primitives or fewer whole (one triangle block), without searching them for a split,
    /// and `lbvh` makes every subtree of four or fewer one leaf (see `Target::whole`). On
    /// the shared scenes the 8-wide tree of `sah` costs the same within 0.5 % for 8 % less
    /// build time; `lbvh`'s (of three or fewer then) cost up to 2.4 % more (dabrovic-sponza)
    /// for 10 to 18 % less time with the collapse.
    pub fn build_primitives_for_wide<P: Primitives + ?Sized>(
        prims: &P,
        options: &BuildOptions,
    ) -> Result<Bvh, BuildError> {
        Self::build_primitives_for(prims, options, Target::Wide)
    }

    fn build_primitives_for<P: Primitives + ?Sized>(
        prims: &P,
        options: &BuildOptions,
        target: Target,
    ) -> Result<Bvh, BuildError> {
        // The top-down builders read the primitives straight into their references, with the
        // input's checks on the way: one pass over the primitives and one over the
        // references, where the input's arrays took two (and one to check them) before the
        // references were copied from them. Bad input is named by the input's checks below.
        if let Some(rule) = split_rule(options, target) {
            if prims.len() < u32::MAX as usize {
                let (refs, bounds, valid) =
                    topdown::references(prims.len(), |i| prims.bounds_and_centroid(i));
                if valid {
                    return Ok(Self::finished(
                        topdown::build_from(refs, bounds, &*rule),
                        options,
                    ));
                }
            }
        }
        // So does `lbvh`, which reads them twice (for the codes, and for the boxes in their
        // order).
        if options.builder == Builder::Lbvh && prims.len() < u32::MAX as usize {
            let whole = target.whole(options);
            let bvh = lbvh::build_from(
                prims.len(),
                |i| prims.bounds(i),
                |i| prims.centroid(i),
                options,
                whole,
            );
            if let Some(bvh) = bvh {
                return Ok(Self::finished(bvh, options));
            }
        }
        let input = BuildInput::from_primitives(prims)?;
        Ok(Self::build_split(
            &input,
            options,
            target,
            &|i, axis, pos, within| prims.split_bounds(i as usize, axis, pos, within),
        ))
    }
}

/// The split rule of a top-down builder (`None` for the others).
fn split_rule(options: &BuildOptions, target: Target) -> Option<Box<dyn topdown::SplitRule + '_>> {
    let whole = target.whole(options);
    Some(match options.builder {
        Builder::Midpoint => Box::new(midpoint::Midpoint { options }),
        Builder::Median => Box::new(median::Median { options }),
        Builder::Sah { bins } => Box::new(sah::BinnedSah {
            options,
            bins,
            whole,
        }),
        Builder::Sweep => Box::new(sweep::Sweep { options }),
        _ => return None,
    })
}

/// What a binary tree is built for.
#[derive(Clone, Copy)]
enum Target {
    /// Traced as it is.
    Binary,
    /// Collapsed into a wide tree.
    Wide,
}

impl Target {
    /// The ranges (`sah`) and subtrees (`lbvh`) of at most this many primitives that stay one
    /// leaf. For a wide tree three: they fit one triangle block, which the wide tree tests at
    /// once, so splitting them lets the collapse give them two or three slots of a node
    /// instead of one block, which seldom pays. Not searching them saved `sah` 8 % of its
    /// build (conference, igea; 1 thread) for 8-wide SAH costs within 0.5 % of before on
    /// every shared scene; four saved 12 to 17 %, but cost up to 1.2 % (sibenik). `lbvh`,
    /// the builder for scenes that change every frame, takes four, a full block: its
    /// builds took 10 to 35 % less time at 1 thread on the larger scenes (conference 93 ->
    /// 60 ms, igea 76 -> 54; medians of 3 interleaved bench runs) for 8-wide SAH costs 0.2
    /// to 2.6 % higher (conference 26.37 -> 27.06). Never more than the options' largest
    /// leaf.
    fn whole(self, options: &BuildOptions) -> usize {
        let whole = match (self, options.builder) {
            (Target::Binary, _) => 1,
            (Target::Wide, Builder::Lbvh) => 4,
            (Target::Wide, _) => 3,
        };
        whole.min(options.max_leaf_size)
    }
}

#[cfg(test)]
mod tests;
