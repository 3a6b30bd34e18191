//! A binary tree of separately allocated nodes with parent links: what the bottom-up and
//! insertion builders and the optimiser work on, before it is laid out as a [`Bvh`].
//!
//! Leaves cover a range `order[first .. first + count]` of primitive indices, so a tree from
//! a top-down builder (leaves of several primitives) converts to an arena and back unchanged.

use crate::bvh::{Node, Nodes};
use crate::{Aabb, Bvh, SahCosts};

/// "No node": the root's parent, a leaf's children.
pub(crate) const NONE: u32 = u32::MAX;

/// Below this depth a laid-out subtree is balanced over its leaves, so no tree exceeds
/// `BALANCE_DEPTH + 32 <= MAX_DEPTH` levels.
const BALANCE_DEPTH: usize = 64;

#[derive(Clone, Copy, Debug)]
pub(crate) struct ArenaNode {
    pub bounds: Aabb,
    pub parent: u32,
    /// Children of an inner node; `NONE` for a leaf.
    pub left: u32,
    pub right: u32,
    /// A leaf's range in `order`.
    pub first: u32,
    pub count: u32,
}

impl ArenaNode {
    pub fn leaf(bounds: Aabb, first: u32, count: u32) -> Self {
        Self {
            bounds,
            parent: NONE,
            left: NONE,
            right: NONE,
            first,
            count,
        }
    }

    pub fn inner(bounds: Aabb, left: u32, right: u32) -> Self {
        Self {
            bounds,
            parent: NONE,
            left,
            right,
            first: 0,
            count: 0,
        }
    }

    #[inline]
    pub fn is_leaf(&self) -> bool {
        self.left == NONE
    }
}

#[derive(Clone, Debug, Default)]
pub(crate) struct Arena {
    pub nodes: Vec<ArenaNode>,
    pub order: Vec<u32>,
    pub root: u32,
}

impl Arena {
    /// Make `left` and `right` children of `parent` (links both ways).
    pub fn link(&mut self, parent: u32, left: u32, right: u32) {
        let p = &mut self.nodes[parent as usize];
        p.left = left;
        p.right = right;
        self.nodes[left as usize].parent = parent;
        self.nodes[right as usize].parent = parent;
    }

    /// The arena form of a laid-out tree.
    pub fn from_bvh(bvh: &Bvh) -> Arena {
        let mut nodes: Vec<ArenaNode> = bvh
            .nodes
            .iter()
            .map(|n| {
                if n.is_leaf() {
                    ArenaNode::leaf(n.bounds(), n.first, n.count)
                } else {
                    ArenaNode::inner(n.bounds(), n.first, n.first + 1)
                }
            })
            .collect();
        for i in 0..nodes.len() {
            if !nodes[i].is_leaf() {
                let (l, r) = (nodes[i].left as usize, nodes[i].right as usize);
                nodes[l].parent = i as u32;
                nodes[r].parent = i as u32;
            }
        }
        Arena {
            nodes,
            order: bvh.order.clone(),
            root: if bvh.nodes.is_empty() { NONE } else { 0 },
        }
    }

    /// Lay the tree out as a [`Bvh`]: depth first, sibling pairs adjacent, children after
    /// their parent. With `collapse`, a subtree of at most `max_leaf` primitives becomes one
    /// leaf where the SAH says a leaf is cheaper than the subtree (bottom-up builders make
    /// one-primitive leaves; this gives them the leaf sizes a top-down SAH build would).
    pub fn to_bvh(&self, collapse: Option<(SahCosts, usize)>) -> Bvh {
        if self.root == NONE {
            return Bvh::default();
        }
        let n = self.nodes.len();
        // Per node: primitives below, and whether it becomes a leaf.
        let mut count = vec![0u32; n];
        let mut as_leaf = vec![false; n];
        if let Some((c, max_leaf)) = collapse {
            let mut cost = vec![0f32; n];
            for i in self.post_order() {
                let a = &self.nodes[i as usize];
                let area = a.bounds.area();
                if a.is_leaf() {
                    count[i as usize] = a.count;
                    cost[i as usize] = c.intersection * a.count as f32 * area;
                    as_leaf[i as usize] = true;
                } else {
                    let (l, r) = (a.left as usize, a.right as usize);
                    let k = count[l] + count[r];
                    count[i as usize] = k;
                    let split = c.traversal * area + cost[l] + cost[r];
                    let leaf = c.intersection * k as f32 * area;
                    if k as usize <= max_leaf && leaf <= split {
                        as_leaf[i as usize] = true;
                        cost[i as usize] = leaf;
                    } else {
                        cost[i as usize] = split;
                    }
                }
            }
        } else {
            for (l, node) in as_leaf.iter_mut().zip(&self.nodes) {
                *l = node.is_leaf();
            }
        }
        let mut out = Bvh {
            nodes: Nodes::with_capacity(n),
            order: Vec::with_capacity(self.order.len()),
        };
        out.nodes.push(Node::leaf(Aabb::EMPTY, 0, 1));
        let mut scratch = Vec::new();
        let mut stack = vec![(self.root, 0usize, 1usize)];
        while let Some((a, at, depth)) = stack.pop() {
            let node = &self.nodes[a as usize];
            if as_leaf[a as usize] {
                self.emit_leaf(a, at, &mut out, &mut scratch);
            } else if depth >= BALANCE_DEPTH {
                // Too deep for traversal's stack (a long run of equal Morton codes, a chain of
                // merges): lay the rest of this subtree out balanced over its leaves.
                let mut leaves = Vec::new();
                self.leaves_under(a, &as_leaf, &mut leaves);
                self.emit_balanced(&leaves, at, &mut out, &mut scratch);
            } else {
                let first = out.nodes.len();
                out.nodes[at] = Node::inner(node.bounds, first as u32);
                out.nodes.push(out.nodes[at]);
                out.nodes.push(out.nodes[at]);
                // Right first on the stack, so the left subtree is laid out (and its
                // primitives ordered) first.
                stack.push((node.right, first + 1, depth + 1));
                stack.push((node.left, first, depth + 1));
            }
        }
        out
    }

    /// Write the subtree under `a` as one leaf at `out.nodes[at]`.
    fn emit_leaf(&self, a: u32, at: usize, out: &mut Bvh, scratch: &mut Vec<u32>) {
        let first = out.order.len() as u32;
        self.gather(a, &mut out.order, scratch);
        out.nodes[at] = Node::leaf(
            self.nodes[a as usize].bounds,
            first,
            out.order.len() as u32 - first,
        );
    }

    /// The nodes that become leaves under `a`, left to right.
    fn leaves_under(&self, a: u32, as_leaf: &[bool], out: &mut Vec<u32>) {
        let mut stack = vec![a];
        while let Some(i) = stack.pop() {
            if as_leaf[i as usize] {
                out.push(i);
            } else {
                stack.push(self.nodes[i as usize].right);
                stack.push(self.nodes[i as usize].left);
            }
        }
    }

    /// A balanced tree over `leaves` (split in halves), written at `out.nodes[at]`; returns
    /// its box.
    fn emit_balanced(
        &self,
        leaves: &[u32],
        at: usize,
        out: &mut Bvh,
        scratch: &mut Vec<u32>,
    ) -> Aabb {
        if let [one] = leaves {
            self.emit_leaf(*one, at, out, scratch);
            return self.nodes[*one as usize].bounds;
        }
        let first = out.nodes.len();
        out.nodes.push(Node::leaf(Aabb::EMPTY, 0, 1));
        out.nodes.push(Node::leaf(Aabb::EMPTY, 0, 1));
        let (l, r) = leaves.split_at(leaves.len() / 2);
        let b = self
            .emit_balanced(l, first, out, scratch)
            .union(self.emit_balanced(r, first + 1, out, scratch));
        out.nodes[at] = Node::inner(b, first as u32);
        b
    }

    /// Append the primitives under `a` to `out`, left to right.
    fn gather(&self, a: u32, out: &mut Vec<u32>, stack: &mut Vec<u32>) {
        stack.clear();
        stack.push(a);
        while let Some(i) = stack.pop() {
            let n = &self.nodes[i as usize];
            if n.is_leaf() {
                out.extend_from_slice(&self.order[n.first as usize..(n.first + n.count) as usize]);
            } else {
                stack.push(n.right);
                stack.push(n.left);
            }
        }
    }

    /// Nodes reachable from the root, children before parents.
    pub fn post_order(&self) -> Vec<u32> {
        let mut out = Vec::with_capacity(self.nodes.len());
        if self.root == NONE {
            return out;
        }
        let mut stack = vec![self.root];
        while let Some(i) = stack.pop() {
            out.push(i);
            let n = &self.nodes[i as usize];
            if !n.is_leaf() {
                stack.push(n.left);
                stack.push(n.right);
            }
        }
        out.reverse();
        out
    }

    /// Recompute every inner box from its children.
    pub fn refit_all(&mut self) {
        for i in self.post_order() {
            let n = self.nodes[i as usize];
            if !n.is_leaf() {
                self.nodes[i as usize].bounds = self.nodes[n.left as usize]
                    .bounds
                    .union(self.nodes[n.right as usize].bounds);
            }
        }
    }

    /// Recompute the boxes from `i` up to the root.
    pub fn refit_up(&mut self, mut i: u32) {
        while i != NONE {
            let n = self.nodes[i as usize];
            if !n.is_leaf() {
                self.nodes[i as usize].bounds = self.nodes[n.left as usize]
                    .bounds
                    .union(self.nodes[n.right as usize].bounds);
            }
            i = n.parent;
        }
    }
}
