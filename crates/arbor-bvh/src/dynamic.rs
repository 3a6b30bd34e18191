//! [`DynamicBvh`]: a tree that primitives can be added to and removed from one at a time, so
//! geometry can change at run time without a rebuild, queried in place.

use crate::builders::arena::{Arena, ArenaNode, NONE};
use crate::bvh::traverse::{dispatch, BinaryTree, Leaf, Visit};
use crate::{Aabb, BuildError, Bvh, Hit, PreparedRay, Primitives, Query, SahCosts, TraversalStats};

/// A tree that primitives can be added to and removed from one at a time.
///
/// Each primitive is a leaf of its own. The tree answers queries in place ([`Query`], the
/// same traversal as [`Bvh`]'s, with a stack that grows since insertion order can make the
/// tree deep); [`DynamicBvh::to_bvh`] lays it out as a flat tree that traces faster, merging
/// small subtrees into leaves where the SAH says so, in time linear in its size.
#[derive(Clone, Debug)]
pub struct DynamicBvh {
    arena: Arena,
    free: Vec<u32>,
    /// The leaf of each primitive, `NONE` when absent.
    leaf_of: Vec<u32>,
    len: usize,
}

impl Default for DynamicBvh {
    fn default() -> Self {
        Self::new()
    }
}

impl DynamicBvh {
    pub fn new() -> Self {
        Self {
            arena: Arena {
                root: NONE,
                ..Default::default()
            },
            free: Vec::new(),
            leaf_of: Vec::new(),
            len: 0,
        }
    }

    /// Number of primitives in the tree.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn contains(&self, prim: u32) -> bool {
        self.leaf_of.get(prim as usize).is_some_and(|&l| l != NONE)
    }

    fn alloc(&mut self, node: ArenaNode) -> u32 {
        match self.free.pop() {
            Some(i) => {
                self.arena.nodes[i as usize] = node;
                i
            }
            None => {
                self.arena.nodes.push(node);
                self.arena.nodes.len() as u32 - 1
            }
        }
    }

    /// Add primitive `prim` with box `bounds` (moving it there if it is already in).
    pub fn insert(&mut self, prim: u32, bounds: Aabb) -> Result<(), BuildError> {
        if !bounds.is_finite() {
            return Err(BuildError::NonFiniteBox {
                index: prim as usize,
                bounds,
            });
        }
        if bounds.is_empty() {
            return Err(BuildError::EmptyBox {
                index: prim as usize,
                bounds,
            });
        }
        self.remove(prim);
        let p = prim as usize;
        if self.arena.order.len() <= p {
            let old = self.arena.order.len() as u32;
            self.arena.order.extend(old..=prim);
            self.leaf_of.resize(p + 1, NONE);
        }
        let leaf = self.alloc(ArenaNode::leaf(bounds, prim, 1));
        let parent = if self.arena.root == NONE {
            NONE
        } else {
            self.alloc(ArenaNode::leaf(Aabb::EMPTY, 0, 0))
        };
        self.arena.insert_subtree(leaf, parent);
        self.leaf_of[p] = leaf;
        self.len += 1;
        Ok(())
    }

    /// Take primitive `prim` out; returns whether it was in.
    pub fn remove(&mut self, prim: u32) -> bool {
        let Some(&leaf) = self.leaf_of.get(prim as usize) else {
            return false;
        };
        if leaf == NONE {
            return false;
        }
        let parent = self.arena.detach(leaf);
        self.free.push(leaf);
        if parent != NONE {
            self.free.push(parent);
        }
        self.leaf_of[prim as usize] = NONE;
        self.len -= 1;
        true
    }

    /// Recompute every box after primitives moved: `boxes[i]` is primitive `i`'s new box.
    pub fn refit(&mut self, boxes: &[Aabb]) {
        for (p, &leaf) in self.leaf_of.iter().enumerate() {
            if leaf != NONE {
                self.arena.nodes[leaf as usize].bounds = boxes[p];
            }
        }
        self.arena.refit_all();
    }

    /// Check the tree's links: every present primitive's leaf holds it, parent and child
    /// links agree, every box encloses its children, and every node is reached once.
    pub fn validate(&self) -> Result<(), String> {
        let a = &self.arena;
        let mut reached = 0usize;
        if a.root != NONE {
            if a.nodes[a.root as usize].parent != NONE {
                return Err("the root has a parent".into());
            }
            let mut stack = vec![a.root];
            while let Some(i) = stack.pop() {
                reached += 1;
                let n = &a.nodes[i as usize];
                if n.is_leaf() {
                    let p = a.order[n.first as usize];
                    if n.count != 1 || self.leaf_of.get(p as usize) != Some(&i) {
                        return Err(format!(
                            "leaf {i} and primitive {p} do not refer to each other"
                        ));
                    }
                } else {
                    for c in [n.left, n.right] {
                        let cn = &a.nodes[c as usize];
                        if cn.parent != i {
                            return Err(format!("node {c} does not name {i} as its parent"));
                        }
                        if !n.bounds.contains(&cn.bounds) {
                            return Err(format!("node {i} does not enclose its child {c}"));
                        }
                        stack.push(c);
                    }
                }
            }
        }
        let leaves = self.leaf_of.iter().filter(|&&l| l != NONE).count();
        let expected = if leaves == 0 { 0 } else { 2 * leaves - 1 };
        if leaves != self.len || reached != expected {
            return Err(format!(
                "{reached} nodes reached for {leaves} leaves ({} primitives counted)",
                self.len
            ));
        }
        Ok(())
    }

    /// The SAH cost of the tree as it stands (one primitive per leaf).
    pub fn sah_cost(&self, costs: SahCosts) -> f64 {
        self.arena.sah_cost(costs)
    }

    /// The tree laid out for queries, with leaves of up to `max_leaf` primitives where the
    /// SAH prefers them.
    pub fn to_bvh(&self, costs: SahCosts, max_leaf: usize) -> Bvh {
        self.arena.to_bvh(Some((costs, max_leaf.max(1))))
    }
}

impl BinaryTree for Arena {
    type Stack = Vec<(u32, f32)>;

    #[inline(always)]
    fn root(&self) -> Option<u32> {
        (self.root != NONE).then_some(self.root)
    }

    #[inline(always)]
    fn bounds(&self, node: u32) -> Aabb {
        self.nodes[node as usize].bounds
    }

    #[inline(always)]
    fn visit(&self, node: u32) -> Visit<'_> {
        let n = &self.nodes[node as usize];
        if n.is_leaf() {
            Visit::Leaf(Leaf::Listed(
                &self.order[n.first as usize..(n.first + n.count) as usize],
            ))
        } else {
            Visit::Inner(n.left, n.right)
        }
    }
}

impl<P: Primitives + ?Sized> Query<P> for DynamicBvh {
    fn closest_hit_from(
        &self,
        prims: &P,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        dispatch::<_, P, false>(&self.arena, prims, ray, hit, stats)
    }

    fn any_hit_from(
        &self,
        prims: &P,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        dispatch::<_, P, true>(&self.arena, prims, ray, hit, stats)
    }
}
