//! Insertion (Bittner, Hapala and Havran 2015, "Incremental BVH construction for ray
//! tracing"; Goldsmith and Salmon 1987): one primitive at a time into the place that adds the
//! least surface area, found by a branch-and-bound search. [`DynamicBvh`] also removes
//! primitives, so a tree can change at run time without being rebuilt.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::arena::{Arena, ArenaNode, NONE};
use crate::{Aabb, BuildError, BuildInput, BuildOptions, Bvh, SahCosts};

/// A search candidate: a node and the area its ancestors would grow by, ordered so the
/// heap pops the lowest bound first (ties by node id, so searches are deterministic).
#[derive(PartialEq)]
struct Candidate {
    bound: f32,
    node: u32,
    inherited: f32,
}

impl Eq for Candidate {}

impl Ord for Candidate {
    fn cmp(&self, o: &Self) -> Ordering {
        o.bound.total_cmp(&self.bound).then(o.node.cmp(&self.node))
    }
}

impl PartialOrd for Candidate {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

impl Arena {
    /// The node that, as the sibling of a new subtree with box `b`, adds the least total
    /// surface area to the tree. Branch and bound: a node's cost is the area of its union
    /// with `b` plus what its ancestors grow by; no descendant can cost less than
    /// `A(b) + inherited`, which prunes the search.
    pub(crate) fn best_sibling(&self, b: &Aabb) -> u32 {
        let area_b = b.area();
        let root = &self.nodes[self.root as usize];
        let mut best = (root.bounds.union(*b).area(), self.root);
        let mut heap = BinaryHeap::new();
        heap.push(Candidate {
            bound: area_b,
            node: self.root,
            inherited: 0.0,
        });
        while let Some(c) = heap.pop() {
            if c.bound >= best.0 {
                break;
            }
            let n = &self.nodes[c.node as usize];
            let direct = n.bounds.union(*b).area();
            let cost = direct + c.inherited;
            if cost < best.0 || (cost == best.0 && c.node < best.1) {
                best = (cost, c.node);
            }
            if !n.is_leaf() {
                let inherited = c.inherited + direct - n.bounds.area();
                let bound = area_b + inherited;
                if bound < best.0 {
                    for child in [n.left, n.right] {
                        heap.push(Candidate {
                            bound,
                            node: child,
                            inherited,
                        });
                    }
                }
            }
        }
        best.1
    }

    /// Attach the detached subtree `sub` beside its best sibling, using `parent` (a node not
    /// in the tree) as their new common parent.
    pub(crate) fn insert_subtree(&mut self, sub: u32, parent: u32) {
        if self.root == NONE {
            self.root = sub;
            self.nodes[sub as usize].parent = NONE;
            return;
        }
        let b = self.nodes[sub as usize].bounds;
        let s = self.best_sibling(&b);
        let grand = self.nodes[s as usize].parent;
        self.nodes[parent as usize] =
            ArenaNode::inner(self.nodes[s as usize].bounds.union(b), s, sub);
        self.link(parent, s, sub);
        self.nodes[parent as usize].parent = grand;
        if grand == NONE {
            self.root = parent;
        } else {
            self.replace_child(grand, s, parent);
            self.refit_up(grand);
        }
    }

    /// Take the subtree `node` out of the tree. Its parent is spliced out (the sibling takes
    /// its place) and returned, free for reuse; `NONE` when `node` was the root.
    pub(crate) fn detach(&mut self, node: u32) -> u32 {
        let p = self.nodes[node as usize].parent;
        self.nodes[node as usize].parent = NONE;
        if p == NONE {
            self.root = NONE;
            return NONE;
        }
        let pn = self.nodes[p as usize];
        let sibling = if pn.left == node { pn.right } else { pn.left };
        let grand = pn.parent;
        self.nodes[sibling as usize].parent = grand;
        if grand == NONE {
            self.root = sibling;
        } else {
            self.replace_child(grand, p, sibling);
            self.refit_up(grand);
        }
        p
    }

    fn replace_child(&mut self, parent: u32, old: u32, new: u32) {
        let p = &mut self.nodes[parent as usize];
        if p.left == old {
            p.left = new;
        } else {
            p.right = new;
        }
        self.nodes[new as usize].parent = parent;
    }

    /// The SAH cost of the tree as it would be laid out (leaves as they are).
    pub(crate) fn sah_cost(&self, c: SahCosts) -> f64 {
        self.to_bvh(None).sah_cost(c)
    }
}

/// A tree that primitives can be added to and removed from one at a time.
///
/// Each primitive is a leaf of its own; [`DynamicBvh::to_bvh`] lays the tree out for queries,
/// merging small subtrees into leaves where the SAH says so, in time linear in its size.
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

pub(crate) fn build(input: &BuildInput, o: &BuildOptions) -> Bvh {
    let mut t = DynamicBvh::new();
    for (i, b) in input.boxes.iter().enumerate() {
        t.insert(i as u32, *b)
            .expect("BuildInput boxes are checked");
    }
    t.to_bvh(o.costs, o.max_leaf_size)
}
