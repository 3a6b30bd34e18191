//! What a wide tree's leaves hold, and how their primitives are tested.
//!
//! [`Indexed`] tests any primitive set one primitive at a time (a leaf-ordered copy read
//! through the slot order). [`TriangleBlocks`] holds triangles in blocks of four, structure
//! of arrays, and runs the watertight test's single-precision part (Woop, Benthin and Wald
//! 2013) on all four in SIMD lanes: the same operations in the same order as the scalar
//! [`Triangle::intersect`], so each lane decides hit or miss exactly as the scalar test would.
//! A lane the scalar test would redo in double precision (an edge function of zero, or a
//! sum of them that is not finite) falls back to the scalar test; a lane that passes gets its
//! distance from the scalar test's double-precision code, given the lane's edge functions.
//! So the answers are bit for bit those of brute force.

// `Leaves` is public (it bounds `WideBvh`), its lanes are not: only this module implements it.
#![allow(private_bounds)]

use super::lanes::Lanes;
use super::packet::{leaf_by_rays, Packet};
use crate::{Hit, PreparedRay, Primitives, TraversalStats, Triangle};

/// The primitives of a wide tree's leaves. A leaf child refers to `first` (below the top
/// bit) and holds `count` primitives.
pub trait Leaves: Send + Sync {
    /// Test a leaf's primitives; returns whether `hit` was updated (with `ANY`, at the first).
    #[allow(private_bounds)]
    fn intersect<L: Lanes<4>, const ANY: bool, const STATS: bool>(
        &self,
        first: u32,
        count: u32,
        r: &PreparedRay,
        hit: &mut Hit,
        stats: &mut TraversalStats,
    ) -> bool;

    /// Test a leaf's primitives for the rays of a packet in `mask`; returns the mask of the
    /// rays whose hit was updated (with `ANY`, each ray stops at its first). By default one
    /// ray at a time, by [`Leaves::intersect`].
    #[allow(private_bounds, private_interfaces)]
    #[inline(always)]
    fn intersect_packet<L: Lanes<K>, T: Lanes<4>, const K: usize, const ANY: bool>(
        &self,
        first: u32,
        count: u32,
        p: &Packet<L, K>,
        hits: &mut [Hit; K],
        mask: u32,
    ) -> u32 {
        leaf_by_rays::<Self, L, T, K, ANY>(self, first, count, p, hits, mask)
    }

    /// Bytes of the leaves' primitives.
    fn bytes(&self) -> usize;

    /// Hint that a stack entry's target will be visited: a node (`count == 0`, `node` its
    /// index in `nodes`) or this leaf set's `count` primitives from slot `node & !LEAF`. By
    /// default only nodes are asked for.
    #[inline(always)]
    fn prefetch_entry<const N: usize>(&self, nodes: &[super::WideNode<N>], node: u32, count: u32) {
        if count == 0 {
            crate::prefetch::prefetch_lines(nodes.as_ptr().wrapping_add(node as usize), 256);
        }
    }

    /// The caller's indices of a leaf's primitives (for validation).
    fn ids(&self, first: u32, count: u32) -> Vec<u32>;
}

/// Any primitive set, in leaf order, each leaf a range of slots into `order`.
#[derive(Clone, Debug)]
pub struct Indexed<P> {
    /// Leaf slot -> position of its primitive in `prims`.
    pub(crate) order: Vec<u32>,
    pub(crate) prims: crate::LeafOrdered<P>,
}

impl<P: crate::Permute + Send + Sync> Leaves for Indexed<P> {
    #[inline(always)]
    fn intersect<L: Lanes<4>, const ANY: bool, const STATS: bool>(
        &self,
        first: u32,
        count: u32,
        r: &PreparedRay,
        hit: &mut Hit,
        stats: &mut TraversalStats,
    ) -> bool {
        let first = first as usize;
        let mut found = false;
        for &p in &self.order[first..first + count as usize] {
            if STATS {
                stats.prim_tests += 1;
            }
            if self.prims.test::<ANY>(p, r, hit) {
                found = true;
                if ANY {
                    return true;
                }
            }
        }
        found
    }

    fn bytes(&self) -> usize {
        self.order.len() * 4 + self.prims.bytes()
    }

    fn ids(&self, first: u32, count: u32) -> Vec<u32> {
        self.order[first as usize..(first + count) as usize]
            .iter()
            .map(|&p| self.prims.original_index(p as usize))
            .collect()
    }
}

/// Four triangles, structure of arrays: `v[corner][axis][lane]` (NaN for a degenerate
/// triangle), and each one's index in the caller's set (`u32::MAX` in lanes a leaf does not
/// fill).
///
/// Aligned to 32 bytes, so a block (160 bytes, two and a half cache lines) starts on a line or
/// half-way through one and spans three lines. At 16 bytes, as a large allocation starts,
/// every other block started 48 bytes into a line and spanned four.
#[derive(Clone, Copy, Debug, bytemuck::Zeroable)]
#[repr(C, align(32))]
pub(crate) struct TriangleBlock {
    pub v: [[[f32; 4]; 3]; 3],
    pub id: [u32; 4],
}

const _: () = assert!(std::mem::size_of::<TriangleBlock>() == 160);

impl TriangleBlock {
    fn triangle(&self, lane: usize) -> Triangle {
        let corner =
            |c: usize| glam::Vec3::new(self.v[c][0][lane], self.v[c][1][lane], self.v[c][2][lane]);
        Triangle::new(corner(0), corner(1), corner(2))
    }
}

/// Triangles in blocks of four, each leaf in blocks of its own.
#[derive(Clone, Debug, Default)]
pub struct TriangleBlocks {
    pub(crate) blocks: Vec<TriangleBlock>,
}

/// How many triangles ahead [`TriangleBlocks::from_leaves`] asks for the next one.
const PREFETCH_AHEAD: usize = 16;

impl TriangleBlocks {
    /// The blocks of these leaves, each a run of slots into `order` (the triangles' indices
    /// in `triangles`), filled in parallel; with each leaf's first block.
    pub(crate) fn from_leaves(
        leaves: &[std::ops::Range<usize>],
        order: &[u32],
        triangles: &[Triangle],
    ) -> (Self, Vec<u32>) {
        use rayon::prelude::*;
        let mut first = Vec::with_capacity(leaves.len());
        let mut total = 0usize;
        for leaf in leaves {
            first.push(total as u32);
            total += leaf.len().div_ceil(4);
        }
        // Zeroed, as `EMPTY`'s corners are (the ids of the lanes a leaf leaves unused are
        // set below): a large zeroed allocation is fresh pages the kernel zeroed, so the fill
        // is the first pass over them, in parallel, where writing `EMPTY` into every block
        // was a pass of its own on one thread (a 160-byte copy a block; a quarter of the
        // instructions of the collapse and the blocks together, the bunny, callgrind).
        let mut blocks: Vec<TriangleBlock> = bytemuck::zeroed_vec(total);
        // Each leaf's own blocks, as disjoint slices of `blocks`, so leaves fill in parallel.
        let mut rest = &mut blocks[..];
        let mut mine = Vec::with_capacity(leaves.len());
        for leaf in leaves {
            let (own, tail) = std::mem::take(&mut rest).split_at_mut(leaf.len().div_ceil(4));
            mine.push(own);
            rest = tail;
        }
        mine.into_par_iter()
            .zip(leaves.par_iter())
            .with_min_len(256)
            .for_each(|(own, leaf)| {
                for (k, &id) in order[leaf.clone()].iter().enumerate() {
                    // The triangles are read in leaf order, at random in memory: asking for
                    // the one 16 ahead overlaps the misses (conference, 1 thread: the fill
                    // took 7.8 ms instead of 10.5, medians of 3).
                    if let Some(&ahead) = order.get(leaf.start + k + PREFETCH_AHEAD) {
                        // Both ends: a triangle (36 bytes) spans two lines about half the
                        // time.
                        let at = triangles.as_ptr().wrapping_add(ahead as usize);
                        crate::prefetch::prefetch_lines(at, 64);
                        crate::prefetch::prefetch_lines(
                            (at.wrapping_add(1) as *const u8).wrapping_sub(1),
                            64,
                        );
                    }
                    own[k / 4].set(k % 4, id, &triangles[id as usize]);
                }
                let used = leaf.len() - 4 * own.len().saturating_sub(1);
                if let Some(last) = own.last_mut() {
                    last.id[used..].fill(TriangleBlock::EMPTY.id[0]);
                }
            });
        (Self { blocks }, first)
    }
}

impl TriangleBlock {
    /// A block with no triangles (the lanes a leaf does not fill are masked off by its
    /// count, and hold no caller's index).
    const EMPTY: TriangleBlock = TriangleBlock {
        v: [[[0.0; 4]; 3]; 3],
        id: [u32::MAX; 4],
    };

    /// Put triangle `id` in `lane`. A degenerate triangle is never hit (as in the scalar
    /// test, which checks at a hit): its lane holds NaN, which no lane test passes, so the
    /// check costs the SIMD test nothing.
    pub(crate) fn set(&mut self, lane: usize, id: u32, t: &Triangle) {
        let corners = if t.is_degenerate() {
            [glam::Vec3::NAN; 3]
        } else {
            t.v
        };
        for (c, p) in corners.iter().enumerate() {
            for axis in 0..3 {
                self.v[c][axis][lane] = p[axis];
            }
        }
        self.id[lane] = id;
    }
}

/// The watertight test's verdict on lanes of edge functions `u`, `v`, `w` and their sum
/// `det`: the mask of the lanes that pass in single precision (every edge function non-zero
/// and all of one sign, the sum finite), and the mask of the lanes the scalar test must
/// decide, which redoes them in double precision (an edge function of zero, a sum that is not
/// finite, or a NaN from a degenerate triangle's lane). The rest miss.
///
/// `u v w + (det - det)` is zero where an edge function is and NaN where the sum is not
/// finite (`det - det` is `+0` for a finite sum), so one ordered comparison finds the lanes
/// that need no scalar test; it also sends the rare lanes whose product underflows to the
/// scalar test, which decides them as it always does. On the other lanes all three are
/// non-zero and finite, so "of one sign" is "the same sign bit": two xors and an or. Fewer
/// operations than three comparisons against zero for each of four masks, the same verdict.
#[inline(always)]
fn edge_verdict<L: Lanes<K>, const K: usize>(u: L, v: L, w: L, det: L) -> (u32, u32) {
    let clean = u.mul(v).mul(w).add(det.sub(det)).ne_mask(L::splat(0.0));
    let mixed = u.xor_bits(v).or_bits(u.xor_bits(w)).sign_mask();
    (clean & !mixed, !clean)
}

/// A block's corner (`v[axis][lane]`) relative to every ray's origin `o` (in the axes'
/// order `k`), sheared by each ray's constants: the single-ray test's `ax, ay` (etc.), a
/// lane a ray.
#[inline(always)]
fn sheared_corner<L: Lanes<K>, const K: usize>(
    v: &[[f32; 4]; 3],
    lane: usize,
    [kx, ky, kz]: [usize; 3],
    [ox, oy, oz]: [L; 3],
    p: &Packet<L, K>,
) -> (L, L) {
    let (px, py, pz) = (
        L::splat(v[kx][lane]).sub(ox),
        L::splat(v[ky][lane]).sub(oy),
        L::splat(v[kz][lane]).sub(oz),
    );
    (px.sub(p.sx.mul(pz)), py.sub(p.sy.mul(pz)))
}

/// [`Triangle::hit_distance`] for every ray of a packet at once, given each ray's edge
/// functions `v`, `w` and their sum `det`: the distances into `t` and the barycentrics into
/// `bu`, `bv`; returns the mask of the rays for which the scalar function returns a hit.
/// The same operations in the same order, a lane a ray: the distance to the plane in
/// double precision (whose normal is computed once), the triangle's box test up to the
/// distance with the tree's slack, and the divisions by the determinant.
#[inline(always)]
fn hit_distances<L: Lanes<K>, const K: usize>(
    triangle: &Triangle,
    p: &Packet<L, K>,
    [v, w, det]: [L; 3],
    t: &mut [f32; K],
    bu: &mut [f32; K],
    bv: &mut [f32; K],
) -> u32 {
    let (p0, n) = triangle.plane_f64();
    // A loop over arrays with no branches, which the compiler turns into vector code.
    #[allow(clippy::needless_range_loop)] // eight arrays, one index
    for i in 0..K {
        let (ox, oy, oz) = (p.org64[0][i], p.org64[1][i], p.org64[2][i]);
        let (dx, dy, dz) = (p.dir64[0][i], p.dir64[1][i], p.dir64[2][i]);
        let along = (n.x * (p0.x - ox) + n.y * (p0.y - oy)) + n.z * (p0.z - oz);
        let facing = (n.x * dx + n.y * dy) + n.z * dz;
        t[i] = (along / facing) as f32;
    }
    let tl = L::load(t);
    let limit = tl.add(tl.abs().mul(L::splat(crate::bvh::traverse::CULL_SLACK)));
    let b = triangle.bounds();
    let (nx, fx) = box_slab(&b, p, 0);
    let (ny, fy) = box_slab(&b, p, 1);
    let (nz, fz) = box_slab(&b, p, 2);
    let tnear = p.tmin.max_nan(nx).max_nan(ny).max_nan(nz);
    let tfar = L::splat(f32::INFINITY)
        .min_nan(fx)
        .min_nan(fy)
        .min_nan(fz)
        .mul(L::splat(crate::geometry::FAR_SCALE));
    let inside = tnear.le_mask(limit.min_nan(tfar));
    v.div(det).store(bu);
    w.div(det).store(bv);
    // A NaN distance is no hit.
    inside & tl.eq_mask(tl)
}

/// [`crate::Aabb::intersect`]'s near and far distances on `axis`, a lane a ray (a function,
/// not a closure, so that it inlines with the caller's ISA).
#[inline(always)]
fn box_slab<L: Lanes<K>, const K: usize>(b: &crate::Aabb, p: &Packet<L, K>, axis: usize) -> (L, L) {
    let (t0, t1) = (
        L::splat(b.min[axis]).sub(p.org[axis]).mul(p.inv[axis]),
        L::splat(b.max[axis]).sub(p.org[axis]).mul(p.inv[axis]),
    );
    if p.negative[axis] {
        (t1, t0)
    } else {
        (t0, t1)
    }
}

impl Leaves for TriangleBlocks {
    #[inline(always)]
    fn intersect<L: Lanes<4>, const ANY: bool, const STATS: bool>(
        &self,
        first: u32,
        count: u32,
        r: &PreparedRay,
        hit: &mut Hit,
        stats: &mut TraversalStats,
    ) -> bool {
        if STATS {
            stats.prim_tests += count as u64;
        }
        let o = r.ray.origin.to_array();
        let (kx, ky, kz) = (r.kx, r.ky, r.kz);
        let (sx, sy) = (L::splat(r.sx), L::splat(r.sy));
        let mut found = false;
        let (mut eu, mut ev, mut ew) = ([0f32; 4], [0f32; 4], [0f32; 4]);
        let blocks = count.div_ceil(4) as usize;
        for (b, block) in self.blocks[first as usize..first as usize + blocks]
            .iter()
            .enumerate()
        {
            let lanes = (count as usize - 4 * b).min(4);
            let valid = (1u32 << lanes) - 1;
            // Corner `c` relative to the origin, sheared: the scalar test's ax, ay (etc.).
            let sheared = |c: usize| {
                let p = &block.v[c];
                let (px, py, pz) = (
                    L::load(&p[kx]).sub(L::splat(o[kx])),
                    L::load(&p[ky]).sub(L::splat(o[ky])),
                    L::load(&p[kz]).sub(L::splat(o[kz])),
                );
                (px.sub(sx.mul(pz)), py.sub(sy.mul(pz)))
            };
            let (ax, ay) = sheared(0);
            let (bx, by) = sheared(1);
            let (cx, cy) = sheared(2);
            let u = cx.mul(by).sub(cy.mul(bx));
            let v = ax.mul(cy).sub(ay.mul(cx));
            let w = bx.mul(ay).sub(by.mul(ax));
            let det = u.add(v).add(w);
            let (pass, exact) = edge_verdict(u, v, w, det);
            let (mut pass, mut exact) = (valid & pass, valid & exact);
            if pass != 0 {
                u.store(&mut eu);
                v.store(&mut ev);
                w.store(&mut ew);
            }
            while pass != 0 {
                let lane = pass.trailing_zeros() as usize;
                pass &= pass - 1;
                let Some((t, bu, bv)) = block
                    .triangle(lane)
                    .hit_distance(r, eu[lane], ev[lane], ew[lane], hit.t)
                else {
                    continue;
                };
                let id = block.id[lane];
                if hit.accepts(t, r.instance, id) {
                    hit.set(t, r.instance, id, bu, bv);
                    found = true;
                    if ANY {
                        return true;
                    }
                }
            }
            // Lanes on an edge or beyond single precision: the scalar test, which redoes the
            // edge functions in f64.
            while exact != 0 {
                let lane = exact.trailing_zeros() as usize;
                exact &= exact - 1;
                if block.triangle(lane).intersect_hit(r, block.id[lane], hit) {
                    found = true;
                    if ANY {
                        return true;
                    }
                }
            }
        }
        found
    }

    /// Where the packet's rays share the watertight test's axes, each triangle is tested
    /// against all of them in lanes: the operations of the single-ray block test above, each
    /// lane one ray's (a triangle's corner is the same in every lane, the ray's origin and
    /// shear differ), so each ray decides hit or miss exactly as it would alone, and a lane
    /// that passes, or needs double precision, gets the same scalar code.
    #[allow(private_bounds, private_interfaces)]
    #[inline(always)]
    fn intersect_packet<L: Lanes<K>, T: Lanes<4>, const K: usize, const ANY: bool>(
        &self,
        first: u32,
        count: u32,
        p: &Packet<L, K>,
        hits: &mut [Hit; K],
        mask: u32,
    ) -> u32 {
        let [kx, ky, kz] = p.axes;
        let (ox, oy, oz) = (p.org[kx], p.org[ky], p.org[kz]);
        let mut active = mask;
        let mut found = 0u32;
        let (mut hit_t, mut hit_u, mut hit_v) = ([0f32; K], [0f32; K], [0f32; K]);
        let blocks = count.div_ceil(4) as usize;
        for (b, block) in self.blocks[first as usize..first as usize + blocks]
            .iter()
            .enumerate()
        {
            for lane in 0..(count as usize - 4 * b).min(4) {
                // A plain call, no closure: a closure does not inherit the ISA of the
                // function it is written in, so its vector operations would not inline.
                let (ax, ay) = sheared_corner(&block.v[0], lane, [kx, ky, kz], [ox, oy, oz], p);
                let (bx, by) = sheared_corner(&block.v[1], lane, [kx, ky, kz], [ox, oy, oz], p);
                let (cx, cy) = sheared_corner(&block.v[2], lane, [kx, ky, kz], [ox, oy, oz], p);
                let u = cx.mul(by).sub(cy.mul(bx));
                let v = ax.mul(cy).sub(ay.mul(cx));
                let w = bx.mul(ay).sub(by.mul(ax));
                let det = u.add(v).add(w);
                let (pass, exact) = edge_verdict(u, v, w, det);
                let (mut pass, mut exact) = (active & pass, active & exact);
                if pass | exact == 0 {
                    continue;
                }
                let triangle = block.triangle(lane);
                let id = block.id[lane];
                if pass != 0 {
                    pass &= hit_distances(
                        &triangle,
                        p,
                        [v, w, det],
                        &mut hit_t,
                        &mut hit_u,
                        &mut hit_v,
                    );
                }
                while pass != 0 {
                    let i = pass.trailing_zeros() as usize;
                    pass &= pass - 1;
                    let t = hit_t[i];
                    let hit = &mut hits[i];
                    // Rays in batches are in no instance's space.
                    let instance = Hit::NO_INSTANCE;
                    if t >= p.tmin_of[i] && t <= hit.t && hit.accepts(t, instance, id) {
                        hit.set(t, instance, id, hit_u[i], hit_v[i]);
                        found |= 1 << i;
                    }
                }
                while exact != 0 {
                    let i = exact.trailing_zeros() as usize;
                    exact &= exact - 1;
                    if triangle.intersect_hit(p.prepared(i), id, &mut hits[i]) {
                        found |= 1 << i;
                    }
                }
                if ANY {
                    active &= !found;
                    if active == 0 {
                        return found;
                    }
                }
            }
        }
        found
    }

    fn bytes(&self) -> usize {
        std::mem::size_of_val(&self.blocks[..])
    }

    /// Branch-free: whether a pushed child is a node or a leaf is a coin toss, so the
    /// address is a select and four lines are asked for either way (a node's four, or a
    /// leaf's first 256 bytes: one block and most of a second).
    #[inline(always)]
    fn prefetch_entry<const N: usize>(&self, nodes: &[super::WideNode<N>], node: u32, count: u32) {
        let at_node = nodes.as_ptr().wrapping_add(node as usize) as *const u8;
        let at_leaf = self
            .blocks
            .as_ptr()
            .wrapping_add((node & !super::node::LEAF) as usize) as *const u8;
        crate::prefetch::prefetch_lines(
            std::hint::select_unpredictable(count == 0, at_node, at_leaf),
            256,
        );
    }

    fn ids(&self, first: u32, count: u32) -> Vec<u32> {
        let blocks = &self.blocks[first as usize..first as usize + count.div_ceil(4) as usize];
        blocks
            .iter()
            .flat_map(|b| b.id)
            .take(count as usize)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wide::lanes::Scalar;
    use crate::SplitMix64;

    /// The rule `edge_verdict` stands for, one lane at a time, as the scalar test and the
    /// SIMD test before it wrote it: `Some(true)` passes in single precision, `Some(false)`
    /// misses, `None` goes to the scalar test.
    fn rule(u: f32, v: f32, w: f32) -> Option<bool> {
        let det = u + v + w;
        if u == 0.0 || v == 0.0 || w == 0.0 || !det.is_finite() {
            return None;
        }
        let negative = u < 0.0 || v < 0.0 || w < 0.0;
        let positive = u > 0.0 || v > 0.0 || w > 0.0;
        Some(!(negative && positive))
    }

    fn value(rng: &mut SplitMix64) -> f32 {
        let sign = if rng.next_u64() & 1 == 0 { 1.0 } else { -1.0 };
        sign * match rng.next_u64() % 9 {
            0 => 0.0,
            1 => f32::INFINITY,
            2 => f32::NAN,
            3 => f32::MIN_POSITIVE * rng.next_f32(),
            4 => f32::MAX * rng.next_f32(),
            5 => 1e-20 * rng.next_f32(),
            _ => rng.next_f32() * 10.0,
        }
    }

    fn check<L: Lanes<4>>(rng: &mut SplitMix64) -> (usize, usize) {
        let (mut passed, mut rare) = (0, 0);
        for _ in 0..200_000 {
            let lanes: [[f32; 4]; 3] = std::array::from_fn(|_| std::array::from_fn(|_| value(rng)));
            let [u, v, w] = lanes.map(|l| L::load(&l));
            let det = u.add(v).add(w);
            let (pass, exact) = edge_verdict(u, v, w, det);
            assert_eq!(
                pass & exact,
                0,
                "a lane both passes and needs the scalar test"
            );
            #[allow(clippy::needless_range_loop)] // three arrays, one index
            for i in 0..4 {
                let (a, b, c) = (lanes[0][i], lanes[1][i], lanes[2][i]);
                let (p, e) = (pass >> i & 1 == 1, exact >> i & 1 == 1);
                match rule(a, b, c) {
                    None => assert!(e, "{a} {b} {c}: the scalar test must decide it"),
                    Some(hit) => {
                        // Lanes whose product underflows may go to the scalar test, which
                        // decides them as the rule does; no other lane may.
                        if e {
                            assert!((a * b * c).abs() < f32::MIN_POSITIVE, "{a} {b} {c}");
                            rare += 1;
                        } else {
                            assert_eq!(p, hit, "{a} {b} {c}");
                            passed += p as usize;
                        }
                    }
                }
            }
        }
        (passed, rare)
    }

    #[test]
    fn the_edge_verdict_is_the_scalar_rule() {
        let mut rng = SplitMix64::new(11);
        let (passed, rare) = check::<Scalar<4>>(&mut rng);
        assert!(
            passed > 10_000 && rare > 100,
            "passed {passed}, rare {rare}"
        );
        #[cfg(target_arch = "x86_64")]
        {
            let (passed, _) = check::<crate::wide::lanes::Sse>(&mut rng);
            assert!(passed > 10_000, "passed {passed}");
        }
    }

    #[test]
    fn each_leaf_has_blocks_of_its_own_and_its_unused_lanes_are_empty() {
        let mut rng = SplitMix64::new(5);
        let triangles: Vec<Triangle> = (0..40)
            .map(|_| {
                let mut v = || crate::Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
                Triangle::new(v(), v(), v())
            })
            .collect();
        // Leaves of 1 to 9 triangles over a shuffled order.
        let order: Vec<u32> = (0..40u32).map(|i| (i * 17) % 40).collect();
        let leaves = [0..1, 1..5, 5..14, 14..16, 16..19, 19..40];
        let (blocks, first) = TriangleBlocks::from_leaves(&leaves, &order, &triangles);
        assert_eq!(first, [0, 1, 2, 5, 6, 7]);
        assert_eq!(blocks.blocks.len(), 13);
        for (leaf, &f) in leaves.iter().zip(&first) {
            for lane in 0..leaf.len().div_ceil(4) * 4 {
                let b = &blocks.blocks[f as usize + lane / 4];
                let corners: Vec<f32> = (0..3)
                    .flat_map(|c| (0..3).map(move |a| (c, a)))
                    .map(|(c, a)| b.v[c][a][lane % 4])
                    .collect();
                if lane < leaf.len() {
                    let id = order[leaf.start + lane];
                    assert_eq!(b.id[lane % 4], id);
                    let t = &triangles[id as usize];
                    let want: Vec<f32> = (0..3)
                        .flat_map(|c| (0..3).map(move |a| t.v[c][a]))
                        .collect();
                    assert_eq!(corners, want);
                } else {
                    assert_eq!(b.id[lane % 4], u32::MAX, "leaf {leaf:?} lane {lane}");
                    assert!(corners.iter().all(|&x| x == 0.0));
                }
            }
        }
    }
}
