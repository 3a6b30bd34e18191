//! 8-wide nodes with their children's boxes quantised to 8 bits a plane, relative to the
//! node's own box (Ylitie, Karras and Laine 2017, "Efficient Incoherent Ray Traversal on
//! GPUs Through Compressed Wide BVHs"; obvhs's CWBVH): 128 bytes a node instead of 256.
//!
//! Per axis a node keeps an origin (its box's min) and a step that is a power of two; a
//! child's plane is `origin + q * step` for a byte `q`, rounded down for a min and up for a
//! max, so the box a ray is tested against holds the child's. The product of a byte and a
//! power of two is exact, so the plane comes out of one rounding (the add), which the build
//! computes exactly as the node test does and corrects `q` by: every dequantised box holds
//! the box it stands for, whatever the rounding. The node test is then the float node's test
//! on those planes, which lets through every box the scalar test does ([`super::traverse`]):
//! the answers are brute force's exactly, as every tree's are. Unused slots are masked out
//! by a bit each (a box of bytes cannot be empty).
//!
//! The cost is four more vector operations a plane (widen the bytes, convert, scale, add):
//! measured against the float nodes in the README ("Wide trees"); kept as `--accel bvh8q`.

use super::lanes::{self, Lanes};
use super::node::WideNode;
use super::traverse::{enters, NodeTest, RayLanes};
use super::{answer_run, run_one, Isa, TriangleBlocks, WideBvh, WideValidationError};
use crate::{Aabb, Hit, PreparedRay, Primitives, Query, SahCosts, TraversalStats};

/// An 8-wide node whose child boxes are bytes relative to its own box.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct QuantizedNode {
    /// Rows of bytes, `lo` x, y, z then `hi` x, y, z: child `i`'s plane on axis `a` is
    /// `origin[a] + q[row][i] * step[a]`.
    q: [[u8; 8]; 6],
    origin: [f32; 3],
    /// Powers of two (at least the least subnormal, so that every step is exact).
    step: [f32; 3],
    /// As [`WideNode::child`].
    child: [u32; 8],
    /// As [`WideNode::count`] (a leaf holds at most a few blocks).
    count: [u16; 8],
    /// Bit `i` set for a slot in use.
    used: u8,
}

const _: () = assert!(std::mem::size_of::<QuantizedNode>() == 128);

/// A plane from its byte: the node test's operations, in its order.
#[inline(always)]
fn dequantize(origin: f32, step: f32, q: u8) -> f32 {
    origin + f32::from(q) * step
}

/// The least power of two `step` (the least subnormal at the smallest) for which 255 steps
/// from `lo` reach `hi`, as [`dequantize`] rounds.
fn step_for(lo: f32, hi: f32) -> f32 {
    let least = f32::from_bits(1);
    let wanted = (hi - lo) / 255.0;
    // The power of two at or below the step wanted, then doubled until it reaches.
    let mut step = if wanted >= f32::MIN_POSITIVE {
        f32::from_bits(wanted.to_bits() & 0x7f80_0000)
    } else {
        least
    };
    // A step of infinity reaches anything (its planes are then infinite: boxes only grow).
    while dequantize(lo, step, 255) < hi {
        step *= 2.0;
    }
    step
}

/// The largest byte whose plane is at or below `x` (`x` at or above `lo`, whose byte 0 is).
fn round_down(lo: f32, step: f32, x: f32) -> u8 {
    let mut q = ((x - lo) / step).floor().clamp(0.0, 255.0) as u8;
    while q > 0 && dequantize(lo, step, q) > x {
        q -= 1;
    }
    while q < 255 && dequantize(lo, step, q + 1) <= x {
        q += 1;
    }
    q
}

/// The least byte whose plane is at or above `x` (`x` at or below the plane of 255).
fn round_up(lo: f32, step: f32, x: f32) -> u8 {
    let mut q = ((x - lo) / step).ceil().clamp(0.0, 255.0) as u8;
    while q < 255 && dequantize(lo, step, q) < x {
        q += 1;
    }
    while q > 0 && dequantize(lo, step, q - 1) >= x {
        q -= 1;
    }
    q
}

impl QuantizedNode {
    /// The node of `n`'s children with their boxes rounded outward to bytes; `None` when a
    /// leaf holds more primitives than a count here takes.
    pub fn from_wide(n: &WideNode<8>) -> Option<Self> {
        let mut node = QuantizedNode {
            q: [[0; 8]; 6],
            origin: [0.0; 3],
            step: [1.0; 3],
            child: n.child,
            count: [0; 8],
            used: 0,
        };
        let mut bounds = Aabb::EMPTY;
        for s in n.slots() {
            node.used |= 1 << s;
            node.count[s] = u16::try_from(n.count[s]).ok()?;
            bounds = bounds.union(n.bounds(s));
        }
        if node.used == 0 {
            return Some(node);
        }
        for axis in 0..3 {
            let (lo, hi) = (bounds.min[axis], bounds.max[axis]);
            let step = step_for(lo, hi);
            node.origin[axis] = lo;
            node.step[axis] = step;
            for s in n.slots() {
                node.q[axis][s] = round_down(lo, step, n.min[axis][s]);
                node.q[3 + axis][s] = round_up(lo, step, n.max[axis][s]);
            }
        }
        Some(node)
    }

    /// The float node of the boxes this node's test sees (each holding the box it was made
    /// from), unused slots empty.
    pub fn dequantized(&self) -> WideNode<8> {
        let mut n = WideNode::<8>::empty();
        for s in (0..8).filter(|s| self.used >> s & 1 != 0) {
            let plane = |row: usize, axis: usize| {
                dequantize(self.origin[axis], self.step[axis], self.q[row][s])
            };
            let b = Aabb::new(
                glam::Vec3::new(plane(0, 0), plane(1, 1), plane(2, 2)),
                glam::Vec3::new(plane(3, 0), plane(4, 1), plane(5, 2)),
            );
            n.set_bounds(s, b);
            n.child[s] = self.child[s];
            n.count[s] = u32::from(self.count[s]);
        }
        n
    }
}

impl QuantizedNode {
    /// The entry and exit distances of every child on one axis. (A function, not a
    /// closure: the closure of a closure was left out of line, outside the SIMD code.)
    #[inline(always)]
    fn slab<L: Lanes<8>>(&self, r: &RayLanes<L>, axis: usize) -> (L, L) {
        let rows = self.q.as_ptr() as *const u8;
        // SAFETY: `near` and `far` hold the byte offsets of rows 0 to 5 of `q`
        // (`RayLanes::new` with `ROW`), each the start of a `[u8; 8]`.
        let (near, far) = unsafe {
            (
                &*(rows.add(r.near[axis]) as *const [u8; 8]),
                &*(rows.add(r.far[axis]) as *const [u8; 8]),
            )
        };
        let (origin, step) = (L::splat(self.origin[axis]), L::splat(self.step[axis]));
        // `dequantize`, lane by lane.
        let (near, far) = (
            origin.add(L::from_bytes(near).mul(step)),
            origin.add(L::from_bytes(far).mul(step)),
        );
        (
            near.sub(r.org[axis]).mul(r.inv[axis]),
            far.sub(r.org[axis]).mul(r.inv_far[axis]),
        )
    }
}

impl NodeTest<8> for QuantizedNode {
    const ROW: usize = 8;
    const REFS: usize = std::mem::offset_of!(QuantizedNode, child);

    #[inline(always)]
    fn test_children<L: Lanes<8>>(&self, r: &RayLanes<L>, limit: f32, tnear: &mut [f32; 8]) -> u32 {
        let (x, y, z) = (self.slab(r, 0), self.slab(r, 1), self.slab(r, 2));
        let (near, mask) = enters(r.tmin, L::splat(limit), x, y, z);
        near.store(tnear);
        mask & u32::from(self.used)
    }

    #[inline(always)]
    fn child(&self, i: usize) -> u32 {
        self.child[i]
    }

    #[inline(always)]
    fn count(&self, i: usize) -> u32 {
        u32::from(self.count[i])
    }

    fn occupied(&self) -> usize {
        self.used.count_ones() as usize
    }
}

/// An 8-wide tree of quantised nodes over triangle blocks: [`WideBvh`]'s tree with its
/// nodes compressed, the same leaves.
#[derive(Clone, Debug)]
pub struct QuantizedBvh8 {
    nodes: Vec<QuantizedNode>,
    leaves: TriangleBlocks,
    isa: Isa,
}

impl QuantizedBvh8 {
    /// `tree`'s nodes quantised; `None` when a leaf is too large for a node's count.
    pub fn new(tree: WideBvh<8, TriangleBlocks>) -> Option<Self> {
        let nodes = tree
            .nodes
            .iter()
            .map(QuantizedNode::from_wide)
            .collect::<Option<Vec<_>>>()?;
        Some(Self {
            nodes,
            leaves: tree.leaves,
            isa: tree.isa,
        })
    }

    pub fn nodes(&self) -> &[QuantizedNode] {
        &self.nodes
    }

    /// Bytes of the nodes and the triangle blocks.
    pub fn bytes(&self) -> usize {
        std::mem::size_of_val(&self.nodes[..]) + super::Leaves::bytes(&self.leaves)
    }

    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// Check that this tree stands for `source` (the float tree it was made from, which
    /// [`WideBvh::validate`] checks): the same children and counts in every slot, and every
    /// box the node test sees holding the source's box. Queries then visit every leaf the
    /// source's would, so they give its answers. (The boxes need not nest as the source's
    /// do: a child's boxes are rounded out from its own box, not from its parent's rounding.)
    pub fn validate_against(
        &self,
        source: &WideBvh<8, TriangleBlocks>,
    ) -> Result<(), WideValidationError> {
        if self.nodes.len() != source.nodes.len() {
            return Err(WideValidationError::Unreachable {
                reached: self.nodes.len(),
                len: source.nodes.len(),
            });
        }
        for (n, (q, f)) in self.nodes.iter().zip(&source.nodes).enumerate() {
            let d = q.dequantized();
            for s in 0..8 {
                let same = d.child[s] == f.child[s] && d.count[s] == f.count[s];
                let used = f.child[s] != super::node::EMPTY;
                if !same || (used && !d.bounds(s).contains(&f.bounds(s))) {
                    return Err(WideValidationError::NotEnclosed { node: n, slot: s });
                }
            }
        }
        Ok(())
    }

    /// The SAH cost of the boxes rays are tested against, as [`WideBvh::sah_cost`].
    pub fn sah_cost(&self, costs: SahCosts) -> f64 {
        let nodes: Vec<WideNode<8>> = self.nodes.iter().map(|n| n.dequantized()).collect();
        super::collapse::sah_cost(&nodes, costs)
    }

    fn query<const ANY: bool>(
        &self,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        match self.isa {
            // SAFETY: the tree's ISA is one the machine has (`WideBvh`'s, checked there).
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 | Isa::Avx512 => unsafe { simd::one::<ANY>(self, ray, hit, stats) },
            _ => run_one::<8, _, lanes::Scalar<8>, lanes::Scalar<4>, _, ANY>(
                &self.nodes,
                &self.leaves,
                ray,
                hit,
                stats,
            ),
        }
    }

    fn many(
        &self,
        rays: &[crate::Ray],
        closest: Option<&mut [Option<Hit>]>,
        any: Option<&mut [bool]>,
    ) {
        match self.isa {
            // SAFETY: as in `query`.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { simd::avx2_many(self, rays, closest, any) },
            // SAFETY: as in `query`.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { simd::avx512_many(self, rays, closest, any) },
            _ => answer_run::<8, _, lanes::Scalar<8>, lanes::Scalar<4>, _>(
                &self.nodes,
                &self.leaves,
                rays,
                closest,
                any,
            ),
        }
    }
}

/// The AVX2 and AVX-512 entry points, as the float tree's ([`super`]'s `simd`).
#[cfg(target_arch = "x86_64")]
mod simd {
    use super::lanes::{Avx2, Sse};
    use super::*;

    /// # Safety
    /// The machine must have AVX2 and FMA ([`Isa::available`]).
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn one<const ANY: bool>(
        t: &QuantizedBvh8,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        run_one::<8, _, Avx2, Sse, _, ANY>(&t.nodes, &t.leaves, ray, hit, stats)
    }

    macro_rules! many {
        ($name:ident, $feature:literal) => {
            /// # Safety
            /// The machine must have the ISA of the target features ([`Isa::available`]).
            #[target_feature(enable = $feature)]
            pub(super) unsafe fn $name(
                t: &QuantizedBvh8,
                rays: &[crate::Ray],
                closest: Option<&mut [Option<Hit>]>,
                any: Option<&mut [bool]>,
            ) {
                answer_run::<8, _, Avx2, Sse, _>(&t.nodes, &t.leaves, rays, closest, any)
            }
        };
    }
    many!(avx2_many, "avx2,fma");
    many!(avx512_many, "avx2,fma,avx512f,avx512vl");
}

/// Answers from the tree's own copy of the triangles; the set passed is not read.
impl<Q: Primitives + ?Sized> Query<Q> for QuantizedBvh8 {
    fn closest_hit_from(
        &self,
        _prims: &Q,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        self.query::<false>(ray, hit, stats)
    }

    fn any_hit_from(
        &self,
        _prims: &Q,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        self.query::<true>(ray, hit, stats)
    }

    #[inline(never)]
    fn closest_hits_into(&self, _prims: &Q, rays: &[crate::Ray], out: &mut [Option<Hit>]) {
        self.many(rays, Some(out), None)
    }

    #[inline(never)]
    fn any_hits_into(&self, _prims: &Q, rays: &[crate::Ray], out: &mut [bool]) {
        self.many(rays, None, Some(out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wide::node::EMPTY;
    use crate::SplitMix64;

    #[test]
    fn dequantised_boxes_hold_the_boxes_they_stand_for() {
        // Coordinates of every scale, near zero and far from it, with children that are
        // points, slabs and boxes: each dequantised box must hold its child's box, or a
        // ray could slip past a hit.
        let mut rng = SplitMix64::new(11);
        let mut checked = 0;
        for _ in 0..20_000 {
            let scale = [1e-30f32, 1e-6, 1.0, 1e3, 1e20, 3e38][rng.next_u64() as usize % 6];
            let centre = (rng.next_f32() - 0.5) * scale * 4.0;
            let v = |rng: &mut SplitMix64| {
                glam::Vec3::new(
                    (rng.next_f32() - 0.5) * scale,
                    (rng.next_f32() - 0.5) * scale,
                    (rng.next_f32() - 0.5) * scale,
                ) + centre
            };
            let mut wide = WideNode::<8>::empty();
            let mut boxes = Vec::new();
            for s in 0..8 {
                if rng.next_u64().is_multiple_of(5) {
                    continue;
                }
                let a = v(&mut rng);
                let b = if rng.next_u64().is_multiple_of(4) {
                    a
                } else {
                    v(&mut rng)
                };
                let b = Aabb::new(a.min(b), a.max(b));
                if !(b.min.is_finite() && b.max.is_finite()) {
                    continue;
                }
                wide.set_bounds(s, b);
                wide.child[s] = s as u32 + 1;
                boxes.push((s, b));
            }
            let q = QuantizedNode::from_wide(&wide).expect("small counts");
            let back = q.dequantized();
            for (s, b) in &boxes {
                assert!(
                    back.bounds(*s).contains(b),
                    "slot {s}: {b:?} not inside {:?}",
                    back.bounds(*s)
                );
                checked += 1;
            }
            for s in 0..8 {
                assert_eq!(
                    q.used >> s & 1 != 0,
                    wide.child[s] != EMPTY,
                    "slot {s}'s use"
                );
            }
        }
        assert!(checked > 50_000, "{checked}");
    }

    #[test]
    fn validation_finds_a_box_rounded_the_wrong_way() {
        let mut rng = SplitMix64::new(3);
        let tris: Vec<crate::Triangle> = (0..500)
            .map(|_| {
                let p = |rng: &mut SplitMix64| {
                    glam::Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32())
                };
                let a = p(&mut rng) * 10.0;
                crate::Triangle::new(a, a + p(&mut rng), a + p(&mut rng))
            })
            .collect();
        let mesh = crate::TriangleMesh::new(tris);
        let bvh = crate::Bvh::build_primitives(&mesh, &crate::BuildOptions::default()).unwrap();
        let float =
            WideBvh::<8, TriangleBlocks>::over_triangles(&bvh, &mesh.triangles, Isa::Scalar);
        let mut q = QuantizedBvh8::new(float.clone()).unwrap();
        assert_eq!(q.validate_against(&float), Ok(()));
        // Half the bytes a node, the same leaves.
        assert_eq!(float.bytes() - q.bytes(), 128 * q.nodes.len());
        // A max plane one step lower than rounding up gave: the box no longer holds the
        // child's.
        let slot = (0..8).find(|&s| q.nodes[0].used >> s & 1 != 0).unwrap();
        q.nodes[0].q[3][slot] -= 1;
        assert_eq!(
            q.validate_against(&float),
            Err(WideValidationError::NotEnclosed { node: 0, slot })
        );
    }

    #[test]
    fn quantised_boxes_are_tight_where_the_scale_allows() {
        // A child filling half the node on each axis: its bytes are about 128 apart, so the
        // box is at most two steps (1 / 127 of the node) larger than the child's.
        let mut wide = WideNode::<8>::empty();
        let whole = Aabb::new(glam::Vec3::ZERO, glam::Vec3::splat(10.0));
        let half = Aabb::new(glam::Vec3::splat(2.5), glam::Vec3::splat(7.5));
        wide.set_bounds(0, whole);
        wide.set_bounds(1, half);
        wide.child = [1, 2, EMPTY, EMPTY, EMPTY, EMPTY, EMPTY, EMPTY];
        let back = QuantizedNode::from_wide(&wide).unwrap().dequantized();
        let b = back.bounds(1);
        assert!(b.contains(&half));
        let grown = (b.extent() - half.extent()).max_element();
        assert!(grown <= 2.0 * 10.0 / 127.0, "grown by {grown}");
    }
}
