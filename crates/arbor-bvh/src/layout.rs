//! Layouts: how a query reaches a tree's primitives.
//!
//! With [`Layout::Indexed`] a leaf indexes the caller's primitives through the tree's order,
//! so neighbouring slots of a leaf jump around the caller's array. [`Layout::Ordered`] copies
//! the primitives into the order of the leaves ([`LeafOrdered`]), so a leaf reads memory in
//! sequence. Hits still report the caller's index, and ties still go by it, so the answers are
//! exactly those of the indexed layout; the copy costs memory and a little build time.

use crate::bvh::traverse::{dispatch, Flat};
use crate::primitives::Permute;
use crate::{Aabb, Bvh, Hit, PreparedRay, Primitives, Query, TraversalStats, Vec3};

/// How a tree reaches its primitives.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Layout {
    /// Through the tree's primitive order into the caller's primitives.
    Indexed,
    /// Through a copy of the primitives in leaf order (the default: it traces faster).
    #[default]
    Ordered,
}

impl Layout {
    pub const ALL: [Layout; 2] = [Layout::Indexed, Layout::Ordered];

    pub fn name(self) -> &'static str {
        match self {
            Layout::Indexed => "indexed",
            Layout::Ordered => "ordered",
        }
    }
}

crate::named_enum!(Layout, "layout");

/// A primitive set copied into another order, each primitive answering with its original
/// index.
#[derive(Clone, Debug)]
pub struct LeafOrdered<P> {
    prims: P,
    /// The original index of the primitive at each position of `prims`.
    ids: Vec<u32>,
}

impl<P> LeafOrdered<P> {
    /// A copy and the original index of each of its primitives.
    pub(crate) fn from_parts(prims: P, ids: Vec<u32>) -> Self {
        Self { prims, ids }
    }

    /// The original index of the primitive at position `i`.
    pub fn original_index(&self, i: usize) -> u32 {
        self.ids[i]
    }
}

impl<P: Permute> LeafOrdered<P> {
    /// Bytes of the copy and its indices.
    pub fn bytes(&self) -> usize {
        self.prims.bytes() + self.ids.len() * 4
    }
}

impl<P: Primitives> Primitives for LeafOrdered<P> {
    fn len(&self) -> usize {
        self.prims.len()
    }

    fn bounds(&self, i: usize) -> Aabb {
        self.prims.bounds(i)
    }

    fn centroid(&self, i: usize) -> Vec3 {
        self.prims.centroid(i)
    }

    fn bounds_and_centroid(&self, i: usize) -> (Aabb, Vec3) {
        self.prims.bounds_and_centroid(i)
    }

    #[inline(always)]
    fn intersect_as(&self, i: u32, _id: u32, ray: &PreparedRay, hit: &mut Hit) -> bool {
        self.prims.intersect_as_listed(i, &self.ids, ray, hit)
    }

    #[inline(always)]
    fn occlude_as(&self, i: u32, _id: u32, ray: &PreparedRay, hit: &mut Hit) -> bool {
        self.prims.occlude_as_listed(i, &self.ids, ray, hit)
    }
}

/// A tree with its primitives copied into leaf order: a structure of its own, which answers
/// every query from its copy (the primitive set passed to a query is not read).
#[derive(Clone, Debug)]
pub struct OrderedBvh<P> {
    /// The tree, its order turned to index `prims`.
    bvh: Bvh,
    /// Whether the order is the identity (the copy of a set of one kind).
    identity: bool,
    prims: LeafOrdered<P>,
}

impl<P: Permute> OrderedBvh<P> {
    /// Copy the primitives of `prims` into the leaf order of `bvh` (built over `prims`).
    pub fn new(bvh: Bvh, prims: &P) -> Self {
        let (copy, position) = prims.permuted(&bvh.order);
        Self::from_copy(bvh, copy, position)
    }

    /// A tree and a copy of its primitives made by [`Permute::permuted`] of its order:
    /// `position[slot]` is where the primitive of order slot `slot` went in `copy`.
    pub fn from_copy(mut bvh: Bvh, copy: P, position: Vec<u32>) -> Self {
        let ids = {
            let mut ids = vec![0u32; position.len()];
            for (&original, &at) in bvh.order.iter().zip(&position) {
                ids[at as usize] = original;
            }
            ids
        };
        bvh.order = position;
        Self {
            identity: bvh.order.iter().enumerate().all(|(i, &p)| p == i as u32),
            bvh,
            prims: LeafOrdered::from_parts(copy, ids),
        }
    }

    /// The tree (its order indexes the copy, not the caller's primitives).
    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    /// The copy of the primitives.
    pub fn primitives(&self) -> &LeafOrdered<P> {
        &self.prims
    }

    /// Bytes of the tree and the copy.
    pub fn bytes(&self) -> usize {
        self.bvh.bytes() + self.prims.bytes()
    }
}

impl<P: Primitives> OrderedBvh<P> {
    /// Either query, on the flat tree (without reading its order where that is the identity).
    #[inline(always)]
    fn query<const ANY: bool>(
        &self,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        let b = &self.bvh;
        if self.identity {
            dispatch::<_, _, ANY>(&Flat::<true>::of(b), &self.prims, ray, hit, stats)
        } else {
            dispatch::<_, _, ANY>(&Flat::<false>::of(b), &self.prims, ray, hit, stats)
        }
    }
}

impl<P: Primitives + Send + Sync, Q: Primitives + ?Sized> Query<Q> for OrderedBvh<P> {
    fn closest_hit_from(
        &self,
        _prims: &Q,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        self.query::<false>(ray, hit, stats)
    }

    fn any_hit_from(
        &self,
        _prims: &Q,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        self.query::<true>(ray, hit, stats)
    }
}
