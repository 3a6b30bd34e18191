//! Collapsing a binary tree into an N-wide one, so every builder feeds the wide trees.
//!
//! Greedy by surface area (the baseline of Ylitie, Karras and Laine 2017, "Efficient
//! Incoherent Ray Traversal on GPUs Through Compressed Wide BVHs"): a wide node starts with
//! the two children of a binary node, and while it has room, the inner child with the
//! largest surface area is opened, its two children taking its place. Opening the largest
//! child first removes the box a ray most often enters, so it saves the most box tests per
//! level. Leaves stay as the builder made them (their sizes were chosen by its SAH).

use super::node::{WideNode, LEAF};
use crate::{Aabb, Bvh};

/// The slots a binary subtree's primitives occupy, when they are contiguous (top-down
/// builders lay every subtree out so): `(first, count)` per node, `None` otherwise.
fn subtree_ranges(bvh: &Bvh) -> Vec<Option<(u32, u32)>> {
    let mut range = vec![None; bvh.nodes.len()];
    // Children come after their parents, so a reverse sweep sees children first.
    for i in (0..bvh.nodes.len()).rev() {
        let n = &bvh.nodes[i];
        range[i] = if n.is_leaf() {
            Some((n.first, n.count))
        } else {
            let (a, b) = (n.first as usize, n.first as usize + 1);
            match (range[a], range[b]) {
                (Some((fa, ca)), Some((fb, cb))) if fa + ca == fb => Some((fa, ca + cb)),
                (Some((fa, ca)), Some((fb, cb))) if fb + cb == fa => Some((fb, ca + cb)),
                _ => None,
            }
        };
    }
    range
}

/// The nodes of the wide tree; leaves keep the binary tree's primitive slots. A binary
/// subtree of at most `merge` primitives in contiguous slots becomes one leaf: its
/// primitives are then tested together (four to a SIMD block), which costs less than the
/// box tests that would separate them.
pub(crate) fn collapse<const N: usize>(bvh: &Bvh, merge: u32) -> Vec<WideNode<N>> {
    let range = subtree_ranges(bvh);
    let leaf_of = |i: usize| -> Option<(u32, u32)> {
        let n = &bvh.nodes[i];
        if n.is_leaf() {
            return Some((n.first, n.count));
        }
        range[i].filter(|&(_, count)| count <= merge)
    };
    let mut nodes = Vec::new();
    let Some(root) = bvh.nodes.first() else {
        return nodes;
    };
    if let Some((first, count)) = leaf_of(0) {
        // A tree of one leaf: a wide root with that leaf as its only child.
        let mut n = WideNode::empty();
        n.set_bounds(0, root.bounds());
        n.child[0] = LEAF | first;
        n.count[0] = count;
        nodes.push(n);
        return nodes;
    }
    nodes.push(WideNode::empty());
    // (binary inner node, wide node it becomes); children are laid out after parents.
    let mut todo = vec![(0usize, 0usize)];
    while let Some((b, w)) = todo.pop() {
        let mut kids = vec![bvh.nodes[b].first as usize, bvh.nodes[b].first as usize + 1];
        while kids.len() < N {
            let area = |i: usize| bvh.nodes[i].bounds().area();
            let Some(open) = (0..kids.len())
                .filter(|&k| leaf_of(kids[k]).is_none())
                .max_by(|&x, &y| area(kids[x]).total_cmp(&area(kids[y])).then(y.cmp(&x)))
            else {
                break;
            };
            let c = bvh.nodes[kids[open]].first as usize;
            kids[open] = c;
            kids.insert(open + 1, c + 1);
        }
        for (slot, &k) in kids.iter().enumerate() {
            let node = &bvh.nodes[k];
            nodes[w].set_bounds(slot, node.bounds());
            if let Some((first, count)) = leaf_of(k) {
                nodes[w].child[slot] = LEAF | first;
                nodes[w].count[slot] = count;
            } else {
                nodes.push(WideNode::empty());
                let at = nodes.len() - 1;
                nodes[w].child[slot] = at as u32;
                todo.push((k, at));
            }
        }
    }
    nodes
}

/// The SAH cost of a wide tree, as [`Bvh::sah_cost`] defines it for a binary one: per node,
/// `Ct` times the node's area; per leaf, `Ci` times its count and area; over the root's area.
/// A wide node costs one traversal step however many children it has.
pub(crate) fn sah_cost<const N: usize>(nodes: &[WideNode<N>], costs: crate::SahCosts) -> f64 {
    let Some(root) = nodes.first() else {
        return 0.0;
    };
    let root_box = root
        .slots()
        .fold(Aabb::EMPTY, |b, s| b.union(root.bounds(s)));
    let root_area = root_box.area() as f64;
    if root_area <= 0.0 {
        return 0.0;
    }
    let mut sum = 0.0;
    // A node's own box is the union of its children's, which its parent holds.
    sum += costs.traversal as f64 * root_area;
    for n in nodes {
        for s in n.slots() {
            let a = n.bounds(s).area() as f64;
            if n.is_leaf_slot(s) {
                sum += costs.intersection as f64 * n.count[s] as f64 * a;
            } else {
                sum += costs.traversal as f64 * a;
            }
        }
    }
    sum / root_area
}
