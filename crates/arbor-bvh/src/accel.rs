//! [`Accel`]: any structure behind one type, chosen at run time.
//!
//! A structure joins by implementing [`Query`] and [`Structure`]; `Accel` delegates every
//! query to it, so a new structure needs no new arm in any query method, only a way to be
//! built in [`Accel::build`].

use std::fmt;
use std::str::FromStr;

use crate::layout::OrderedBvh;
use crate::primitives::Permute;
use crate::query::forward_batches;
use crate::{
    BatchError, BatchOptions, Batched, Brute, BuildError, BuildInput, BuildOptions, Bvh, Hit,
    Layout, PreparedRay, Primitives, Query, Ray, TraversalStats,
};

/// Which acceleration to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AccelKind {
    Bvh,
    Brute,
}

impl AccelKind {
    pub const ALL: [AccelKind; 2] = [AccelKind::Bvh, AccelKind::Brute];

    pub fn name(self) -> &'static str {
        match self {
            AccelKind::Bvh => "bvh",
            AccelKind::Brute => "brute",
        }
    }
}

impl fmt::Display for AccelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for AccelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown accelerator `{s}`; known: bvh, brute"))
    }
}

/// What every structure tells about itself, beside answering queries.
pub trait Structure<P: Primitives + ?Sized>: Query<P> {
    /// Bytes of the structure, with any copy of the primitives it keeps (0 for brute force).
    fn bytes(&self) -> usize;
    /// The binary tree it traverses, if it has one (for node counts and the SAH cost).
    fn tree(&self) -> Option<&Bvh>;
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

impl<P: Permute + Send + Sync, Q: Primitives + ?Sized> Structure<Q> for OrderedBvh<P> {
    fn bytes(&self) -> usize {
        OrderedBvh::bytes(self)
    }
    fn tree(&self) -> Option<&Bvh> {
        Some(self.bvh())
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
    pub fn build(kind: AccelKind, prims: &P, options: &BuildOptions) -> Result<Self, BuildError> {
        Self::build_with_layout(kind, prims, options, Layout::default())
    }

    /// Build the chosen acceleration over `prims`. A tree reaches its primitives in `layout`;
    /// brute force reads the caller's primitives as they are (its layout is `indexed`).
    pub fn build_with_layout(
        kind: AccelKind,
        prims: &P,
        options: &BuildOptions,
        layout: Layout,
    ) -> Result<Self, BuildError> {
        let structure: Box<dyn Structure<P>> = match (kind, layout) {
            (AccelKind::Brute, _) => {
                // Refuse the same input a tree would, so both accelerators agree on what is
                // valid.
                BuildInput::from_primitives(prims)?;
                return Ok(Self::from_structure(kind, Layout::Indexed, Box::new(Brute)));
            }
            (AccelKind::Bvh, Layout::Indexed) => Box::new(Bvh::build_primitives(prims, options)?),
            (AccelKind::Bvh, Layout::Ordered) => {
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
}

impl<P: Primitives + ?Sized> Query<P> for Accel<P> {
    #[inline]
    fn closest_hit_from(
        &self,
        prims: &P,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        self.structure.closest_hit_from(prims, ray, hit, stats)
    }

    #[inline]
    fn any_hit_from(
        &self,
        prims: &P,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        self.structure.any_hit_from(prims, ray, hit, stats)
    }

    forward_batches!(self => self.structure);
}
