//! Wide trees: 4 or 8 children a node, made by collapsing any builder's binary tree, their
//! child boxes tested together in SIMD lanes chosen at run time ([`Isa`]), over a leaf-ordered
//! copy of the primitives. Answers are exactly those of the binary tree and brute force: the
//! box test is conservative as the scalar one is (it never culls a box that holds a hit), and
//! the primitives are tested by the same code.

mod collapse;
mod lanes;
mod leaves;
mod nearest;
mod node;
mod packet;
mod refit;
mod traverse;

pub use leaves::{Indexed, Leaves, TriangleBlocks};
pub use node::WideNode;
use node::LEAF;
pub use packet::PACKET_SIZES;
use rayon::prelude::*;

use crate::primitives::Permute;
use crate::{
    Aabb, Bvh, Hit, LeafOrdered, PreparedRay, Primitives, Query, SahCosts, TraversalStats, Triangle,
};
use lanes::Scalar;
use traverse::traverse;

/// Primitives a wide tree indexes at most: a leaf slot index must leave the top bit free.
pub(crate) const MAX_PRIMITIVES: usize = LEAF as usize;

/// The instruction set a wide tree's node test runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Isa {
    /// One lane at a time: the reference the SIMD paths are tested against.
    Scalar,
    /// SSE4.1, 4 lanes (BVH4).
    Sse,
    /// AVX2 with FMA (which every AVX2 processor has), 8 lanes (BVH8).
    Avx2,
    /// AVX-512 (F and VL), 8 lanes (BVH8): the AVX2 code with 32 vector registers instead
    /// of 16, so the ray's lanes stay in registers across the whole traversal.
    Avx512,
}

impl Isa {
    pub const ALL: [Isa; 4] = [Isa::Scalar, Isa::Sse, Isa::Avx2, Isa::Avx512];

    pub fn name(self) -> &'static str {
        match self {
            Isa::Scalar => "scalar",
            Isa::Sse => "sse",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }

    /// Whether this machine runs it.
    pub fn available(self) -> bool {
        match self {
            Isa::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Sse => std::arch::is_x86_feature_detected!("sse4.1"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                    && std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512vl")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The lanes a node of `width` children is tested with on this ISA: SSE tests 4 at a
    /// time, AVX2 and AVX-512 8. A width with no such path (8 wide on SSE, 4 wide on AVX2 or
    /// AVX-512) uses the ISA below it that fits, so every width runs everywhere.
    pub fn for_width(self, width: usize) -> Isa {
        match (self, width) {
            (Isa::Avx2 | Isa::Avx512, 4) => Isa::Sse,
            (Isa::Sse, 8) => Isa::Scalar,
            (isa, _) => isa,
        }
    }

    /// The ISA to run: `ARBOR_ISA` (`scalar`, `sse`, `avx2`, `avx512`) if set, else the best this
    /// machine has. A forced ISA the machine lacks, or an unknown name, is an error.
    pub fn from_env() -> Result<Isa, String> {
        match std::env::var("ARBOR_ISA") {
            Ok(name) if !name.is_empty() => {
                let isa: Isa = name.parse()?;
                if isa.available() {
                    Ok(isa)
                } else {
                    Err(format!(
                        "ARBOR_ISA={name}: this machine does not have {name}; it has {}",
                        Isa::ALL
                            .iter()
                            .filter(|i| i.available())
                            .map(|i| i.name())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ))
                }
            }
            _ => Ok(Isa::best()),
        }
    }

    /// The best ISA this machine has.
    pub fn best() -> Isa {
        *Isa::ALL
            .iter()
            .rev()
            .find(|i| i.available())
            .expect("scalar is always available")
    }
}

crate::named_enum!(Isa, "ISA");

/// An N-wide tree whose leaves hold `V`: [`Indexed`] primitives of any kind, or
/// [`TriangleBlocks`] tested four at a time.
#[derive(Clone, Debug)]
pub struct WideBvh<const N: usize, V> {
    nodes: Vec<WideNode<N>>,
    leaves: V,
    isa: Isa,
    /// The most stack entries a query can need (see [`WideBvh::stack_need`]).
    stack_need: usize,
}

/// Why a wide tree is broken, as [`WideBvh::validate`] finds it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WideValidationError {
    #[error("wide node {node} refers to child {child}, outside the {len} nodes")]
    ChildOutOfRange {
        node: usize,
        child: usize,
        len: usize,
    },
    #[error("wide node {0} is reached twice, or its child comes before it")]
    BadOrder(usize),
    #[error("{reached} of {len} wide nodes are reachable from the root")]
    Unreachable { reached: usize, len: usize },
    #[error("primitive {0} is in no leaf, in two, or out of range")]
    SlotCoverage(usize),
    #[error("the box of wide node {node}, slot {slot}, does not enclose what it holds")]
    NotEnclosed { node: usize, slot: usize },
}

impl<const N: usize, P: Permute + Send + Sync> WideBvh<N, Indexed<P>> {
    /// Collapse `bvh` (built over `prims`) into N-wide nodes over a leaf-ordered copy of
    /// `prims`, traversed on `isa` (lowered to one that fits the width, see
    /// [`Isa::for_width`]).
    pub fn new(bvh: &Bvh, prims: &P, isa: Isa) -> Self {
        let (copy, position) = prims.permuted(&bvh.order);
        let mut ids = vec![0u32; position.len()];
        for (&original, &at) in bvh.order.iter().zip(&position) {
            ids[at as usize] = original;
        }
        let leaves = Indexed {
            order: position,
            prims: LeafOrdered::from_parts(copy, ids),
        };
        // Primitives of any kind are tested one at a time: merging saves nothing.
        Self::with_leaves(collapse::collapse::<N>(bvh, PRIMITIVE_COSTS), leaves, isa)
    }
}

/// Primitives of any kind, tested one at a time: the SAH's costs of 1 a node and 1 a
/// primitive, and only the builder's leaves (merging saves nothing).
const PRIMITIVE_COSTS: collapse::CollapseCosts = collapse::CollapseCosts {
    node: 1.0,
    leaf: |count| count as f64,
    merge: 1,
};

/// Triangle blocks: a leaf costs per block of four, one block 0.3 of a node's box test, and
/// subtrees of up to 16 triangles (four blocks) may become one leaf. One block of four costs
/// about as much as one triangle (its lanes run together), so leaves are filled where that
/// saves boxes. Chosen by a sweep (bunny, Sibenik, conference; bvh8, 1 thread, best of 3 to
/// 4 interleaved runs): block costs 0.1 to 1 and merges of 8 to 16 all traced faster than
/// the greedy collapse, by 3 to 18 %, within this machine's noise of each other; 0.3 with 16
/// also cut bytes a triangle from 61.5 to 64.0 (greedy) to 53.2 to 55.8 on the shared
/// scenes, as it makes fewer, fuller leaves.
const BLOCK_COSTS: collapse::CollapseCosts = collapse::CollapseCosts {
    node: 1.0,
    leaf: |count| 0.3 * count.div_ceil(4) as f64,
    merge: 16,
};

impl<const N: usize> WideBvh<N, TriangleBlocks> {
    /// Collapse `bvh` (built over `triangles`) into N-wide nodes whose leaves hold the
    /// triangles in blocks of four, tested in SIMD lanes on `isa`.
    pub fn over_triangles(bvh: &Bvh, triangles: &[Triangle], isa: Isa) -> Self {
        let mut nodes = collapse::collapse::<N>(bvh, BLOCK_COSTS);
        let mut leaves = Vec::new();
        for node in &nodes {
            for s in 0..N {
                if node.is_leaf_slot(s) {
                    let first = (node.child[s] & !LEAF) as usize;
                    leaves.push(first..first + node.count[s] as usize);
                }
            }
        }
        let (blocks, first) = TriangleBlocks::from_leaves(&leaves, &bvh.order, triangles);
        let mut first = first.into_iter();
        for node in &mut nodes {
            for s in 0..N {
                if node.is_leaf_slot(s) {
                    node.child[s] = LEAF | first.next().expect("one first block a leaf");
                }
            }
        }
        Self::with_leaves(nodes, blocks, isa)
    }
}

impl<const N: usize, V: Leaves> WideBvh<N, V> {
    fn with_leaves(mut nodes: Vec<WideNode<N>>, leaves: V, isa: Isa) -> Self {
        const { assert!(N == 4 || N == 8, "wide trees are 4 or 8 wide") };
        nodes
            .par_iter_mut()
            .with_min_len(1024)
            .for_each(WideNode::order_slots_by_area);
        let mut t = Self {
            nodes,
            leaves,
            isa: isa.for_width(N),
            stack_need: 0,
        };
        t.stack_need = t.deepest_stack();
        t
    }

    /// Bytes of the nodes and the leaves' primitives.
    pub fn bytes(&self) -> usize {
        std::mem::size_of_val(&self.nodes[..]) + self.leaves.bytes()
    }

    pub fn nodes(&self) -> &[WideNode<N>] {
        &self.nodes
    }

    /// The ISA its queries run on.
    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// The same tree on another ISA (lowered to one that fits the width).
    pub fn with_isa(mut self, isa: Isa) -> Self {
        self.isa = isa.for_width(N);
        self
    }

    /// The SAH cost, as [`Bvh::sah_cost`] defines it, with one traversal step per wide node.
    pub fn sah_cost(&self, costs: SahCosts) -> f64 {
        collapse::sah_cost(&self.nodes, costs)
    }

    /// The most stack entries any query can hold: over root-to-leaf paths, the sum of each
    /// node's children less one.
    pub fn stack_need(&self) -> usize {
        self.stack_need
    }

    fn deepest_stack(&self) -> usize {
        let mut deepest = 0;
        let mut todo = Vec::new();
        if !self.nodes.is_empty() {
            todo.push((0usize, 0usize));
        }
        while let Some((n, depth)) = todo.pop() {
            let node = &self.nodes[n];
            let here = depth + node.slots().count().saturating_sub(1);
            deepest = deepest.max(here);
            for s in node.slots().filter(|&s| !node.is_leaf_slot(s)) {
                todo.push((node.child[s] as usize, here));
            }
        }
        deepest
    }

    /// Check the invariants queries rely on, given the boxes of the primitives the tree was
    /// built over (in the caller's order): every node is reached once and stored after its
    /// parent, every primitive is in exactly one leaf, every child box encloses its
    /// children's boxes or its primitives' boxes.
    ///
    /// Collapsed from a tree with spatial splits (its leaves hold more references than there
    /// are primitives), a primitive may be in several leaves (and twice in one, where the
    /// collapse merged a subtree that held two of its pieces: harmless, the second test finds
    /// what the first did), and a slot's box need only meet the boxes of its primitives (it
    /// encloses their pieces), as [`Bvh::validate`] checks.
    pub fn validate(&self, boxes: &[Aabb]) -> Result<(), WideValidationError> {
        let len = self.nodes.len();
        let references: usize = self
            .nodes
            .iter()
            .flat_map(|n| {
                n.slots()
                    .filter(|&s| n.is_leaf_slot(s))
                    .map(|s| n.count[s] as usize)
            })
            .sum();
        let spatial = references > boxes.len();
        let mut reached = vec![false; len];
        let mut covered = vec![false; boxes.len()];
        let mut todo = if len > 0 { vec![0usize] } else { Vec::new() };
        let mut n_reached = 0;
        while let Some(n) = todo.pop() {
            if std::mem::replace(&mut reached[n], true) {
                return Err(WideValidationError::BadOrder(n));
            }
            n_reached += 1;
            let node = &self.nodes[n];
            for s in node.slots() {
                let b = node.bounds(s);
                if node.is_leaf_slot(s) {
                    for id in self.leaves.ids(node.child[s] & !LEAF, node.count[s]) {
                        match covered.get_mut(id as usize) {
                            Some(c) if !*c || spatial => *c = true,
                            _ => return Err(WideValidationError::SlotCoverage(id as usize)),
                        }
                        let prim = &boxes[id as usize];
                        let holds = if spatial {
                            !b.intersection(prim).is_empty()
                        } else {
                            b.contains(prim)
                        };
                        if !holds {
                            return Err(WideValidationError::NotEnclosed { node: n, slot: s });
                        }
                    }
                } else {
                    let c = node.child[s] as usize;
                    if c >= len {
                        return Err(WideValidationError::ChildOutOfRange {
                            node: n,
                            child: c,
                            len,
                        });
                    }
                    if c <= n {
                        return Err(WideValidationError::BadOrder(c));
                    }
                    let kid = &self.nodes[c];
                    let inside = kid.slots().fold(Aabb::EMPTY, |u, k| u.union(kid.bounds(k)));
                    if !b.contains(&inside) {
                        return Err(WideValidationError::NotEnclosed { node: n, slot: s });
                    }
                    todo.push(c);
                }
            }
        }
        if n_reached != len {
            return Err(WideValidationError::Unreachable {
                reached: n_reached,
                len,
            });
        }
        if let Some(slot) = covered.iter().position(|c| !c) {
            return Err(WideValidationError::SlotCoverage(slot));
        }
        Ok(())
    }

    /// The query on the chosen lanes (N for nodes, 4 for triangle blocks), counted or not.
    #[inline(always)]
    fn run<L: lanes::Lanes<N>, T: lanes::Lanes<4>, const ANY: bool>(
        &self,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        match stats {
            Some(s) => traverse::<N, L, T, V, ANY, true>(&self.nodes, &self.leaves, ray, hit, s),
            None => traverse::<N, L, T, V, ANY, false>(
                &self.nodes,
                &self.leaves,
                ray,
                hit,
                &mut TraversalStats::default(),
            ),
        }
    }
}

impl<const N: usize, V: Leaves> WideBvh<N, V> {
    /// [`WideBvh::run`] for a run of rays, answers into `out` (closest hits, or with `ANY`
    /// whether any: `Answer` is `Option<Hit>` or `bool`).
    #[inline(always)]
    fn run_many<L: lanes::Lanes<N>, T: lanes::Lanes<4>, const ANY: bool, A>(
        &self,
        rays: &[crate::Ray],
        out: &mut [A],
        answer: impl Fn(&PreparedRay, Option<Hit>) -> A,
        none: A,
    ) where
        A: Copy,
    {
        let out_at = out.as_ptr();
        for (i, (ray, o)) in rays.iter().zip(out).enumerate() {
            crate::prefetch::rays_ahead(rays, out_at, i);
            *o = match PreparedRay::new(ray) {
                Some(r) => {
                    let mut hit = r.no_hit();
                    let found = traverse::<N, L, T, V, ANY, false>(
                        &self.nodes,
                        &self.leaves,
                        &r,
                        &mut hit,
                        &mut TraversalStats::default(),
                    );
                    answer(&r, found.then_some(hit))
                }
                None => none,
            };
        }
    }
}

impl<const N: usize, V: Leaves> WideBvh<N, V> {
    /// A run of rays on the chosen lanes, answers into `closest` (closest hits) and `any`
    /// (whether any), each where given.
    #[inline(always)]
    fn answer_run<L: lanes::Lanes<N>, T: lanes::Lanes<4>>(
        &self,
        rays: &[crate::Ray],
        closest: Option<&mut [Option<Hit>]>,
        any: Option<&mut [bool]>,
    ) {
        if let Some(out) = closest {
            self.run_many::<L, T, false, _>(rays, out, closest_answer, None);
        }
        if let Some(out) = any {
            self.run_many::<L, T, true, _>(rays, out, any_answer, false);
        }
    }
}

impl<const N: usize, V: Leaves> WideBvh<N, V> {
    /// Up to K rays as one packet ([`packet`]): the rays that share the first valid ray's
    /// octant and axes go together, any others alone (as do they all when only one shares
    /// them). Leaves each ray's hit, in its own units, in `hits`; returns the mask of the
    /// rays that hit.
    #[inline(always)]
    fn packet<
        L: lanes::Lanes<N>,
        P: lanes::Lanes<K>,
        T: lanes::Lanes<4>,
        const K: usize,
        const ANY: bool,
    >(
        &self,
        rays: &[crate::Ray],
        hits: &mut [Hit; K],
    ) -> u32 {
        let prepared = packet::Prepared::new();
        let p = &packet::Packet::<P, K>::gather(rays, &prepared);
        for (h, &tmax) in hits.iter_mut().zip(&p.tmax_of) {
            *h = Hit::none(tmax);
        }
        let mut found = 0;
        let mut alone = p.valid;
        if p.lanes.count_ones() > 1 {
            found |= packet::traverse_packet::<N, K, L, P, T, V, ANY>(
                &self.nodes,
                &self.leaves,
                p,
                hits,
            );
            alone &= !p.lanes;
        }
        while alone != 0 {
            let i = alone.trailing_zeros() as usize;
            alone &= alone - 1;
            let r = PreparedRay::new(&rays[i]).expect("a valid ray");
            let mut hit = r.no_hit();
            if traverse::<N, L, T, V, ANY, false>(
                &self.nodes,
                &self.leaves,
                &r,
                &mut hit,
                &mut TraversalStats::default(),
            ) {
                hits[i] = r.to_ray_units(hit);
                found |= 1 << i;
            }
        }
        found
    }

    /// A run of rays in packets of K consecutive rays, answers into `closest` and `any`,
    /// each where given: the answers of [`WideBvh::answer_run`], bit for bit.
    #[inline(always)]
    fn packet_run<L: lanes::Lanes<N>, P: lanes::Lanes<K>, T: lanes::Lanes<4>, const K: usize>(
        &self,
        rays: &[crate::Ray],
        closest: Option<&mut [Option<Hit>]>,
        any: Option<&mut [bool]>,
    ) {
        let mut hits = [Hit::none(0.0); K];
        if let Some(out) = closest {
            for (rays, out) in rays.chunks(K).zip(out.chunks_mut(K)) {
                let found = self.packet::<L, P, T, K, false>(rays, &mut hits);
                for (i, o) in out.iter_mut().enumerate() {
                    *o = (found >> i & 1 != 0).then_some(hits[i]);
                }
            }
        }
        if let Some(out) = any {
            for (rays, out) in rays.chunks(K).zip(out.chunks_mut(K)) {
                let found = self.packet::<L, P, T, K, true>(rays, &mut hits);
                for (i, o) in out.iter_mut().enumerate() {
                    *o = found >> i & 1 != 0;
                }
            }
        }
    }
}

/// The answers of a run: the closest hit in the units of the ray given, or whether any.
fn closest_answer(r: &PreparedRay, hit: Option<Hit>) -> Option<Hit> {
    hit.map(|h| r.to_ray_units(h))
}

fn any_answer(_: &PreparedRay, hit: Option<Hit>) -> bool {
    hit.is_some()
}

/// The SIMD entry points: one function per (width, ISA), compiled with that ISA enabled, so
/// the generic traversal inlined into it uses the ISA's instructions.
#[cfg(target_arch = "x86_64")]
mod simd {
    use super::lanes::{Avx2, Avx2Pair, Avx512, Sse};
    use super::*;

    /// # Safety
    /// The machine must have SSE4.1 ([`Isa::available`]).
    #[target_feature(enable = "sse4.1")]
    pub(super) unsafe fn sse<V: Leaves, const ANY: bool>(
        t: &WideBvh<4, V>,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        t.run::<Sse, Sse, ANY>(ray, hit, stats)
    }

    /// # Safety
    /// The machine must have AVX2 ([`Isa::available`]).
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn avx2<V: Leaves, const ANY: bool>(
        t: &WideBvh<8, V>,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        t.run::<Avx2, Sse, ANY>(ray, hit, stats)
    }

    /// Runs of rays, as above: (ISA, width) -> function, for closest and any hits.
    macro_rules! many {
        ($name:ident, $feature:literal, $n:literal, $l:ty, $t:ty) => {
            /// # Safety
            /// The machine must have the ISA of the target features ([`Isa::available`]).
            #[target_feature(enable = $feature)]
            pub(super) unsafe fn $name<V: Leaves>(
                t: &WideBvh<$n, V>,
                rays: &[crate::Ray],
                closest: Option<&mut [Option<Hit>]>,
                any: Option<&mut [bool]>,
            ) {
                t.answer_run::<$l, $t>(rays, closest, any)
            }
        };
    }
    many!(sse_many, "sse4.1", 4, Sse, Sse);
    many!(avx2_many, "avx2,fma", 8, Avx2, Sse);
    many!(avx512_many, "avx2,fma,avx512f,avx512vl", 8, Avx2, Sse);

    /// Runs of rays in packets: (ISA, width, packet lanes) -> function.
    macro_rules! packets {
        ($name:ident, $feature:literal, $n:literal, $l:ty, $p:ty, $t:ty, $k:literal) => {
            /// # Safety
            /// The machine must have the ISA of the target features ([`Isa::available`]).
            #[target_feature(enable = $feature)]
            pub(super) unsafe fn $name<V: Leaves>(
                t: &WideBvh<$n, V>,
                rays: &[crate::Ray],
                closest: Option<&mut [Option<Hit>]>,
                any: Option<&mut [bool]>,
            ) {
                t.packet_run::<$l, $p, $t, $k>(rays, closest, any)
            }
        };
    }
    // Packets of 8 run on AVX2's lanes on AVX-512 machines too (the same lanes; one copy of
    // the code fewer to compile), and 4-wide trees trace packets in the scalar lanes.
    packets!(avx2_p8, "avx2,fma", 8, Avx2, Avx2, Sse, 8);
    packets!(avx2_p16, "avx2,fma", 8, Avx2, Avx2Pair, Sse, 16);
    packets!(
        avx512_p16,
        "avx2,fma,avx512f,avx512vl",
        8,
        Avx2,
        Avx512,
        Sse,
        16
    );

    /// # Safety
    /// The machine must have AVX2, AVX-512F and AVX-512VL ([`Isa::available`]).
    #[target_feature(enable = "avx2,fma,avx512f,avx512vl")]
    pub(super) unsafe fn avx512<V: Leaves, const ANY: bool>(
        t: &WideBvh<8, V>,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        t.run::<Avx2, Sse, ANY>(ray, hit, stats)
    }
}

impl<V: Leaves> WideBvh<4, V> {
    /// Runs of rays in packets of `k` (8 or 16; any other size traces single rays).
    fn packets(
        &self,
        rays: &[crate::Ray],
        closest: Option<&mut [Option<Hit>]>,
        any: Option<&mut [bool]>,
        k: usize,
    ) {
        match (self.isa, k) {
            (_, 8) => self.packet_run::<Scalar<4>, Scalar<8>, Scalar<4>, 8>(rays, closest, any),
            (_, 16) => self.packet_run::<Scalar<4>, Scalar<16>, Scalar<4>, 16>(rays, closest, any),
            _ => self.many(rays, closest, any),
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
            Isa::Sse => unsafe { simd::sse_many(self, rays, closest, any) },
            _ => self.answer_run::<Scalar<4>, Scalar<4>>(rays, closest, any),
        }
    }

    #[inline]
    fn query<const ANY: bool>(
        &self,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        match self.isa {
            // SAFETY: `isa` is SSE only when the machine has it (`Isa::from_env` checks it
            // and `for_width` never raises an ISA).
            #[cfg(target_arch = "x86_64")]
            Isa::Sse => unsafe { simd::sse::<V, ANY>(self, ray, hit, stats) },
            _ => self.run::<Scalar<4>, Scalar<4>, ANY>(ray, hit, stats),
        }
    }
}

impl<V: Leaves> WideBvh<8, V> {
    /// Runs of rays in packets of `k` (8 or 16; any other size traces single rays).
    fn packets(
        &self,
        rays: &[crate::Ray],
        closest: Option<&mut [Option<Hit>]>,
        any: Option<&mut [bool]>,
        k: usize,
    ) {
        match (self.isa, k) {
            // SAFETY: as in `query`.
            #[cfg(target_arch = "x86_64")]
            (Isa::Avx2 | Isa::Avx512, 8) => unsafe { simd::avx2_p8(self, rays, closest, any) },
            #[cfg(target_arch = "x86_64")]
            (Isa::Avx2, 16) => unsafe { simd::avx2_p16(self, rays, closest, any) },
            #[cfg(target_arch = "x86_64")]
            (Isa::Avx512, 16) => unsafe { simd::avx512_p16(self, rays, closest, any) },
            (_, 8) => self.packet_run::<Scalar<8>, Scalar<8>, Scalar<4>, 8>(rays, closest, any),
            (_, 16) => self.packet_run::<Scalar<8>, Scalar<16>, Scalar<4>, 16>(rays, closest, any),
            _ => self.many(rays, closest, any),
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
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { simd::avx512_many(self, rays, closest, any) },
            _ => self.answer_run::<Scalar<8>, Scalar<4>>(rays, closest, any),
        }
    }

    #[inline]
    fn query<const ANY: bool>(
        &self,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        match self.isa {
            // SAFETY: as for SSE above, with AVX2.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { simd::avx2::<V, ANY>(self, ray, hit, stats) },
            // SAFETY: as for SSE above, with AVX2, AVX-512F and AVX-512VL.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { simd::avx512::<V, ANY>(self, ray, hit, stats) },
            _ => self.run::<Scalar<8>, Scalar<4>, ANY>(ray, hit, stats),
        }
    }
}

macro_rules! wide_query {
    ($n:literal) => {
        /// Answers from the tree's own copy of the primitives; the set passed is not read.
        impl<V: Leaves, Q: Primitives + ?Sized> Query<Q> for WideBvh<$n, V> {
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

            #[inline(never)]
            fn closest_hits_packed_into(
                &self,
                _prims: &Q,
                rays: &[crate::Ray],
                out: &mut [Option<Hit>],
                packet: usize,
            ) {
                self.packets(rays, Some(out), None, packet)
            }

            #[inline(never)]
            fn any_hits_packed_into(
                &self,
                _prims: &Q,
                rays: &[crate::Ray],
                out: &mut [bool],
                packet: usize,
            ) {
                self.packets(rays, None, Some(out), packet)
            }
        }
    };
}

wide_query!(4);
wide_query!(8);
