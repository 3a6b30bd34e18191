//! The node array of a [`crate::Bvh`], stored so that every pair of siblings shares one
//! 64-byte cache line.
//!
//! Builders number nodes from the root at 0, with each inner node's children side by side at
//! `first` and `first + 1`, `first` odd. A plain `Vec<Node>` leaves the pairs wherever the
//! allocator puts the array: a large allocation starts 16 bytes past a page boundary, which
//! puts *every* pair across two cache lines, so each visit of an inner node reads two lines.
//! Here node `i` is slot `i + 1` of an array of 64-byte lines: the root has the first line's
//! second half and each sibling pair a line of its own. Under callgrind (a 2 MB last-level
//! cache model) this cut the binary tree's data-cache misses on the bunny's incoherent rays by
//! about a quarter, with the same instructions.

use std::ops::{Deref, DerefMut};

use super::Node;

/// Two nodes on one cache line.
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Zeroable)]
struct Line([Node; 2]);

const _: () = assert!(std::mem::size_of::<Line>() == 64);
const _: () = assert!(std::mem::align_of::<Line>() == 64);

/// A growable array of nodes, read and written as a slice (`Deref<Target = [Node]>`), whose
/// odd-even pairs `(1, 2), (3, 4), ...` each lie on one cache line.
#[derive(Clone, Default)]
pub struct Nodes {
    lines: Vec<Line>,
    len: usize,
}

/// What the unused half of a line holds (never read as part of the tree).
const FILLER: Node = Node {
    min: [0.0; 3],
    first: 0,
    max: [0.0; 3],
    count: 0,
};

impl Nodes {
    pub fn new() -> Self {
        Self::default()
    }

    /// Room for `n` nodes without reallocating.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            lines: Vec::with_capacity(n / 2 + 1),
            len: 0,
        }
    }

    /// `n` nodes, each `node`, to be overwritten in place (in parallel, through the slice).
    pub fn filled(n: usize, node: Node) -> Self {
        Self {
            lines: vec![Line([node; 2]); n / 2 + 1],
            len: n,
        }
    }

    /// `n` nodes of zeros (as [`FILLER`]), to be overwritten in place: a large zeroed
    /// allocation is fresh pages, which the writes touch first, where [`Nodes::filled`]
    /// writes every line once more before them, on one thread.
    pub fn zeroed(n: usize) -> Self {
        Self {
            lines: bytemuck::zeroed_vec(n / 2 + 1),
            len: n,
        }
    }

    pub fn push(&mut self, node: Node) {
        let slot = self.len + 1;
        if slot / 2 == self.lines.len() {
            self.lines.push(Line([FILLER; 2]));
        }
        self.lines[slot / 2].0[slot % 2] = node;
        self.len += 1;
    }

    pub fn as_slice(&self) -> &[Node] {
        if self.len == 0 {
            return &[];
        }
        // SAFETY: `Line` is `repr(C)` over `[Node; 2]` with no padding (asserted above), so
        // the lines are `2 * lines.len()` nodes in a row, and slots `1..=len` are written.
        unsafe { std::slice::from_raw_parts((self.lines.as_ptr() as *const Node).add(1), self.len) }
    }

    pub fn as_mut_slice(&mut self) -> &mut [Node] {
        if self.len == 0 {
            return &mut [];
        }
        // SAFETY: as in `as_slice`, and `&mut self` makes the borrow unique.
        unsafe {
            std::slice::from_raw_parts_mut((self.lines.as_mut_ptr() as *mut Node).add(1), self.len)
        }
    }

    /// Bytes the array takes (whole lines, the filler included).
    pub fn bytes(&self) -> usize {
        std::mem::size_of_val(&self.lines[..])
    }
}

impl Deref for Nodes {
    type Target = [Node];

    #[inline(always)]
    fn deref(&self) -> &[Node] {
        self.as_slice()
    }
}

impl DerefMut for Nodes {
    #[inline(always)]
    fn deref_mut(&mut self) -> &mut [Node] {
        self.as_mut_slice()
    }
}

impl From<Vec<Node>> for Nodes {
    fn from(v: Vec<Node>) -> Self {
        v.into_iter().collect()
    }
}

impl FromIterator<Node> for Nodes {
    fn from_iter<I: IntoIterator<Item = Node>>(iter: I) -> Self {
        let iter = iter.into_iter();
        let mut out = Self::with_capacity(iter.size_hint().0);
        for n in iter {
            out.push(n);
        }
        out
    }
}

impl<'a> IntoIterator for &'a Nodes {
    type Item = &'a Node;
    type IntoIter = std::slice::Iter<'a, Node>;

    fn into_iter(self) -> Self::IntoIter {
        self.as_slice().iter()
    }
}

impl PartialEq for Nodes {
    fn eq(&self, other: &Self) -> bool {
        self.as_slice() == other.as_slice()
    }
}

impl PartialEq<Vec<Node>> for Nodes {
    fn eq(&self, other: &Vec<Node>) -> bool {
        self.as_slice() == &other[..]
    }
}

impl std::fmt::Debug for Nodes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.as_slice()).finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Aabb;

    fn node(i: u32) -> Node {
        Node::leaf(
            Aabb::new(
                glam::Vec3::splat(i as f32),
                glam::Vec3::splat(i as f32 + 1.0),
            ),
            i,
            1,
        )
    }

    #[test]
    fn every_sibling_pair_shares_a_cache_line() {
        let nodes: Nodes = (0..101).map(node).collect();
        assert_eq!(nodes.len(), 101);
        for i in 0..101 {
            assert_eq!(nodes[i], node(i as u32));
        }
        for first in (1..100).step_by(2) {
            let a = &nodes[first] as *const Node as usize;
            let b = &nodes[first + 1] as *const Node as usize;
            assert_eq!(a / 64, b / 64, "pair {first}");
            assert_eq!(a % 64, 0);
        }
    }

    #[test]
    fn pushes_reads_and_writes_like_a_vec() {
        let mut nodes = Nodes::new();
        assert!(nodes.is_empty());
        assert_eq!(&nodes[..], &[] as &[Node]);
        let mut v = Vec::new();
        for i in 0..9 {
            nodes.push(node(i));
            v.push(node(i));
            assert_eq!(nodes, v);
        }
        nodes[3].count = 7;
        v[3].count = 7;
        assert_eq!(nodes, v);
        assert_eq!(Nodes::from(v.clone()), nodes);
        assert_eq!(nodes.iter().count(), 9);
    }
}
