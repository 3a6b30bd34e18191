//! [`Accel`]: any structure behind one type, chosen at run time.
//!
//! A structure joins by implementing [`Query`] and [`Structure`]; `Accel` delegates every
//! query to it, so a new structure needs no new arm in any query method, only a way to be
//! built in [`Accel::build`].

use std::fmt;

use crate::layout::OrderedBvh;
use crate::primitives::Permute;
use crate::query::forward_query;
use crate::{
    BatchError, BatchOptions, Batched, Brute, BuildError, BuildInput, BuildOptions, Bvh, Hit,
    Indexed, Isa, Layout, Leaves, PreparedRay, Primitives, Query, Ray, SahCosts, TraversalStats,
    TriangleBlocks, WideBvh,
};

/// Which acceleration to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AccelKind {
    /// The fastest tree: today the 8-wide one ([`AccelKind::FASTEST`]).
    Bvh,
    /// The binary tree the builders make, traversed one box at a time.
    Bvh2,
    /// The binary tree collapsed to 4 children a node, tested in SSE lanes.
    Bvh4,
    /// The binary tree collapsed to 8 children a node, tested in AVX2 lanes.
    Bvh8,
    /// No structure: every primitive for every ray.
    Brute,
}

impl AccelKind {
    pub const ALL: [AccelKind; 5] = [
        AccelKind::Bvh,
        AccelKind::Bvh2,
        AccelKind::Bvh4,
        AccelKind::Bvh8,
        AccelKind::Brute,
    ];

    /// What `bvh` stands for: the width that traced fastest on the shared scenes in the
    /// benchmark (see the README's Performance section).
    pub const FASTEST: AccelKind = AccelKind::Bvh8;

    pub fn name(self) -> &'static str {
        match self {
            AccelKind::Bvh => "bvh",
            AccelKind::Bvh2 => "bvh2",
            AccelKind::Bvh4 => "bvh4",
            AccelKind::Bvh8 => "bvh8",
            AccelKind::Brute => "brute",
        }
    }

    /// The kind `bvh` stands for resolved; others as they are.
    pub fn resolved(self) -> AccelKind {
        match self {
            AccelKind::Bvh => Self::FASTEST,
            k => k,
        }
    }

    /// Children per node (0 for brute force).
    pub fn width(self) -> usize {
        match self.resolved() {
            AccelKind::Bvh2 => 2,
            AccelKind::Bvh4 => 4,
            AccelKind::Bvh8 => 8,
            _ => 0,
        }
    }
}

crate::named_enum!(AccelKind, "accelerator");

/// What every structure tells about itself, beside answering queries.
pub trait Structure<P: Primitives + ?Sized>: Query<P> {
    /// Bytes of the structure, with any copy of the primitives it keeps (0 for brute force).
    fn bytes(&self) -> usize;
    /// The binary tree it traverses, if it has one (for its statistics).
    fn tree(&self) -> Option<&Bvh>;
    /// Children per node: 2 for a binary tree, 0 for brute force.
    fn width(&self) -> usize {
        if self.tree().is_some() {
            2
        } else {
            0
        }
    }
    /// The instruction set its queries run on.
    fn isa(&self) -> Isa {
        Isa::Scalar
    }
    /// Nodes of the tree it traverses.
    fn nodes(&self) -> usize {
        self.tree().map_or(0, |t| t.nodes.len())
    }
    /// The SAH cost of the tree it traverses.
    fn sah_cost(&self, costs: SahCosts) -> Option<f64> {
        self.tree().map(|t| t.sah_cost(costs))
    }
}

impl<P: Primitives + ?Sized> Structure<P> for Brute {
    fn bytes(&self) -> usize {
        0
    }
    fn tree(&self) -> Option<&Bvh> {
        None
    }
}

impl<P: Primitives + ?Sized> Structure<P> for Bvh {
    fn bytes(&self) -> usize {
        Bvh::bytes(self)
    }
    fn tree(&self) -> Option<&Bvh> {
        Some(self)
    }
}

macro_rules! wide_structure {
    ($n:literal) => {
        impl<V: Leaves, Q: Primitives + ?Sized> Structure<Q> for WideBvh<$n, V> {
            fn bytes(&self) -> usize {
                WideBvh::bytes(self)
            }
            fn tree(&self) -> Option<&Bvh> {
                None
            }
            fn width(&self) -> usize {
                $n
            }
            fn isa(&self) -> Isa {
                WideBvh::isa(self)
            }
            fn nodes(&self) -> usize {
                WideBvh::nodes(self).len()
            }
            fn sah_cost(&self, costs: SahCosts) -> Option<f64> {
                Some(WideBvh::sah_cost(self, costs))
            }
        }
    };
}

wide_structure!(4);
wide_structure!(8);

impl<P: Permute + Send + Sync, Q: Primitives + ?Sized> Structure<Q> for OrderedBvh<P> {
    fn bytes(&self) -> usize {
        OrderedBvh::bytes(self)
    }
    fn tree(&self) -> Option<&Bvh> {
        Some(self.bvh())
    }
}

/// An N-wide tree over `prims`: triangles in SIMD blocks when the set holds triangles only,
/// a leaf-ordered copy of any other set.
fn wide_tree<const N: usize, P: Permute + Send + Sync + 'static>(
    bvh: &Bvh,
    prims: &P,
    isa: Isa,
) -> Box<dyn Structure<P>>
where
    WideBvh<N, TriangleBlocks>: Structure<P>,
    WideBvh<N, Indexed<P>>: Structure<P>,
{
    match prims.as_triangles() {
        Some(tris) => Box::new(WideBvh::<N, TriangleBlocks>::over_triangles(bvh, tris, isa)),
        None => Box::new(WideBvh::<N, Indexed<P>>::new(bvh, prims, isa)),
    }
}

/// An acceleration structure over a primitive set `P`, of a kind chosen at run time.
pub struct Accel<P: Primitives + ?Sized> {
    kind: AccelKind,
    layout: Layout,
    structure: Box<dyn Structure<P>>,
}

impl<P: Primitives + ?Sized> fmt::Debug for Accel<P> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Accel")
            .field("kind", &self.kind)
            .field("layout", &self.layout)
            .field("bytes", &self.bytes())
            .finish()
    }
}

impl<P: Permute + Send + Sync + 'static> Accel<P> {
    /// Build the chosen acceleration over `prims`, a tree in the default layout (leaf order).
    ///
    /// This is generic over the primitives, so each crate that calls it compiles every
    /// structure's traversal for its `P` (a release build shares no generic code between
    /// crates). A set of primitives used from several crates is best given one non-generic
    /// function that calls this, in its own crate, as [`TriangleMesh::build_accel`] is: the
    /// rest goes through the structure's table, made where it is built.
    ///
    /// [`TriangleMesh::build_accel`]: crate::TriangleMesh::build_accel
    pub fn build(kind: AccelKind, prims: &P, options: &BuildOptions) -> Result<Self, BuildError> {
        Self::build_with_layout(kind, prims, options, Layout::default())
    }

    /// Build the chosen acceleration over `prims`. A binary tree reaches its primitives in
    /// `layout`; a wide tree always reads a leaf-ordered copy; brute force reads the caller's
    /// primitives as they are (its layout is `indexed`). A wide tree runs on the ISA that
    /// [`Isa::from_env`] picks (an `ARBOR_ISA` the machine lacks is an error).
    pub fn build_with_layout(
        kind: AccelKind,
        prims: &P,
        options: &BuildOptions,
        layout: Layout,
    ) -> Result<Self, BuildError> {
        let isa = Isa::from_env().map_err(BuildError::Isa)?;
        Self::build_on(kind, prims, options, layout, isa)
    }

    /// [`Accel::build_with_layout`] with the ISA of a wide tree given (lowered to one that
    /// fits its width and the machine has; binary trees and brute force are scalar).
    pub fn build_on(
        kind: AccelKind,
        prims: &P,
        options: &BuildOptions,
        layout: Layout,
        isa: Isa,
    ) -> Result<Self, BuildError> {
        let isa = if isa.available() { isa } else { Isa::best() };
        let wide = |prims: &P| -> Result<(Bvh, Isa), BuildError> {
            // A wide node marks leaves with the top bit of a slot index.
            if prims.len() >= crate::wide::MAX_PRIMITIVES {
                return Err(BuildError::TooMany(prims.len()));
            }
            Ok((Bvh::build_primitives_for_wide(prims, options)?, isa))
        };
        let structure: Box<dyn Structure<P>> = match (kind.resolved(), layout) {
            (AccelKind::Bvh4, _) => {
                let (bvh, isa) = wide(prims)?;
                return Ok(Self::from_structure(
                    kind,
                    Layout::Ordered,
                    wide_tree::<4, P>(&bvh, prims, isa),
                ));
            }
            (AccelKind::Bvh8 | AccelKind::Bvh, _) => {
                let (bvh, isa) = wide(prims)?;
                return Ok(Self::from_structure(
                    kind,
                    Layout::Ordered,
                    wide_tree::<8, P>(&bvh, prims, isa),
                ));
            }
            (AccelKind::Brute, _) => {
                // Refuse the same input a tree would, so both accelerators agree on what is
                // valid.
                BuildInput::from_primitives(prims)?;
                return Ok(Self::from_structure(kind, Layout::Indexed, Box::new(Brute)));
            }
            (AccelKind::Bvh2, Layout::Indexed) => Box::new(Bvh::build_primitives(prims, options)?),
            (AccelKind::Bvh2, Layout::Ordered) => {
                prims.leaf_ordered(Bvh::build_primitives(prims, options)?)
            }
        };
        Ok(Self::from_structure(kind, layout, structure))
    }
}

impl<P: Primitives + ?Sized> Accel<P> {
    /// Any structure, under a kind and layout name.
    pub fn from_structure(
        kind: AccelKind,
        layout: Layout,
        structure: Box<dyn Structure<P>>,
    ) -> Self {
        Self {
            kind,
            layout,
            structure,
        }
    }

    pub fn kind(&self) -> AccelKind {
        self.kind
    }

    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// The binary tree, if the structure has one.
    pub fn bvh(&self) -> Option<&Bvh> {
        self.structure.tree()
    }

    /// Bytes of the structure (0 for brute force), any copy of the primitives included.
    pub fn bytes(&self) -> usize {
        self.structure.bytes()
    }

    /// Children per node (0 for brute force).
    pub fn width(&self) -> usize {
        self.structure.width()
    }

    /// The instruction set the queries run on.
    pub fn isa(&self) -> Isa {
        self.structure.isa()
    }

    /// Nodes of the tree traversed (0 for brute force).
    pub fn nodes(&self) -> usize {
        self.structure.nodes()
    }

    /// SAH cost of the tree traversed (`None` for brute force).
    pub fn sah_cost(&self, costs: SahCosts) -> Option<f64> {
        self.structure.sah_cost(costs)
    }
}

impl<P: Primitives + ?Sized> Query<P> for Accel<P> {
    forward_query!(self => self.structure);
}
