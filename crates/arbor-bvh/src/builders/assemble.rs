//! A tree built by parallel tasks, each appending its subtree's nodes to a vector of its own,
//! put together in one parallel pass: no array of `2n - 1` slots written first and
//! compacted after (a pass to count the used slots, one to rank them, one to move them).
//!
//! The order is the builders' depth-first one: below a node come its two children, then the
//! left child's descendants, then the right's, so each sibling pair is adjacent and starts at
//! an odd index ([`crate::bvh::Nodes`]). A task that builds a whole subtree appends in that
//! order (`[children] ++ left's ++ right's`), numbering its inner nodes' children from the
//! start of its own vector; where subtrees are built in parallel, [`Below::Split`] keeps the
//! two children and each one's descendants apart, and [`assemble`] adds to every inner node
//! the index its vector lands at.

use rayon::prelude::*;

use crate::bvh::{Node, Nodes};

/// The descendants of a subtree's root, in the builders' order.
pub(crate) enum Below {
    /// Built by one task: inner nodes' children numbered from the start of this vector.
    Run(Vec<Node>),
    /// The root's two children (each inner child's children numbered from the start of its
    /// own descendants), and the descendants of each.
    Split {
        children: [Node; 2],
        left: Box<Below>,
        right: Box<Below>,
        len: usize,
    },
}

impl Below {
    /// A leaf's: nothing.
    pub const NONE: Below = Below::Run(Vec::new());

    /// The descendants of a root whose children were built apart.
    pub fn split(children: [Node; 2], left: Below, right: Below) -> Self {
        let len = 2 + left.len() + right.len();
        Below::Split {
            children,
            left: Box::new(left),
            right: Box::new(right),
            len,
        }
    }

    pub fn len(&self) -> usize {
        match self {
            Below::Run(nodes) => nodes.len(),
            Below::Split { len, .. } => *len,
        }
    }
}

/// `node` with its children's index moved by `by` (a leaf's `first` is a primitive slot,
/// which stays).
#[inline(always)]
fn moved(mut node: Node, by: usize) -> Node {
    if !node.is_leaf() {
        node.first += by as u32;
    }
    node
}

/// What one task of [`assemble`] writes: two nodes already numbered, or a run to move.
enum Piece<'a> {
    Pair([Node; 2]),
    Run(&'a [Node], usize),
}

impl Piece<'_> {
    fn len(&self) -> usize {
        match self {
            Piece::Pair(_) => 2,
            Piece::Run(nodes, _) => nodes.len(),
        }
    }
}

/// The pieces of `below`, placed from index `at`, in order.
fn pieces<'a>(below: &'a Below, at: usize, out: &mut Vec<Piece<'a>>) {
    match below {
        Below::Run(nodes) => {
            if !nodes.is_empty() {
                out.push(Piece::Run(nodes, at));
            }
        }
        Below::Split {
            children: [l, r],
            left,
            right,
            ..
        } => {
            let (left_at, right_at) = (at + 2, at + 2 + left.len());
            out.push(Piece::Pair([moved(*l, left_at), moved(*r, right_at)]));
            pieces(left, left_at, out);
            pieces(right, right_at, out);
        }
    }
}

/// The node array of a tree whose root is `root` (an inner root's children numbered from the
/// start of `below`) over `below`.
pub(crate) fn assemble(root: Node, below: &Below) -> Nodes {
    let mut list = Vec::new();
    pieces(below, 1, &mut list);
    let mut nodes = Nodes::zeroed(1 + below.len());
    nodes[0] = moved(root, 1);
    let mut rest = &mut nodes[1..];
    let mut jobs = Vec::with_capacity(list.len());
    for piece in list {
        let (mine, tail) = std::mem::take(&mut rest).split_at_mut(piece.len());
        jobs.push((mine, piece));
        rest = tail;
    }
    jobs.into_par_iter().for_each(|(out, piece)| match piece {
        Piece::Pair(pair) => out.copy_from_slice(&pair),
        Piece::Run(nodes, at) => {
            for (o, &n) in out.iter_mut().zip(nodes) {
                *o = moved(n, at);
            }
        }
    });
    nodes
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Aabb, SplitMix64, Vec3};

    /// A node whose box tells it apart (its leaf slot or inner number in the box's min).
    fn leaf(id: u32) -> Node {
        let p = Vec3::splat(id as f32);
        Node::leaf(Aabb::new(p, p + 1.0), id, 1)
    }

    /// A random tree over the leaves `lo..hi`, built as one run into `out` (as a builder's
    /// task does): its root.
    fn run(lo: u32, hi: u32, rng: &mut SplitMix64, out: &mut Vec<Node>) -> Node {
        if hi - lo == 1 {
            return leaf(lo);
        }
        let mid = lo + 1 + (rng.next_u64() % (hi - lo - 1) as u64) as u32;
        let at = out.len();
        out.extend([leaf(u32::MAX); 2]);
        out[at] = run(lo, mid, rng, out);
        out[at + 1] = run(mid, hi, rng, out);
        let p = Vec3::splat(-(lo as f32));
        Node::inner(Aabb::new(p, p + 1.0), at as u32)
    }

    /// The same tree (the same draws) with its subtrees of more than `parallel` leaves split
    /// apart, as the parallel builders split them.
    fn tree(lo: u32, hi: u32, parallel: u32, rng: &mut SplitMix64) -> (Node, Below) {
        if hi - lo <= parallel {
            let mut out = Vec::new();
            let root = run(lo, hi, rng, &mut out);
            return (root, Below::Run(out));
        }
        let mid = lo + 1 + (rng.next_u64() % (hi - lo - 1) as u64) as u32;
        let (l, left) = tree(lo, mid, parallel, rng);
        let (r, right) = tree(mid, hi, parallel, rng);
        let p = Vec3::splat(-(lo as f32));
        (
            Node::inner(Aabb::new(p, p + 1.0), 0),
            Below::split([l, r], left, right),
        )
    }

    #[test]
    fn split_subtrees_assemble_into_the_one_task_order() {
        for seed in 0..50 {
            let n = 1 + (seed * 37 % 300) as u32;
            let (root, below) = tree(0, n, n, &mut SplitMix64::new(seed));
            let whole = assemble(root, &below);
            assert_eq!(whole.len(), 2 * n as usize - 1);
            for parallel in [1, 2, 5, 40] {
                let (root, below) = tree(0, n, parallel, &mut SplitMix64::new(seed));
                let split = assemble(root, &below);
                assert_eq!(
                    &split[..],
                    &whole[..],
                    "seed {seed}, split above {parallel}"
                );
            }
            // Every inner node's children are the next pair at an odd index, after it.
            for (i, node) in whole.iter().enumerate() {
                if !node.is_leaf() {
                    let first = node.first as usize;
                    assert!(first % 2 == 1 && first > i && first + 1 < whole.len());
                }
            }
            let mut leaves: Vec<u32> = whole
                .iter()
                .filter(|n| n.is_leaf())
                .map(|n| n.first)
                .collect();
            leaves.sort_unstable();
            assert_eq!(leaves, (0..n).collect::<Vec<_>>());
        }
    }
}
