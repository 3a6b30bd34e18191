//! Closest-hit and any-hit traversal of an N-wide tree, generic over the lanes that test a
//! node's N child boxes at once ([`super::lanes`]). Closest-hit visits the hit children
//! nearest first: of two, the nearer is visited next and the farther pushed; of more, all
//! are pushed and sorted on the stack by entry distance (insertion: at most N), and the
//! nearest popped. A popped entry farther than the closest hit (with the binary traversal's
//! slack) is skipped.
//!
//! Any-hit returns at the first primitive hit, and visits the hit children largest box
//! first: a node's slots are in ascending order of their boxes' surface area
//! ([`WideNode::order_slots_by_area`], at build), so that is the last slot hit, with no
//! work per node (of two, the second is visited next; of more, they are pushed in slot
//! order and the top popped). A ray through an interior is likelier to meet its occluder in
//! the larger box, a wall's or the floor's. Callgrind, 16,384 shadow rays, AVX2,
//! instructions a ray, dabrovic-sponza / conference / Sibenik / the bunny: 908 / 731 / 694
//! / 612 with the nearer of two first (the order before), 841 / 715 / 679 / 614 largest
//! first; box tests a ray (`arbor trace --workload shadow`, bvh8) 38.5 -> 34.8 on
//! dabrovic-sponza, 23.8 -> 22.4 on conference, 1 to 4 % more on the five single objects
//! (where the nearer box first does a little better). Choosing per node, the nearer unless
//! one box is four times the other's area, kept most of both, but the areas computed in the
//! loop cost more instructions than it saved (the bunny 612 -> 674).
//!
//! [`WideNode::order_slots_by_area`]: super::node::WideNode::order_slots_by_area

use super::lanes::Lanes;
use super::leaves::Leaves;
use super::node::{WideNode, LEAF};
use crate::bvh::traverse::cull_limit;
use crate::bvh::MAX_DEPTH;
use crate::geometry::FAR_SCALE;
use crate::prefetch::prefetch_lines;
use crate::query::stack::Stack;
use crate::{Hit, PreparedRay, TraversalStats};

/// A node or leaf to visit: a node index (`count == 0`) or a leaf's first slot and count.
#[derive(Clone, Copy)]
pub(crate) struct Entry {
    pub node: u32,
    pub count: u32,
    pub t: f32,
}

/// Entries the stack holds: a wide node pushes at most N - 1 entries, one per binary node it
/// opened, and a path of a tree from any builder has at most [`MAX_DEPTH`] binary levels.
/// (A tree deeper than that, which no builder makes, panics on overflow: the pushes are
/// bounds-checked.)
pub(crate) const STACK: usize = 7 * MAX_DEPTH + 1;

/// What a node test needs of the ray, in lanes, computed once per query.
pub(crate) struct RayLanes<L> {
    org: [L; 3],
    /// `-1 / dir`: a slab distance is `(org - plane) * -inv`, which is `(plane - org) * inv`
    /// exactly (IEEE rounding is symmetric under negation), with the plane as the second
    /// operand of the subtraction, so that x86 reads it from memory in the same instruction
    /// (six loads a node fewer; the sign of a zero distance may differ, which no comparison
    /// sees).
    neg_inv: [L; 3],
    /// Per axis, where in a node the row of [`WideNode::planes`] the ray enters a box by
    /// starts (its min for a positive direction, its max for a negative one) and where the
    /// row it leaves by does, in bytes: chosen once here, so a node test reads six rows with
    /// no choice per node, and no multiply of a row index by the row's size (six shifts a
    /// node, with the offsets spilled to the stack, as they are).
    near: [usize; 3],
    far: [usize; 3],
    tmin: L,
}

impl<L> RayLanes<L> {
    #[inline(always)]
    pub fn new<const N: usize>(r: &PreparedRay) -> Self
    where
        L: Lanes<N>,
    {
        let o = r.ray.origin;
        let inv = r.inv_dir;
        // The sign bit: set for a negative direction, -0 included (whose reciprocal is -inf),
        // as `inv < 0` (`inv` is never NaN).
        let negative = |x: f32| (x.to_bits() >> 31) as usize;
        let (nx, ny, nz) = (
            3 * negative(inv.x),
            3 * negative(inv.y),
            3 * negative(inv.z),
        );
        let row = std::mem::size_of::<[f32; N]>();
        RayLanes {
            org: [L::splat(o.x), L::splat(o.y), L::splat(o.z)],
            neg_inv: [-inv.x, -inv.y, -inv.z].map(L::splat),
            near: [nx, 1 + ny, 2 + nz].map(|r| r * row),
            far: [3 - nx, 4 - ny, 5 - nz].map(|r| r * row),
            tmin: L::splat(r.ray.tmin),
        }
    }
}

/// `1 + 2 gamma(5)` (`gamma(n) = n u / (1 - n u)`, `u = 2^-24`): the far planes' distances
/// are computed with the reciprocal direction times this, so they come out no nearer than
/// the exact ones times `1 + 2 gamma(3)` (Ize 2013, "Robust BVH Ray Traversal", the slack
/// [`crate::Aabb::intersect`] multiplies its far distance by): the scaling's own rounding and
/// the product's take two more `u`. Folded into the reciprocal, it costs a packet's node test
/// nothing; the single ray's test scales after the `min` instead ([`test_children`]).
pub(crate) const FAR_INV_SCALE: f32 =
    1.0 + 2.0 * (5.0 * f32::EPSILON * 0.5) / (1.0 - 5.0 * f32::EPSILON * 0.5);

/// Where the segment `[tmin, limit]` meets boxes given their entry and exit distances on
/// each axis (`(entry, exit)` for x, y and z): the entry distances and the mask of the lanes
/// whose segment enters. A packet's node tests combine their slabs here (per ray and whole);
/// the single ray's [`test_children`] the same way, with its far slack applied between.
///
/// The distances of the three axes are combined as two pairs, not a chain of three (the node
/// test is the traversal's critical path: a chain of `max` is 4 cycles a step). A NaN
/// distance (a ray with a zero direction component starting on a box's plane) is ignored, as
/// in the scalar test, or, where it comes second in a pair, takes its partner with it: the
/// box is then tested with fewer planes, which can only let more through. `tmin` and `limit`
/// are never NaN, so each result is a number.
#[inline(always)]
pub(crate) fn enters<const N: usize, L: Lanes<N>>(
    tmin: L,
    limit: L,
    (nx, fx): (L, L),
    (ny, fy): (L, L),
    (nz, fz): (L, L),
) -> (L, u32) {
    let near = entry(tmin, nx, ny, nz);
    let far = limit.min_nan(fx).min_nan(fz.min_nan(fy));
    (near, near.le_mask(far))
}

/// The entry distance of [`enters`] (and of [`test_children`]): the latest of `tmin` and the
/// three axes' entries, combined in pairs.
#[inline(always)]
fn entry<const N: usize, L: Lanes<N>>(tmin: L, nx: L, ny: L, nz: L) -> L {
    tmin.max_nan(nx).max_nan(nz.max_nan(ny))
}

/// The slab test of [`crate::Aabb::intersect`] on all N children: the mask of children the
/// segment `[tmin, limit]` enters, and their entry distances. The same operations as the
/// scalar test on every slab, and its far slack the same way, one multiply by
/// [`FAR_SCALE`] after the `min` of the exit distances, so a child passes exactly when the
/// scalar test lets its box through (the axes are combined in pairs, as in [`enters`]: a NaN
/// distance can only let more through).
///
/// The slack once rode on a second reciprocal, `neg_inv` widened by [`FAR_INV_SCALE`] for the
/// exit planes, which saved the multiply but held three more vectors for the whole
/// traversal; with sixteen AVX2 registers the ray's lanes were then all spilled and reloaded
/// at every node. One reciprocal for both planes: primary rays 7 to 8 % faster, incoherent 2
/// to 3 %, shadow rays even (AMD EPYC Zen 1, AVX2, Sibenik and the bunny, 1 thread, the
/// fastest of 5 runs, 3 rounds of the two binaries in turn).
#[inline(always)]
fn test_children<const N: usize, L: Lanes<N>>(
    node: &WideNode<N>,
    r: &RayLanes<L>,
    limit: f32,
    tnear: &mut [f32; N],
) -> u32 {
    let planes = node.planes() as *const [[f32; N]; 6] as *const u8;
    let slab = |axis: usize| {
        // SAFETY: `near` and `far` hold the byte offsets of rows 0 to 5 of `planes`
        // (`RayLanes::new`), each the start of an aligned `[f32; N]`.
        let (near, far) = unsafe {
            (
                &*(planes.add(r.near[axis]) as *const [f32; N]),
                &*(planes.add(r.far[axis]) as *const [f32; N]),
            )
        };
        (
            r.org[axis].sub(L::load(near)).mul(r.neg_inv[axis]),
            r.org[axis].sub(L::load(far)).mul(r.neg_inv[axis]),
        )
    };
    let ((nx, fx), (ny, fy), (nz, fz)) = (slab(0), slab(1), slab(2));
    let near = entry(r.tmin, nx, ny, nz);
    let far = L::splat(limit).min_nan(fx.min_nan(fz.min_nan(fy)).mul(L::splat(FAR_SCALE)));
    near.store(tnear);
    near.le_mask(far)
}

/// The traversal both queries share; returns whether `hit` was updated.
#[inline(always)]
pub(crate) fn traverse<
    const N: usize,
    L: Lanes<N>,
    T: Lanes<4>,
    V: Leaves,
    const ANY: bool,
    const STATS: bool,
>(
    nodes: &[WideNode<N>],
    leaves: &V,
    r: &PreparedRay,
    hit: &mut Hit,
    stats: &mut TraversalStats,
) -> bool {
    if nodes.is_empty() {
        return false;
    }
    let lanes = RayLanes::<L>::new::<N>(r);
    let mut stack: Stack<Entry, STACK> = Stack::new();
    let mut next = Entry {
        node: 0,
        count: 0,
        t: r.ray.tmin,
    };
    let mut found = false;
    let mut tnear = [0f32; N];
    loop {
        if next.count > 0 {
            if leaves.intersect::<T, ANY, STATS>(next.node & !LEAF, next.count, r, hit, stats) {
                found = true;
                if ANY {
                    return true;
                }
            }
        } else {
            let node = &nodes[next.node as usize];
            if STATS {
                stats.box_tests += node.slots().count() as u64;
            }
            // The line of the children's references, asked for with the box planes' three:
            // it is read only after the box test, and would otherwise be a second miss in turn.
            prefetch_lines(
                (node as *const WideNode<N> as *const u8).wrapping_add(192),
                64,
            );
            let mut mask = test_children(node, &lanes, cull_limit(hit.t), &mut tnear);
            let entry = |i: usize| Entry {
                node: node.child[i],
                count: node.count[i],
                t: tnear[i],
            };
            // What goes on the stack is asked for as it is pushed: the tree is larger than the
            // L2 cache on the larger scenes, and a node is four cache lines. (The child
            // visited next is read at once, all its lines together.) Measured on the bunny, 1
            // thread, bvh8 (prefetching every hit child, in a loop of its own: +17 %
            // incoherent, +13 % shadow, -3 % primary rays; that loop's exit was a third of all
            // branch mispredictions under callgrind).
            let push = |stack: &mut Stack<Entry, STACK>, e: Entry| {
                leaves.prefetch_entry(nodes, e.node, e.count);
                stack.push(e);
            };
            if mask != 0 {
                let first = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                if mask == 0 {
                    // One child hit, the common case deep in the tree: no sorting.
                    next = entry(first);
                    continue;
                }
                let second = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                if mask == 0 {
                    // Two: for the closest hit the nearer next, the farther pushed (which
                    // is nearer is a coin toss: indices, not a branch); for any hit the
                    // larger box next (the later slot: see the module's note).
                    let pair = [entry(first), entry(second)];
                    let pick = if ANY {
                        1
                    } else {
                        (pair[1].t < pair[0].t) as usize
                    };
                    push(&mut stack, pair[1 - pick]);
                    next = pair[pick];
                    continue;
                }
                // More: pushed as they come, then (for the closest hit) the pushed ones
                // sorted on the stack itself, nearest on top; for any hit the last slot,
                // the largest box, is on top.
                push(&mut stack, entry(first));
                push(&mut stack, entry(second));
                let mut k = 2;
                while mask != 0 {
                    let i = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    push(&mut stack, entry(i));
                    k += 1;
                }
                if !ANY {
                    stack.sort_top_by_descending(k, |e| e.t);
                }
                next = stack.pop().expect("just pushed");
                continue;
            }
        }
        // Pop the next entry still in front of the closest hit.
        loop {
            let Some(e) = stack.pop() else {
                return found;
            };
            if e.t <= cull_limit(hit.t) {
                next = e;
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wide::lanes::Scalar;
    use crate::{Aabb, Ray, SplitMix64, Vec3};

    /// A coordinate from a small set, so that origins often lie on box planes and direction
    /// components are often zero (the cases whose slab distances are NaN or infinite).
    fn coordinate(rng: &mut SplitMix64) -> f32 {
        match rng.next_u64() % 6 {
            0 => 0.0,
            1 => 1.0,
            2 => -1.0,
            3 => (rng.next_f32() - 0.5) * 1e6,
            _ => (rng.next_f32() - 0.5) * 4.0,
        }
    }

    #[test]
    fn the_node_test_lets_through_every_box_the_scalar_test_does() {
        // The wide test combines the axes in pairs and widens the least exit distance after
        // the `min`; it must stay at least as permissive as `Aabb::intersect`, or a tree
        // could cull a box whose primitive brute force finds.
        let mut rng = SplitMix64::new(8);
        let mut passed = 0;
        for _ in 0..100_000 {
            let v =
                |rng: &mut SplitMix64| Vec3::new(coordinate(rng), coordinate(rng), coordinate(rng));
            let mut node = WideNode::<8>::empty();
            let mut boxes = Vec::new();
            let mut empty = Vec::new();
            for slot in 0..8 {
                if rng.next_u64().is_multiple_of(8) {
                    empty.push(slot);
                    continue;
                }
                let (a, b) = (v(&mut rng), v(&mut rng));
                let b = Aabb::new(a.min(b), a.max(b));
                node.set_bounds(slot, b);
                boxes.push((slot, b));
            }
            // Half the rays aim at a corner of one of the boxes: they graze it, entering by
            // one plane about when they leave by another, where only the slack keeps the box.
            let o = v(&mut rng);
            let d = match boxes.get(rng.next_u64() as usize % 16) {
                Some((_, b)) => {
                    let k = rng.next_u64();
                    let pick = |bit: u64, lo: f32, hi: f32| if k >> bit & 1 == 0 { lo } else { hi };
                    let corner = Vec3::new(
                        pick(0, b.min.x, b.max.x),
                        pick(1, b.min.y, b.max.y),
                        pick(2, b.min.z, b.max.z),
                    );
                    corner - o
                }
                None => v(&mut rng),
            };
            let Some(r) = PreparedRay::new(&Ray::new(o, d)) else {
                continue;
            };
            let limit = match rng.next_u64() % 3 {
                0 => f32::INFINITY,
                _ => rng.next_f32() * 10.0,
            };
            let lanes = RayLanes::<Scalar<8>>::new::<8>(&r);
            let mut tnear = [0f32; 8];
            let mask = test_children(&node, &lanes, limit, &mut tnear);
            for (slot, b) in boxes {
                if b.intersect(&r, limit).is_some() {
                    passed += 1;
                    assert!(
                        mask & (1 << slot) != 0,
                        "ray {o} + t {d}, box {b:?}, limit {limit}: the scalar test lets it \
                         through, the node test does not"
                    );
                }
            }
            for slot in empty {
                assert_eq!(
                    mask & (1 << slot),
                    0,
                    "ray {o} + t {d}: an empty slot passed"
                );
            }
        }
        assert!(
            passed > 10_000,
            "the test should see many boxes hit: {passed}"
        );
    }
}
