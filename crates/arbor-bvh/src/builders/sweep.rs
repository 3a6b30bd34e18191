//! Full-sweep SAH (MacDonald and Booth 1990; Wald, Boulos and Shirley 2007): on each axis the
//! primitives are sorted by centroid and every split between neighbours is scored by the
//! surface area heuristic. The best tree a greedy top-down SAH build can make, at the price of
//! sorting at every node.
//!
//! Each axis sorts 8-byte keys (the centroid's bits in `total_cmp` order, then the index),
//! not the 40-byte primitives, and only the winning order is applied. Small ranges, which are
//! most of the nodes, keep all of it on the stack.

use glam::Vec3A;

use super::topdown::{half_area, sah_prefers_leaf, without_sah, Decision, PrimRef, SplitRule};
use crate::{Aabb, BuildOptions};

pub(crate) struct Sweep<'a> {
    pub options: &'a BuildOptions,
}

/// Ranges up to this size are swept in stack arrays.
const ON_STACK: usize = 32;

/// Scratch for one sweep: a key and an order per primitive, the best order so far, the
/// areas of the right sides, and a copy of the primitives to apply the order from.
struct Scratch<'a> {
    keys: &'a mut [(u64, u32)],
    best_order: &'a mut [u32],
    right_area: &'a mut [f32],
    copy: &'a mut [PrimRef],
}

impl SplitRule for Sweep<'_> {
    fn split(&self, prims: &mut [PrimRef], bounds: &Aabb, _cb: &Aabb) -> Decision {
        let n = prims.len();
        if n <= ON_STACK {
            let mut keys = [(0u64, 0u32); ON_STACK];
            let mut best_order = [0u32; ON_STACK];
            let mut right_area = [0f32; ON_STACK];
            let mut copy = [PrimRef::NONE; ON_STACK];
            self.sweep(
                prims,
                bounds,
                Scratch {
                    keys: &mut keys[..n],
                    best_order: &mut best_order[..n],
                    right_area: &mut right_area[..n],
                    copy: &mut copy[..n],
                },
            )
        } else {
            let (mut keys, mut best_order) = (vec![(0u64, 0u32); n], vec![0u32; n]);
            let (mut right_area, mut copy) = (vec![0f32; n], vec![PrimRef::NONE; n]);
            self.sweep(
                prims,
                bounds,
                Scratch {
                    keys: &mut keys,
                    best_order: &mut best_order,
                    right_area: &mut right_area,
                    copy: &mut copy,
                },
            )
        }
    }
}

/// A key whose integer order is `f32::total_cmp`'s order of the centroid coordinate, ties
/// broken by the primitive's index: the same total order as `topdown::by_centroid`.
#[inline(always)]
fn sort_key(c: f32, index: u32) -> u64 {
    let b = c.to_bits();
    let ordered = if b >> 31 == 1 { !b } else { b | 0x8000_0000 };
    (u64::from(ordered) << 32) | u64::from(index)
}

/// A growing box in SIMD registers, for boxes known to be non-empty once grown: its area
/// skips `Aabb::area`'s emptiness test and computes the same float.
#[derive(Clone, Copy)]
struct Grown {
    min: Vec3A,
    max: Vec3A,
}

impl Grown {
    const EMPTY: Grown = Grown {
        min: Vec3A::INFINITY,
        max: Vec3A::NEG_INFINITY,
    };

    #[inline(always)]
    fn grow(&mut self, b: &Aabb) {
        self.min = self.min.min(b.min.into());
        self.max = self.max.max(b.max.into());
    }

    #[inline(always)]
    fn area(&self) -> f32 {
        2.0 * half_area(self.min, self.max)
    }
}

impl Sweep<'_> {
    fn sweep(&self, prims: &mut [PrimRef], bounds: &Aabb, s: Scratch) -> Decision {
        let o = self.options;
        let n = prims.len();
        let area = bounds.area();
        if area <= 0.0 {
            return without_sah(n, o.max_leaf_size);
        }
        let c = o.costs;
        let mut best = (f32::INFINITY, 0usize);
        let mut found = false;
        for a in 0..3 {
            for (i, (k, p)) in s.keys.iter_mut().zip(prims.iter()).enumerate() {
                *k = (sort_key(p.centroid[a], p.index), i as u32);
            }
            s.keys.sort_unstable_by_key(|k| k.0);
            let mut acc = Grown::EMPTY;
            for i in (1..n).rev() {
                acc.grow(&prims[s.keys[i].1 as usize].bounds);
                s.right_area[i] = acc.area();
            }
            let mut left = Grown::EMPTY;
            let mut improved = false;
            for i in 1..n {
                left.grow(&prims[s.keys[i - 1].1 as usize].bounds);
                let cost = c.traversal
                    + c.intersection * (left.area() * i as f32 + s.right_area[i] * (n - i) as f32)
                        / area;
                if cost < best.0 {
                    best = (cost, i);
                    improved = true;
                }
            }
            if improved {
                found = true;
                for (b, k) in s.best_order.iter_mut().zip(s.keys.iter()) {
                    *b = k.1;
                }
            }
        }
        // No split had a finite cost: the boxes' areas overflow a float (coordinates near
        // 1e38), so the SAH cannot rank them; split without it.
        if !found {
            return without_sah(n, o.max_leaf_size);
        }
        if sah_prefers_leaf(n, best.0, c, o.max_leaf_size) {
            return Decision::Leaf;
        }
        s.copy.copy_from_slice(prims);
        for (p, &from) in prims.iter_mut().zip(s.best_order.iter()) {
            *p = s.copy[from as usize];
        }
        Decision::Split(best.1)
    }
}
