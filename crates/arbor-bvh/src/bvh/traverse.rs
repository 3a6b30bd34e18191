//! The traversal of binary trees that closest-hit and any-hit queries share, written once
//! for every binary layout ([`Bvh`]'s flat array with sibling pairs, read through [`Flat`],
//! and the arena that [`crate::DynamicBvh`] edits in place) through the small [`BinaryTree`]
//! view.
//!
//! The traversal keeps a fixed-size stack of `(node, entry distance)`, visits the nearer child
//! first, and skips a popped node whose entry distance is beyond the closest hit found since it
//! was pushed. An any-hit query returns at the first primitive hit within the segment.

use super::MAX_DEPTH;
use crate::query::stack::Stack;
use crate::{Aabb, Bvh, Hit, Node, PreparedRay, Primitives, Query, TraversalStats};

/// How far past the closest hit a box may start and still be visited, relative to the hit's
/// distance: the box's slab distances and the primitive's `t` are computed differently and
/// can differ by a few ulps, and a box culled by rounding could hide a hit at the same or a
/// hair shorter distance. Without this slack the tree and brute force can disagree in the
/// last bit or on a tie (seen on sibenik and conference). 2^-16 costs no measurable speed.
pub(crate) const CULL_SLACK: f32 = 1.0 / 65536.0;

/// The farthest entry distance at which a box can still hold a hit that beats `t`.
#[inline(always)]
pub(crate) fn cull_limit(t: f32) -> f32 {
    t + t.abs() * CULL_SLACK
}

/// What traversal needs of a binary tree whose leaves cover ranges of a primitive order.
pub(crate) trait BinaryTree {
    /// The root, or `None` for an empty tree.
    fn root(&self) -> Option<u32>;
    fn bounds(&self, node: u32) -> Aabb;
    /// What a node holds: its two children, or a leaf's primitives.
    fn visit(&self, node: u32) -> Visit<'_>;
    /// The stack of nodes still to visit: fixed for trees whose depth is bounded, growable
    /// for trees that edits can make deep.
    type Stack: TraversalStack;
}

/// What a node holds, read with one look-up.
pub(crate) enum Visit<'a> {
    Inner(u32, u32),
    Leaf(Leaf<'a>),
}

/// A leaf's primitives.
pub(crate) enum Leaf<'a> {
    /// Listed by the tree's order.
    Listed(&'a [u32]),
    /// `first .. first + count`, where the order is the identity (a leaf-ordered copy of a
    /// set of one kind): no list to read.
    Slots(u32, u32),
}

impl Leaf<'_> {
    /// Call `f` on each primitive in turn until it returns `true`; whether it did. The point
    /// queries walk leaves through this; the ray traversal has the loops written out.
    #[inline(always)]
    pub(crate) fn any(self, mut f: impl FnMut(u32) -> bool) -> bool {
        match self {
            Leaf::Listed(slots) => slots.iter().any(|&p| f(p)),
            Leaf::Slots(first, count) => (first..first + count).any(f),
        }
    }
}

/// A stack of `(node, entry distance)`.
pub(crate) trait TraversalStack: Default {
    fn push(&mut self, entry: (u32, f32));
    fn pop(&mut self) -> Option<(u32, f32)>;
}

/// A stack of [`MAX_DEPTH`] entries, enough for any tree that passes [`Bvh::validate`].
pub(crate) type FixedStack = Stack<(u32, f32), MAX_DEPTH>;

impl TraversalStack for FixedStack {
    #[inline(always)]
    fn push(&mut self, entry: (u32, f32)) {
        Stack::push(self, entry);
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<(u32, f32)> {
        Stack::pop(self)
    }
}

impl TraversalStack for Vec<(u32, f32)> {
    #[inline(always)]
    fn push(&mut self, entry: (u32, f32)) {
        Vec::push(self, entry);
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<(u32, f32)> {
        Vec::pop(self)
    }
}

/// A flat tree ([`Bvh`]'s nodes and order) as traversal reads it. Where the order is the
/// identity (`IDENTITY`: a leaf-ordered copy of a set of one kind), leaves test their slots
/// directly and the order is not read, which saves a load and a cache line a leaf.
pub(crate) struct Flat<'a, const IDENTITY: bool> {
    nodes: &'a [Node],
    order: &'a [u32],
}

impl<'a, const IDENTITY: bool> Flat<'a, IDENTITY> {
    #[inline(always)]
    pub(crate) fn of(bvh: &'a Bvh) -> Self {
        Self {
            nodes: &bvh.nodes,
            order: &bvh.order,
        }
    }
}

impl<const IDENTITY: bool> BinaryTree for Flat<'_, IDENTITY> {
    type Stack = FixedStack;

    #[inline(always)]
    fn root(&self) -> Option<u32> {
        (!self.nodes.is_empty()).then_some(0)
    }

    #[inline(always)]
    fn bounds(&self, node: u32) -> Aabb {
        self.nodes[node as usize].bounds()
    }

    #[inline(always)]
    fn visit(&self, node: u32) -> Visit<'_> {
        let n = &self.nodes[node as usize];
        if !n.is_leaf() {
            Visit::Inner(n.first, n.first + 1)
        } else if IDENTITY {
            Visit::Leaf(Leaf::Slots(n.first, n.count))
        } else {
            Visit::Leaf(Leaf::Listed(
                &self.order[n.first as usize..(n.first + n.count) as usize],
            ))
        }
    }
}

impl<P: Primitives + ?Sized> Query<P> for Bvh {
    fn closest_hit_from(
        &self,
        prims: &P,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        dispatch::<_, P, false>(&Flat::<false>::of(self), prims, ray, hit, stats)
    }

    fn any_hit_from(
        &self,
        prims: &P,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        dispatch::<_, P, true>(&Flat::<false>::of(self), prims, ray, hit, stats)
    }
}

/// Pick the counted or the uncounted traversal once per query.
#[inline(always)]
pub(crate) fn dispatch<T: BinaryTree, P: Primitives + ?Sized, const ANY: bool>(
    tree: &T,
    prims: &P,
    ray: &PreparedRay,
    hit: &mut Hit,
    stats: Option<&mut TraversalStats>,
) -> bool {
    match stats {
        Some(s) => traverse::<T, P, ANY, true>(tree, prims, ray, hit, s),
        None => traverse::<T, P, ANY, false>(tree, prims, ray, hit, &mut TraversalStats::default()),
    }
}

/// The traversal both queries share. Returns whether `hit` was updated.
#[inline(always)]
fn traverse<T: BinaryTree, P: Primitives + ?Sized, const ANY: bool, const STATS: bool>(
    tree: &T,
    prims: &P,
    r: &PreparedRay,
    hit: &mut Hit,
    stats: &mut TraversalStats,
) -> bool {
    let Some(root) = tree.root() else {
        return false;
    };
    if STATS {
        stats.box_tests += 1;
    }
    if tree.bounds(root).intersect(r, cull_limit(hit.t)).is_none() {
        return false;
    }
    let mut stack = T::Stack::default();
    let mut current = root;
    let mut found = false;
    loop {
        match tree.visit(current) {
            // The two kinds of leaf as two plain loops, not through `Leaf::any`: under
            // callgrind the closure cost the bunny's rays 4 to 8 % more instructions.
            Visit::Leaf(Leaf::Listed(slots)) => {
                for &p in slots {
                    if STATS {
                        stats.prim_tests += 1;
                    }
                    if prims.test::<ANY>(p, r, hit) {
                        found = true;
                        if ANY {
                            return true;
                        }
                    }
                }
            }
            Visit::Leaf(Leaf::Slots(first, count)) => {
                for p in first..first + count {
                    if STATS {
                        stats.prim_tests += 1;
                    }
                    if prims.test::<ANY>(p, r, hit) {
                        found = true;
                        if ANY {
                            return true;
                        }
                    }
                }
            }
            Visit::Inner(a, b) => {
                if STATS {
                    stats.box_tests += 2;
                }
                let limit = cull_limit(hit.t);
                let ta = tree.bounds(a).intersect(r, limit);
                let tb = tree.bounds(b).intersect(r, limit);
                match (ta, tb) {
                    (Some(ta), Some(tb)) => {
                        let (near, far, tfar) = if ta <= tb { (a, b, tb) } else { (b, a, ta) };
                        stack.push((far, tfar));
                        current = near;
                        continue;
                    }
                    (Some(_), None) => {
                        current = a;
                        continue;
                    }
                    (None, Some(_)) => {
                        current = b;
                        continue;
                    }
                    (None, None) => {}
                }
            }
        }
        // Pop the next node still in front of the closest hit (with the slack above: a
        // box at the hit distance may hold a lower-indexed primitive, which wins the tie).
        loop {
            let Some((n, t)) = stack.pop() else {
                return found;
            };
            if t <= cull_limit(hit.t) {
                current = n;
                break;
            }
        }
    }
}
