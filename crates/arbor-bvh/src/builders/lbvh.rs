//! LBVH (Lauterbach et al. 2009): primitives sorted along the Morton curve, and the binary
//! radix tree over the sorted codes built as in Karras 2012, "Maximizing Parallelism in the
//! Construction of BVHs, Octrees, and k-d Trees": every inner node finds its own range and
//! split from the codes alone, independently of the others, so all are built in parallel.
//! Equal codes are told apart by their position (Karras' fallback: the index bits extend the
//! key), which splits a run of equal codes in the middle without any SAH.
//! Leaves are then collapsed by the SAH.

use rayon::prelude::*;

use super::arena::{Arena, ArenaNode, NONE};
use super::morton::sorted_codes;
use crate::{Aabb, BuildInput, BuildOptions, Bvh};

/// The length of the common prefix of keys `i` and `j`, or -1 when `j` is out of range.
fn delta(codes: &[u64], i: i64, j: i64) -> i32 {
    if j < 0 || j >= codes.len() as i64 {
        return -1;
    }
    let (a, b) = (codes[i as usize], codes[j as usize]);
    if a == b {
        64 + (i as u64 ^ j as u64).leading_zeros() as i32
    } else {
        (a ^ b).leading_zeros() as i32
    }
}

/// The children of inner node `i` of the radix tree over `n = codes.len()` keys: inner
/// nodes are `0..n-1`, leaves are encoded as `n - 1 + k` for key `k`.
fn children(codes: &[u64], i: i64) -> (u32, u32) {
    let n = codes.len() as i64;
    let d: i64 = if delta(codes, i, i + 1) - delta(codes, i, i - 1) >= 0 {
        1
    } else {
        -1
    };
    let dmin = delta(codes, i, i - d);
    let mut lmax = 2i64;
    while delta(codes, i, i + lmax * d) > dmin {
        lmax *= 2;
    }
    let mut l = 0i64;
    let mut t = lmax / 2;
    while t >= 1 {
        if delta(codes, i, i + (l + t) * d) > dmin {
            l += t;
        }
        t /= 2;
    }
    let j = i + l * d;
    let dnode = delta(codes, i, j);
    let mut s = 0i64;
    let mut t = l;
    loop {
        t = (t + 1) / 2;
        if delta(codes, i, i + (s + t) * d) > dnode {
            s += t;
        }
        if t <= 1 {
            break;
        }
    }
    let gamma = i + s * d + d.min(0);
    let leaf = |k: i64| (n - 1 + k) as u32;
    let left = if i.min(j) == gamma {
        leaf(gamma)
    } else {
        gamma as u32
    };
    let right = if i.max(j) == gamma + 1 {
        leaf(gamma + 1)
    } else {
        (gamma + 1) as u32
    };
    (left, right)
}

/// The radix tree as an arena: inner nodes `0..n-1` (root 0), then one leaf per primitive
/// in Morton order.
pub(crate) fn radix_tree(input: &BuildInput) -> Arena {
    let n = input.len();
    if n == 0 {
        return Arena {
            root: NONE,
            ..Default::default()
        };
    }
    let (order, codes) = sorted_codes(input);
    let mut nodes: Vec<ArenaNode> = Vec::with_capacity(2 * n - 1);
    let kids: Vec<(u32, u32)> = (0..n as i64 - 1)
        .into_par_iter()
        .map(|i| children(&codes, i))
        .collect();
    nodes.extend(
        kids.iter()
            .map(|&(l, r)| ArenaNode::inner(Aabb::EMPTY, l, r)),
    );
    nodes.extend(
        order
            .iter()
            .enumerate()
            .map(|(k, &p)| ArenaNode::leaf(input.boxes[p as usize], k as u32, 1)),
    );
    let mut arena = Arena {
        nodes,
        order,
        root: 0,
    };
    for (i, &(l, r)) in kids.iter().enumerate() {
        arena.link(i as u32, l, r);
    }
    if n == 1 {
        arena.root = 0; // the only node is the leaf at index n - 1 = 0
    }
    arena.refit_all();
    arena
}

pub(crate) fn build(input: &BuildInput, o: &BuildOptions) -> Bvh {
    radix_tree(input).to_bvh(Some((o.costs, o.max_leaf_size)))
}
