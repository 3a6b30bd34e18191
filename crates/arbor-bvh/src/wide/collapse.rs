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

use std::sync::atomic::AtomicU32;
use std::sync::atomic::AtomicU64;
use std::sync::atomic::Ordering::Relaxed;

use rayon::prelude::*;

use super::node::{WideNode, EMPTY, LEAF};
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
#[cfg(test)]
fn subtree_ranges(bvh: &Bvh) -> Vec<Option<(u32, u32)>> {
    let mut range = vec![None; bvh.nodes.len()];
    // Children come after their parents, so a reverse sweep sees children first.
    for i in (0..bvh.nodes.len()).rev() {
        let n = &bvh.nodes[i];
        range[i] = if n.is_leaf() {
            Some((n.first, n.count))
        } else {
            joined(range[n.first as usize], range[n.first as usize + 1])
        };
    }
    range
}

/// The slots of two sibling subtrees together, when each one's are contiguous and the two
/// are adjacent (in either order).
fn joined(a: Option<(u32, u32)>, b: Option<(u32, u32)>) -> Option<(u32, u32)> {
    match (a, b) {
        (Some((fa, ca)), Some((fb, cb))) if fa + ca == fb => Some((fa, ca + cb)),
        (Some((fa, ca)), Some((fb, cb))) if fb + cb == fa => Some((fb, ca + cb)),
        _ => None,
    }
}

/// Which binary nodes may be one wide leaf, and its slots: a builder's leaf always, an inner
/// node when its subtree's primitives are contiguous and at most `merge`.
#[cfg(test)]
fn leaf_slots(bvh: &Bvh, merge: u32) -> impl Fn(usize) -> Option<(u32, u32)> + Sync + '_ {
    let range = subtree_ranges(bvh);
    move |i| {
        let n = &bvh.nodes[i];
        if n.is_leaf() {
            return Some((n.first, n.count));
        }
        range[i].filter(|&(_, count)| count <= merge)
    }
}

/// Binary subtrees of at least this many nodes are planned as two parallel tasks, and the
/// lay-out's parallel parts hold about this many at least (more where the tree is larger:
/// [`lay_out`]).
const PARALLEL_NODES: usize = 4096;

/// Where the descendants of inner binary node `n`'s two children end, given where `n`'s
/// descendants end (`end`), in the order the builders lay a tree out (`assemble`'s: below a
/// node its two children, then the first one's descendants, then the second's). `0` is "not
/// known" and stays so. Only what runs in parallel depends on it, so a tree laid out
/// otherwise is still collapsed right.
#[inline(always)]
fn child_ends(bvh: &Bvh, n: usize, end: usize) -> [usize; 2] {
    if end == 0 {
        return [0, 0];
    }
    let second = &bvh.nodes[bvh.nodes[n].first as usize + 1];
    let first_end = if second.is_leaf() {
        end
    } else {
        second.first as usize
    };
    [first_end, end]
}

/// How many binary nodes lie below `n`, whose descendants end at `end` (0 when unknown), in
/// the builders' order: the size that decides what runs in parallel. Depth alone had: the
/// conference room's tree is so lopsided that one of the 64 subtrees two wide levels down
/// held two thirds of the wide nodes, and the lay-out took as long at 2 threads as at 1.
#[inline(always)]
fn descendants(bvh: &Bvh, n: usize, end: usize) -> usize {
    let node = &bvh.nodes[n];
    if node.is_leaf() {
        0
    } else {
        end.saturating_sub(node.first as usize)
    }
}

/// Lay the wide tree out: a root made from the binary root, then each wide node made from
/// binary node `b` with the children `kids(b, end, out)` gives it (each with where its
/// descendants end: [`child_ends`]). A child is a leaf of `leaf(c)`'s slots, or (`None`) a
/// wide node in turn; a root that is a leaf becomes a wide root with that leaf as its only
/// child. Children are laid out after their parents: first, by one thread and breadth
/// first, the root and every wide node whose binary subtree holds more than a 64th of the
/// tree (and more than [`PARALLEL_NODES`]); then the subtrees below them, each laid out
/// depth first by a task of its own and appended in order (the lay-out was a sequential walk
/// whose reads of the plan missed the cache). The order is the same whatever the thread
/// count.
fn lay_out<const N: usize>(
    bvh: &Bvh,
    leaf: impl Fn(usize) -> Option<(u32, u32)> + Sync,
    kids: impl Fn(usize, usize, &mut Vec<(usize, usize)>) + Sync,
) -> Vec<WideNode<N>> {
    let mut nodes = vec![WideNode::empty()];
    if let Some((first, count)) = leaf(0) {
        nodes[0].set_bounds(0, bvh.nodes[0].bounds());
        nodes[0].child[0] = LEAF | first;
        nodes[0].count[0] = count;
        return nodes;
    }
    let total = bvh.nodes.len();
    let limit = (total / 64).max(PARALLEL_NODES);
    // (binary node, wide node, where the binary node's descendants end)
    let mut serial = vec![(0usize, 0usize, total)];
    let mut parts = Vec::new();
    let mut children = Vec::with_capacity(N);
    let mut done = 0;
    while done < serial.len() {
        let (b, w, end) = serial[done];
        done += 1;
        if w != 0 && descendants(bvh, b, end) <= limit {
            parts.push((b, w));
            continue;
        }
        fill_node(
            bvh,
            &leaf,
            &kids,
            (b, w, end),
            &mut nodes,
            &mut serial,
            &mut children,
        );
    }
    // The subtrees below, each with its root (the wide node `w` stands for) first and its
    // own indices.
    let laid: Vec<Vec<WideNode<N>>> = parts
        .par_iter()
        .map(|&(b, _)| {
            let mut own = vec![WideNode::empty()];
            let mut todo = vec![(b, 0usize, 0usize)];
            let mut children = Vec::with_capacity(N);
            while let Some(at) = todo.pop() {
                let pending = todo.len();
                fill_node(bvh, &leaf, &kids, at, &mut own, &mut todo, &mut children);
                // Taken left to right, so the walk reads the binary tree (laid out depth
                // first) in the order of its addresses.
                todo[pending..].reverse();
            }
            own
        })
        .collect();
    // Each part appended in order, its root in the slot `w` kept for it; its own indices
    // (the root 0, the rest from 1) move to where its nodes land.
    let moved = |mut node: WideNode<N>, base: usize| {
        for c in &mut node.child {
            if *c != EMPTY && *c & LEAF == 0 {
                *c = (base + *c as usize - 1) as u32;
            }
        }
        node
    };
    nodes.reserve(laid.iter().map(|p| p.len() - 1).sum());
    for (&(_, w), part) in parts.iter().zip(&laid) {
        let base = nodes.len();
        nodes[w] = moved(part[0], base);
        nodes.extend(part[1..].iter().map(|&node| moved(node, base)));
    }
    nodes
}

/// Fill wide node `w` (already in `nodes`) from binary node `b`: its children's boxes, and
/// each a leaf or a new wide node, which goes on `todo` with its binary node.
#[inline(always)]
fn fill_node<const N: usize>(
    bvh: &Bvh,
    leaf: &impl Fn(usize) -> Option<(u32, u32)>,
    kids: &impl Fn(usize, usize, &mut Vec<(usize, usize)>),
    (b, w, end): (usize, usize, usize),
    nodes: &mut Vec<WideNode<N>>,
    todo: &mut Vec<(usize, usize, usize)>,
    children: &mut Vec<(usize, usize)>,
) {
    children.clear();
    kids(b, end, children);
    for (slot, &(c, c_end)) in children.iter().enumerate() {
        nodes[w].set_bounds(slot, bvh.nodes[c].bounds());
        if let Some((first, count)) = leaf(c) {
            nodes[w].child[slot] = LEAF | first;
            nodes[w].count[slot] = count;
        } else {
            nodes.push(WideNode::empty());
            let at = nodes.len() - 1;
            nodes[w].child[slot] = at as u32;
            todo.push((c, at, c_end));
        }
    }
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
    let halves = |b: usize, end: usize| {
        let (first, [a, z]) = (bvh.nodes[b].first as usize, child_ends(bvh, b, end));
        [(first, a), (first + 1, z)]
    };
    lay_out(bvh, &leaf_of, |b, end, kids| {
        kids.extend(halves(b, end));
        while kids.len() < N {
            let Some(open) = (0..kids.len())
                .filter(|&k| leaf_of(kids[k].0).is_none())
                .max_by(|&x, &y| area(kids[x].0).total_cmp(&area(kids[y].0)).then(y.cmp(&x)))
            else {
                break;
            };
            let [first, second] = halves(kids[open].0, kids[open].1);
            kids[open] = first;
            kids.insert(open + 1, second);
        }
    })
}

/// The widest node the collapse makes (the DP's tables are this wide).
const MAX_WIDTH: usize = 8;

/// `C(n, i)` at `[i]`, `i` from 1 to N (`[0]` unused).
type Costs = [f64; MAX_WIDTH + 1];

/// The DP's decisions for one binary node, packed in 32 bits: with each subtree's slots
/// (8 bytes), the plan of a tree of a million nodes is then 12 MB, not the 88 MB it took when
/// every node kept its cost table (the tables now live only on the stack of the recursion
/// that computes them). Bits `3 (i - 2)` to `3 (i - 2) + 2`, for `i`
/// from 2 to 8: the roots `k` (at most 7) the first child's subtree takes in the best cover
/// of `n` by at most `i` roots, or 0 when that cover is `n` itself; bits 21 to 23: the same
/// for `n` as a wide node, whose N children the halves share; bit 24: as one child, `n` is a
/// leaf (else a wide node).
#[derive(Clone, Copy, Debug)]
struct Choice(u32);

impl Choice {
    /// Where `inner_split` starts.
    const INNER_SHIFT: u32 = 21;
    /// The leaf bit.
    const LEAF: u32 = 1 << 24;

    fn split(self, i: usize) -> usize {
        if i < 2 {
            0
        } else {
            (self.0 >> (3 * (i - 2)) & 7) as usize
        }
    }

    fn inner_split(self) -> usize {
        (self.0 >> Self::INNER_SHIFT & 7) as usize
    }

    fn leaf(self) -> bool {
        self.0 & Self::LEAF != 0
    }
}

/// The nodes of the wide tree, collapsed by the SAH with `costs`; leaves keep the binary
/// tree's primitive slots.
pub(crate) fn collapse<const N: usize>(bvh: &Bvh, costs: CollapseCosts) -> Vec<WideNode<N>> {
    const { assert!(N >= 2 && N <= MAX_WIDTH) };
    if bvh.nodes.is_empty() {
        return Vec::new();
    }
    let plan = Plan::new::<N>(bvh, &costs);
    lay_out(
        bvh,
        |c| plan.leaf(c),
        |b, end, kids| {
            let (first, k) = (plan.first(b), plan.choice(b).inner_split());
            let [a, z] = child_ends(bvh, b, end);
            plan.roots(bvh, (first, a), k, kids);
            plan.roots(bvh, (first + 1, z), N - k, kids);
        },
    )
}

/// The DP over the binary tree: an [`Entry`] a node. Computed by a recursion over the tree,
/// children before their parent, the halves of the upper levels in parallel; each node's
/// entry is written once, by the task that plans it.
struct Plan {
    entries: Vec<Entry>,
    /// `C(root, 1)`: the cost of the whole wide tree, times the root's area.
    root_cost: f64,
}

/// What the plan keeps of one binary node, together, as the lay-out reads them together
/// (three arrays, and the binary node's `first` from the tree, were three to four cache
/// misses a node where this is one): its decisions ([`Choice`]), its first child (for an
/// inner node), and, where its subtree's primitives are contiguous, their slots
/// (`first << 32 | count`, `u64::MAX` otherwise).
#[repr(C, align(16))]
struct Entry {
    range: AtomicU64,
    choice: AtomicU32,
    first: AtomicU32,
}

const _: () = assert!(std::mem::size_of::<Entry>() == 16);

impl Default for Entry {
    fn default() -> Self {
        Entry {
            range: AtomicU64::new(u64::MAX),
            choice: AtomicU32::new(0),
            first: AtomicU32::new(0),
        }
    }
}

impl Plan {
    fn new<const N: usize>(bvh: &Bvh, costs: &CollapseCosts) -> Plan {
        Self::planned::<N, true>(bvh, costs)
    }

    /// The plan, with the DP's shares trimmed to the roots that can change them (`TRIM`:
    /// always, but for the test that checks the trimming changes nothing).
    fn planned<const N: usize, const TRIM: bool>(bvh: &Bvh, costs: &CollapseCosts) -> Plan {
        let n = bvh.nodes.len();
        let mut plan = Plan {
            entries: (0..n).into_par_iter().map(|_| Entry::default()).collect(),
            root_cost: 0.0,
        };
        let mut root = [0f64; MAX_WIDTH + 1];
        plan.visit::<N, TRIM>(bvh, costs, 0, n, &mut root);
        plan.root_cost = root[1];
        plan
    }

    #[inline(always)]
    fn choice(&self, n: usize) -> Choice {
        Choice(self.entries[n].choice.load(Relaxed))
    }

    /// The binary node's first child.
    #[inline(always)]
    fn first(&self, n: usize) -> usize {
        self.entries[n].first.load(Relaxed) as usize
    }

    /// The slots of `n`'s subtree, when they are contiguous.
    #[inline(always)]
    fn range(&self, n: usize) -> Option<(u32, u32)> {
        let r = self.entries[n].range.load(Relaxed);
        (r != u64::MAX).then_some(((r >> 32) as u32, r as u32))
    }

    #[inline(always)]
    fn set_range(&self, n: usize, (first, count): (u32, u32)) {
        self.entries[n]
            .range
            .store((first as u64) << 32 | count as u64, Relaxed);
    }

    /// A node the plan makes a leaf, and its slots.
    fn leaf(&self, n: usize) -> Option<(u32, u32)> {
        self.choice(n).leaf().then(|| self.range(n)).flatten()
    }

    /// Plan `n`'s subtree, whose descendants end at `end` (0 once too few to plan in
    /// parallel: [`descendants`]): `n`'s costs into `cost`; returns its slots and the most
    /// roots a cover of its subtree can use (its leaves, at most N: `C(n, i)` is the same
    /// for every `i` from there on). The costs go to the caller's table, not back by value:
    /// returned, each table was copied through the stack twice, and read back by wide loads
    /// that straddled the narrow stores just made (a stall each: the plan took 13.6 ms
    /// instead of 11.0, conference's LBVH tree, 1 thread, the fastest of 7 builds).
    fn visit<const N: usize, const TRIM: bool>(
        &self,
        bvh: &Bvh,
        costs: &CollapseCosts,
        n: usize,
        end: usize,
        cost: &mut Costs,
    ) -> (Option<(u32, u32)>, usize) {
        let node = &bvh.nodes[n];
        let area = node.bounds().area() as f64;
        if node.is_leaf() {
            // A builder's leaf stays whole whatever its size.
            let range = (node.first, node.count);
            self.set_range(n, range);
            self.entries[n].choice.store(Choice::LEAF, Relaxed);
            *cost = [area * (costs.leaf)(node.count); MAX_WIDTH + 1];
            return (Some(range), 1);
        }
        let (first, second) = (node.first as usize, node.first as usize + 1);
        let (mut a, mut b) = ([0f64; MAX_WIDTH + 1], [0f64; MAX_WIDTH + 1]);
        let ((ra, roots_a), (rb, roots_b)) = if descendants(bvh, n, end) >= PARALLEL_NODES {
            let [end_a, end_b] = child_ends(bvh, n, end);
            rayon::join(
                || self.visit::<N, TRIM>(bvh, costs, first, end_a, &mut a),
                || self.visit::<N, TRIM>(bvh, costs, second, end_b, &mut b),
            )
        } else {
            (
                self.visit::<N, TRIM>(bvh, costs, first, 0, &mut a),
                self.visit::<N, TRIM>(bvh, costs, second, 0, &mut b),
            )
        };
        let range = joined(ra, rb);
        if let Some(r) = range {
            self.set_range(n, r);
        }
        // An inner node may be one leaf when its subtree's primitives are contiguous and few.
        let mergeable = range.filter(|&(_, count)| count <= costs.merge);
        let as_leaf = mergeable.map_or(f64::INFINITY, |(_, count)| area * (costs.leaf)(count));
        // The best share of `i` roots between the two halves: for each `i`, the least
        // `a[k] + b[i - k]` (`shared`) and its `k` (`split`, the roots of the first half), the
        // lowest `k` among equals. (Costs may all be infinite, for boxes whose area overflows:
        // then the first share, k = 1, stands, and every choice is still a valid tree.) `k` is
        // the outer loop and selects replace branches, so the compiler unrolls it (N is a
        // constant) into straight-line code: a branch per (`i`, `k`) went either way at
        // random, and the plan took half as many instructions again.
        let mut shared = [f64::INFINITY; MAX_WIDTH + 1];
        let mut split = [0u32; MAX_WIDTH + 1];
        for i in 2..=N {
            shared[i] = a[1] + b[i - 1];
            split[i] = 1;
        }
        // Past `roots_a` (the most roots the first half's cover can use: its leaves, at most
        // N), its costs stay the same, `a[k] = a[roots_a]`, while `b` never rises with more
        // roots, so no `k > roots_a` beats `k = roots_a` (which came first, and ties keep
        // the lowest `k`): skipped, the same choices. Most nodes are near the leaves, where
        // this leaves little or nothing to do.
        let last_k = if TRIM { N.min(roots_a + 1) } else { N };
        for k in 2..last_k {
            for i in k + 1..=N {
                let c = a[k] + b[i - k];
                let better = c < shared[i];
                shared[i] = if better { c } else { shared[i] };
                split[i] = if better { k as u32 } else { split[i] };
            }
        }
        let as_node = area * costs.node + shared[N];
        let leaf = mergeable.is_some() && as_leaf <= as_node;
        cost[1] = as_leaf.min(as_node);
        let mut packed = split[N] << Choice::INNER_SHIFT | if leaf { Choice::LEAF } else { 0 };
        for i in 2..=N {
            let better = shared[i] < cost[1];
            cost[i] = if better { shared[i] } else { cost[1] };
            packed |= if better { split[i] << (3 * (i - 2)) } else { 0 };
        }
        self.entries[n].choice.store(packed, Relaxed);
        self.entries[n].first.store(node.first, Relaxed);
        (range, (roots_a + roots_b).min(N))
    }

    /// The binary nodes that cover `n`'s subtree as at most `i` roots, as the plan chose them,
    /// each with where its descendants end (given `n`'s: `end`, 0 when unknown).
    fn roots(&self, bvh: &Bvh, (n, end): (usize, usize), i: usize, out: &mut Vec<(usize, usize)>) {
        match self.choice(n).split(i) {
            0 => out.push((n, end)),
            k => {
                let first = self.first(n);
                let [a, z] = child_ends(bvh, n, end);
                self.roots(bvh, (first, a), k, out);
                self.roots(bvh, (first + 1, z), i - k, out);
            }
        }
    }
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
        let planned = Plan::new::<N>(bvh, costs).root_cost / bvh.nodes[0].bounds().area() as f64;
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

    /// The trimmed plan's root cost and every choice are the full DP's.
    fn same_choices<const N: usize>(bvh: &Bvh, costs: &CollapseCosts, b: BuilderKind) {
        let trimmed = Plan::planned::<N, true>(bvh, costs);
        let full = Plan::planned::<N, false>(bvh, costs);
        assert_eq!(trimmed.root_cost, full.root_cost, "{b}, {N} wide");
        for i in 0..bvh.nodes.len() {
            assert_eq!(
                trimmed.choice(i).0,
                full.choice(i).0,
                "{b}, {N} wide, node {i}"
            );
        }
    }

    #[test]
    fn the_trimmed_plan_makes_the_full_plans_choices() {
        // The DP skips the shares of more roots than the first half can use; every choice
        // (and so every wide tree) must be the one the full DP makes, ties included.
        for (seed, n) in [(11, 50), (12, 700), (13, 5000)] {
            let mesh = soup(seed, n);
            for &b in BuilderKind::ALL {
                let bvh = Bvh::build_primitives(&mesh, &BuildOptions::new(b)).unwrap();
                for costs in [TRIANGLES, ONE_BY_ONE] {
                    same_choices::<8>(&bvh, &costs, b);
                    same_choices::<4>(&bvh, &costs, b);
                }
            }
        }
    }

    #[test]
    fn the_collapse_is_the_same_whatever_the_thread_count() {
        // Large enough that the plan's upper levels run as parallel tasks, and the lay-out in
        // parts.
        let mesh = soup(9, 40_000);
        for &b in BuilderKind::ALL {
            let bvh = Bvh::build_primitives(&mesh, &BuildOptions::new(b)).unwrap();
            let nodes = bvh.nodes.len();
            assert!(nodes > 8 * PARALLEL_NODES, "{b}: {nodes} nodes");
            let on = |threads: usize| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap()
                    .install(|| collapse::<8>(&bvh, TRIANGLES))
            };
            let one = on(1);
            check::<8>(&bvh, &TRIANGLES);
            assert_eq!(one, on(4), "{b}");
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
