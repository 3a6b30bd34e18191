//! Collapsing a binary tree into an N-wide one, so every builder feeds the wide trees.
//!
//! By the SAH, optimally: the dynamic programme of Ylitie, Karras and Laine 2017
//! ("Efficient Incoherent Ray Traversal on GPUs Through Compressed Wide BVHs", section 3.1).
//! For each binary node `n` and `i` from 1 to N, `C(n, i)` is the least cost of covering `n`'s
//! subtree with at most `i` roots (a forest the wide parent holds as `i` children):
//!
//! - `C(n, 1)`: `n` as one child, a leaf (when its primitives are contiguous and few enough:
//!   [`CollapseCosts::merge`]) or a wide node whose N children cover its two halves;
//! - `C(n, i)`, `i > 1`: that, or `i` roots shared between the two halves, `k` and `i - k`.
//!
//! Every term is a cost times a surface area, so the sum over the tree is its expected cost
//! for a ray through the root. The leaves' cost is what the caller's leaves cost to test (a
//! triangle block tests four at once), so the collapse also chooses the leaf sizes. A greedy
//! collapse (open the child of largest area while a node has room, the paper's baseline) is
//! kept for tests: the optimal one must never cost more.

use super::node::{WideNode, LEAF};
use crate::{Aabb, Bvh};

/// What the collapse charges, relative to one wide node's box test.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CollapseCosts {
    /// Testing the children's boxes of one wide node.
    pub node: f64,
    /// Testing a leaf of `count` primitives: `leaf(count)`.
    pub leaf: fn(u32) -> f64,
    /// The largest leaf made by merging a binary subtree (its primitives contiguous); the
    /// builder's own leaves stay whole whatever their size.
    pub merge: u32,
}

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

/// Which binary nodes may be one wide leaf, and its slots: a builder's leaf always, an inner
/// node when its subtree's primitives are contiguous and at most `merge`.
fn leaf_slots(bvh: &Bvh, merge: u32) -> impl Fn(usize) -> Option<(u32, u32)> + '_ {
    let range = subtree_ranges(bvh);
    move |i| {
        let n = &bvh.nodes[i];
        if n.is_leaf() {
            return Some((n.first, n.count));
        }
        range[i].filter(|&(_, count)| count <= merge)
    }
}

/// Lay the wide tree out: a root made from the binary root, then, depth first, each wide
/// node made from binary node `b` with the children `kids(b, out)` gives it. A child is a
/// leaf of `leaf(c)`'s slots, or (`None`) a wide node in turn; a root that is a leaf becomes a
/// wide root with that leaf as its only child. Children are laid out after their parents.
fn lay_out<const N: usize>(
    bvh: &Bvh,
    leaf: impl Fn(usize) -> Option<(u32, u32)>,
    mut kids: impl FnMut(usize, &mut Vec<usize>),
) -> Vec<WideNode<N>> {
    let mut nodes = vec![WideNode::empty()];
    let mut todo = Vec::new();
    match leaf(0) {
        Some((first, count)) => {
            nodes[0].set_bounds(0, bvh.nodes[0].bounds());
            nodes[0].child[0] = LEAF | first;
            nodes[0].count[0] = count;
        }
        None => todo.push((0usize, 0usize)),
    }
    let mut children = Vec::with_capacity(N);
    while let Some((b, w)) = todo.pop() {
        children.clear();
        kids(b, &mut children);
        for (slot, &c) in children.iter().enumerate() {
            nodes[w].set_bounds(slot, bvh.nodes[c].bounds());
            if let Some((first, count)) = leaf(c) {
                nodes[w].child[slot] = LEAF | first;
                nodes[w].count[slot] = count;
            } else {
                nodes.push(WideNode::empty());
                let at = nodes.len() - 1;
                nodes[w].child[slot] = at as u32;
                todo.push((c, at));
            }
        }
    }
    nodes
}

/// The greedy collapse (the baseline of Ylitie et al.): a wide node starts with the two
/// children of a binary node, and while it has room, the inner child with the largest
/// surface area is opened. A binary subtree of at most `merge` primitives in contiguous slots
/// becomes one leaf.
#[cfg(test)]
pub(crate) fn collapse_greedy<const N: usize>(bvh: &Bvh, merge: u32) -> Vec<WideNode<N>> {
    if bvh.nodes.is_empty() {
        return Vec::new();
    }
    let leaf_of = leaf_slots(bvh, merge);
    let area = |i: usize| bvh.nodes[i].bounds().area();
    lay_out(bvh, &leaf_of, |b, kids| {
        kids.extend([bvh.nodes[b].first as usize, bvh.nodes[b].first as usize + 1]);
        while kids.len() < N {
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
    })
}

/// The widest node the collapse makes (the DP's tables are this wide).
const MAX_WIDTH: usize = 8;

/// The DP's answer for one binary node.
#[derive(Clone, Copy)]
struct Choice {
    /// `C(n, i)` at `[i]`, `i` from 1 to N (`[0]` unused).
    cost: [f64; MAX_WIDTH + 1],
    /// At `[i]`: 0 if the best cover by at most `i` roots is `n` itself, else the roots `k`
    /// the first child's subtree takes (the second takes `i - k`).
    split: [u8; MAX_WIDTH + 1],
    /// As one child, `n` is a leaf (else a wide node).
    leaf: bool,
    /// As a wide node, the roots its first child's subtree takes of the N.
    inner_split: u8,
}

/// The nodes of the wide tree, collapsed by the SAH with `costs`; leaves keep the binary
/// tree's primitive slots.
pub(crate) fn collapse<const N: usize>(bvh: &Bvh, costs: CollapseCosts) -> Vec<WideNode<N>> {
    const { assert!(N >= 2 && N <= MAX_WIDTH) };
    if bvh.nodes.is_empty() {
        return Vec::new();
    }
    let leaf_of = leaf_slots(bvh, costs.merge);
    let plan = plan::<N>(bvh, &costs, &leaf_of);
    // A node the plan makes a leaf may be one (`leaf_of` is then `Some`).
    let leaf = |c: usize| if plan[c].leaf { leaf_of(c) } else { None };
    lay_out(bvh, leaf, |b, kids| {
        let (first, k) = (bvh.nodes[b].first as usize, plan[b].inner_split as usize);
        roots(&plan, bvh, first, k, kids);
        roots(&plan, bvh, first + 1, N - k, kids);
    })
}

/// The binary nodes that cover `n`'s subtree as at most `i` roots, as the plan chose them.
fn roots(plan: &[Choice], bvh: &Bvh, n: usize, i: usize, out: &mut Vec<usize>) {
    match plan[n].split[i] as usize {
        0 => out.push(n),
        k => {
            let first = bvh.nodes[n].first as usize;
            roots(plan, bvh, first, k, out);
            roots(plan, bvh, first + 1, i - k, out);
        }
    }
}

/// The DP over the binary tree, children before parents (they are stored after them).
fn plan<const N: usize>(
    bvh: &Bvh,
    costs: &CollapseCosts,
    leaf_of: &dyn Fn(usize) -> Option<(u32, u32)>,
) -> Vec<Choice> {
    let none = Choice {
        cost: [f64::INFINITY; MAX_WIDTH + 1],
        split: [0; MAX_WIDTH + 1],
        leaf: false,
        inner_split: 0,
    };
    let mut plan = vec![none; bvh.nodes.len()];
    for n in (0..bvh.nodes.len()).rev() {
        let node = &bvh.nodes[n];
        let area = node.bounds().area() as f64;
        let slots = leaf_of(n);
        let as_leaf = slots.map_or(f64::INFINITY, |(_, count)| area * (costs.leaf)(count));
        let mut c = none;
        if node.is_leaf() {
            c.leaf = true;
            c.cost[1..=N].fill(as_leaf);
            plan[n] = c;
            continue;
        }
        let (a, b) = (&plan[node.first as usize], &plan[node.first as usize + 1]);
        // The best share of `i` roots between the two halves: (cost, roots of the first).
        // (Costs may all be infinite, for boxes whose area overflows: then the first share
        // stands, and every choice is still a valid tree.)
        let mut share = [(f64::INFINITY, 0u8); MAX_WIDTH + 1];
        for (i, best) in share.iter_mut().enumerate().take(N + 1).skip(2) {
            *best = (2..i).map(|k| (a.cost[k] + b.cost[i - k], k as u8)).fold(
                (a.cost[1] + b.cost[i - 1], 1),
                |best, x| if x.0 < best.0 { x } else { best },
            );
        }
        let (children, inner_split) = share[N];
        let as_node = area * costs.node + children;
        c.leaf = slots.is_some() && as_leaf <= as_node;
        c.inner_split = inner_split;
        c.cost[1] = as_leaf.min(as_node);
        for (i, &(shared, k)) in share.iter().enumerate().take(N + 1).skip(2) {
            (c.cost[i], c.split[i]) = if shared < c.cost[1] {
                (shared, k)
            } else {
                (c.cost[1], 0)
            };
        }
        plan[n] = c;
    }
    plan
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

/// The cost the collapse minimises, of a finished wide tree: per node, `costs.node` times its
/// area; per leaf, its area times `costs.leaf(count)`; over the root's area.
#[cfg(test)]
pub(crate) fn collapse_cost<const N: usize>(nodes: &[WideNode<N>], costs: &CollapseCosts) -> f64 {
    let Some(root) = nodes.first() else {
        return 0.0;
    };
    let root_area = root
        .slots()
        .fold(Aabb::EMPTY, |b, s| b.union(root.bounds(s)))
        .area() as f64;
    let mut sum = 0.0;
    for (i, n) in nodes.iter().enumerate() {
        if i == 0 && !(n.slots().count() == 1 && n.is_leaf_slot(0)) {
            sum += costs.node * root_area;
        }
        for s in n.slots() {
            let a = n.bounds(s).area() as f64;
            if n.is_leaf_slot(s) {
                sum += a * (costs.leaf)(n.count[s]);
            } else {
                sum += costs.node * a;
            }
        }
    }
    sum / root_area
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BuildOptions, BuilderKind, SplitMix64, Triangle, TriangleMesh, Vec3};

    /// Clusters of small triangles, so that trees have both deep and shallow parts.
    fn soup(seed: u64, n: usize) -> TriangleMesh {
        let mut rng = SplitMix64::new(seed);
        let mut v = |scale: f32| Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * scale;
        let centres: Vec<Vec3> = (0..8).map(|_| v(100.0)).collect();
        TriangleMesh::new(
            (0..n)
                .map(|i| {
                    let c = centres[i % centres.len()] + v(10.0);
                    Triangle::new(c, c + v(1.0), c + v(1.0))
                })
                .collect(),
        )
    }

    const TRIANGLES: CollapseCosts = CollapseCosts {
        node: 1.0,
        leaf: |count| 0.3 * count.div_ceil(4) as f64,
        merge: 16,
    };
    const ONE_BY_ONE: CollapseCosts = CollapseCosts {
        node: 1.0,
        leaf: |count| count as f64,
        merge: 1,
    };

    fn check<const N: usize>(bvh: &Bvh, costs: &CollapseCosts) {
        let optimal = collapse::<N>(bvh, *costs);
        let optimal_cost = collapse_cost(&optimal, costs);
        // The tree made is the tree planned: its cost is the DP's for the root.
        let planned = plan::<N>(bvh, costs, &leaf_slots(bvh, costs.merge))[0].cost[1]
            / bvh.nodes[0].bounds().area() as f64;
        assert!(
            (optimal_cost - planned).abs() <= 1e-9 * planned,
            "made {optimal_cost}, planned {planned}"
        );
        // No worse than the greedy collapse, at any merge it could use.
        for merge in [1, costs.merge] {
            let greedy = collapse_cost(&collapse_greedy::<N>(bvh, merge), costs);
            assert!(
                optimal_cost <= greedy * (1.0 + 1e-9),
                "{N} wide, merge {merge}: optimal {optimal_cost} > greedy {greedy}"
            );
        }
        // Every slot of every node holds something, except a lone leaf root's.
        for n in &optimal {
            if optimal.len() > 1 {
                assert!(n.slots().count() >= 2, "a wide node with one child");
            }
            assert!(n.slots().count() <= N);
        }
    }

    #[test]
    fn the_optimal_collapse_is_the_plan_and_never_costs_more_than_the_greedy_one() {
        for (seed, n) in [(1, 1), (2, 2), (3, 9), (4, 100), (5, 3000)] {
            let mesh = soup(seed, n);
            for &b in BuilderKind::ALL {
                let bvh = Bvh::build_primitives(&mesh, &BuildOptions::new(b)).unwrap();
                for costs in [TRIANGLES, ONE_BY_ONE] {
                    check::<4>(&bvh, &costs);
                    check::<8>(&bvh, &costs);
                }
            }
        }
    }

    #[test]
    fn the_collapse_merges_subtrees_into_leaves_only_when_it_pays() {
        // With blocks almost free, every subtree that may merge does: a tree of 16 triangles
        // in contiguous slots is one leaf. With blocks dear, the builder's leaves stay apart.
        let mesh = soup(7, 16);
        let bvh = Bvh::build_primitives(&mesh, &BuildOptions::new(BuilderKind::Sah)).unwrap();
        assert!(bvh.nodes.len() > 1, "the test needs an inner node");
        let cheap = CollapseCosts {
            leaf: |count| 1e-6 * count.div_ceil(4) as f64,
            ..TRIANGLES
        };
        let tree = collapse::<8>(&bvh, cheap);
        assert_eq!(tree.len(), 1);
        assert_eq!(tree[0].slots().count(), 1);
        assert_eq!(tree[0].count[0], 16);
        let dear = CollapseCosts {
            leaf: |count| 1e6 * count as f64,
            ..TRIANGLES
        };
        let tree = collapse::<8>(&bvh, dear);
        let leaves: usize = tree
            .iter()
            .map(|n| n.slots().filter(|&s| n.is_leaf_slot(s)).count())
            .sum();
        let binary_leaves = (0..bvh.nodes.len())
            .filter(|&i| bvh.nodes[i].is_leaf())
            .count();
        assert_eq!(leaves, binary_leaves);
    }
}
