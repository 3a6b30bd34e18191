//! Arena surgery shared by the insertion builder, [`crate::DynamicBvh`] and the optimiser:
//! find the place where a subtree adds the least surface area (a branch-and-bound search,
//! Bittner, Hapala and Havran 2015, "Incremental BVH construction for ray tracing"), put it
//! there, and take a subtree out again.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::arena::{Arena, ArenaNode, NONE};
use crate::{Aabb, SahCosts};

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
