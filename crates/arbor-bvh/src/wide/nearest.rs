//! Closest points over a wide tree of triangle blocks: branch and bound as over the binary
//! tree ([`crate::Bvh::closest_point`]), with the work that decides nothing done in single
//! precision, four or eight at a time.
//!
//! A node's children's box distances are computed four at a time in SSE registers (the
//! x86-64 baseline; lane by lane elsewhere), or all eight in an AVX register where the tree's
//! ISA has AVX2, and pushed farthest first, so the nearest is visited next. A leaf's
//! triangles get single-precision lower bounds on their distance, a block of four at once
//! (two blocks with AVX2: the same operations on each lane, so the same bounds) and without
//! branches: first their boxes', then, where one could beat the
//! best, the distance to the triangle's plane where the point projects inside it, else to the
//! nearest of its three edges. Only triangles whose bound could beat the best so far (with
//! a margin far above single precision's rounding) become candidates, and only the candidates
//! still within reach at the end get the exact double-precision answer of
//! [`Triangle::closest_point`], from the caller's own triangles, so the answer is brute
//! force's exactly: the same triangle (the lower index at equal distances), point and
//! distance. A candidate's estimate, widened by ten times the margins, bounds the search
//! meanwhile as an exact distance would. On the bunny from 1.2 times its box, a point has
//! about ten candidates, and the exact test runs about 40 % fewer times than when each
//! candidate was tested as found (the rest are ties: a point nearest to a vertex is as near
//! to every triangle around it).
//!
//! [`Triangle::closest_point`]: crate::Triangle::closest_point

use glam::Vec3;

use super::lanes::Lanes;
use super::leaves::TriangleBlock;
use super::node::{EMPTY, LEAF};
use super::{Isa, TriangleBlocks, WideBvh};
use crate::query::nearest::{limit_of, Best};
use crate::query::{
    closest_points_by, BatchError, BatchOptions, Batched, ClosestPointTree, ClosestPoints, PointHit,
};
use crate::TriangleMesh;

/// Candidates a query holds before it tests them exactly (a point has about two).
const CANDIDATES: usize = 16;

/// The relative margin on squared distances that single-precision bounds get: rounding is
/// about 1e-7 relative; this is a thousand times that.
const REL_MARGIN: f64 = 1e-4;

/// The margin on distances for rounding relative to the size of the coordinates (an `f32`
/// difference of nearly equal coordinates is exact to about 6e-8 of their magnitude).
const ABS_MARGIN: f64 = 1e-5;

impl<const N: usize> WideBvh<N, TriangleBlocks> {
    /// The point of `mesh` (the triangles this tree was built over) nearest to `p`, within
    /// `max_distance`: the same answer as [`crate::Bvh::closest_point`] and brute force.
    pub fn closest_point(
        &self,
        mesh: &TriangleMesh,
        p: Vec3,
        max_distance: f32,
    ) -> Option<PointHit> {
        self.closest_point_hinted(mesh, p, max_distance, None)
    }

    /// [`WideBvh::closest_point`], starting from the distance to triangle `hint` (a guess:
    /// the answer of a nearby point), so that the search prunes from its first step. The
    /// answer is the same whatever the hint.
    pub fn closest_point_hinted(
        &self,
        mesh: &TriangleMesh,
        p: Vec3,
        max_distance: f32,
        hint: Option<u32>,
    ) -> Option<PointHit> {
        // Eight lanes where the tree's ISA has them (checked again here, as a tree can be
        // given any ISA; the check is a cached load).
        #[cfg(target_arch = "x86_64")]
        if matches!(self.isa, Isa::Avx2 | Isa::Avx512)
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the machine has AVX2 and FMA, just checked.
            return unsafe { self.search_avx2(mesh, p, max_distance, hint) };
        }
        self.search::<Four, 4>(mesh, p, max_distance, hint)
    }

    /// [`WideBvh::closest_point_hinted`] with the leaves' bounds eight lanes (two blocks) at a
    /// time.
    ///
    /// # Safety
    /// The machine must have AVX2 and FMA (the eight-lane type's contract; these bounds
    /// fuse nothing).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn search_avx2(
        &self,
        mesh: &TriangleMesh,
        p: Vec3,
        max_distance: f32,
        hint: Option<u32>,
    ) -> Option<PointHit> {
        self.search::<super::lanes::Avx2, 8>(mesh, p, max_distance, hint)
    }

    /// The search, its leaves' bounds in `K` lanes of `W` (one block of four triangles at a
    /// time, or two).
    #[inline(always)]
    fn search<W: Wide<K>, const K: usize>(
        &self,
        mesh: &TriangleMesh,
        p: Vec3,
        max_distance: f32,
        hint: Option<u32>,
    ) -> Option<PointHit> {
        let limit = limit_of(p, max_distance)?;
        if self.nodes.is_empty() {
            return None;
        }
        let q = p.as_dvec3();
        // Coordinates' magnitude, for the absolute margin: the point's and the root's boxes'.
        let root = &self.nodes[0];
        let mut scale = p.abs().max_element();
        for axis in 0..3 {
            for s in 0..N {
                if root.child[s] != EMPTY {
                    scale = scale
                        .max(root.min[axis][s].abs())
                        .max(root.max[axis][s].abs());
                }
            }
        }
        let abs2 = (ABS_MARGIN * scale as f64).powi(2);
        let mut best: Option<Best> = None;
        if let Some(h) = hint.filter(|&h| (h as usize) < mesh.triangles.len()) {
            Best::offer(&mut best, limit, mesh.closest_point(h, q), h);
        }
        // Triangles whose single-precision distance could beat the best, tested exactly
        // later: the nearest of them is the answer or ties it, and most are beaten before
        // the end, so testing each when found (about six a point on the bunny) did work that
        // the next one undid. Each one's estimate with the margins is an upper bound on its
        // exact distance, so the smallest (`estimate`) bounds the search as the best exact
        // distance does. The estimate's margins are ten times the bounds' (relative and
        // absolute), so it stays an upper bound where rounding stretches the margins.
        let estimate_abs2 = 100.0 * abs2;
        let mut candidates = [(0f32, 0u32); CANDIDATES];
        let mut waiting = 0;
        let mut estimate = f64::INFINITY;
        let bound = |best: &Option<Best>, estimate: f64| {
            let exact = best.map_or(limit, |b| b.c.distance_squared) * (1.0 + REL_MARGIN) + abs2;
            if estimate < exact {
                estimate
            } else {
                exact
            }
        };
        // The exact test of the candidates still within the bound.
        let settle = |best: &mut Option<Best>, candidates: &[(f32, u32)], estimate: f64| {
            for &(lb, id) in candidates {
                if lb as f64 <= bound(best, estimate) {
                    Best::offer(best, limit, mesh.closest_point(id, q), id);
                }
            }
        };
        let pf = [p.x, p.y, p.z];
        // (child, count, squared distance): an inner node (count 0) or a leaf's blocks.
        let mut stack: Vec<(u32, u32, f32)> = Vec::with_capacity(self.stack_need() + N);
        stack.push((0, 0, 0.0));
        while let Some((child, count, d2)) = stack.pop() {
            if d2 as f64 > bound(&best, estimate) {
                continue;
            }
            if count > 0 {
                let first = (child & !LEAF) as usize;
                let blocks = &self.leaves.blocks[first..first + count.div_ceil(4) as usize];
                // The bound, kept up to date as the leaf's lanes change it.
                let mut b64 = bound(&best, estimate);
                for (k, chunk) in blocks.chunks(W::BLOCKS).enumerate() {
                    let lanes = (count as usize - K * k).min(K);
                    // Rounded up (by at least an ulp), so the lanes kept include every one
                    // within `b64`.
                    let up = (b64 as f32) * (1.0 + f32::EPSILON);
                    let Some((lower, kept)) = lower_bounds::<W, K>(chunk, pf, up) else {
                        continue;
                    };
                    let mut kept = kept & ((1 << lanes) - 1);
                    while kept != 0 {
                        let lane = kept.trailing_zeros() as usize;
                        kept &= kept - 1;
                        let (lb, id) = (lower[lane], chunk[lane / 4].id[lane % 4]);
                        if !lb.is_finite() {
                            // NaN (a degenerate triangle's lane or a sliver's) and infinity
                            // (a bound beyond single precision, at coordinates near 1e38):
                            // no estimate, so the exact test now.
                            Best::offer(&mut best, limit, mesh.closest_point(id, q), id);
                            b64 = bound(&best, estimate);
                        } else if lb as f64 <= b64 {
                            if waiting == CANDIDATES {
                                settle(&mut best, &candidates, estimate);
                                waiting = 0;
                            }
                            candidates[waiting] = (lb, id);
                            waiting += 1;
                            let upper = lb as f64 * (1.0 + 10.0 * REL_MARGIN) + estimate_abs2;
                            if upper < estimate {
                                estimate = upper;
                                b64 = bound(&best, estimate);
                            }
                        }
                    }
                }
                continue;
            }
            let node = &self.nodes[child as usize];
            let d = box_distances::<W, K, N>(node, pf);
            let b32 = bound(&best, estimate) as f32;
            // The children near enough, sorted by insertion (at most N), pushed farthest
            // first.
            let mut near: [(f32, u32); N] = [(0.0, 0); N];
            let mut n = 0;
            for (s, &ds) in d.iter().enumerate() {
                if node.child[s] != EMPTY && ds <= b32 {
                    let mut at = n;
                    while at > 0 && near[at - 1].0 < ds {
                        near[at] = near[at - 1];
                        at -= 1;
                    }
                    near[at] = (ds, s as u32);
                    n += 1;
                }
            }
            for &(dist, s) in &near[..n] {
                stack.push((node.child[s as usize], node.count[s as usize], dist));
            }
        }
        settle(&mut best, &candidates[..waiting], estimate);
        Best::answer(best)
    }

    /// [`WideBvh::closest_point`] of many points, in parallel, answers in input order (visited
    /// in space order, each starting from its predecessor's answer).
    pub fn closest_points(
        &self,
        mesh: &TriangleMesh,
        points: &[Vec3],
        max_distance: f32,
        options: &BatchOptions,
    ) -> Result<Batched<Option<PointHit>>, BatchError> {
        closest_points_by(self, mesh, points, max_distance, options)
    }
}

impl<const N: usize> ClosestPointTree for WideBvh<N, TriangleBlocks> {
    fn closest_point_hinted(
        &self,
        mesh: &TriangleMesh,
        p: Vec3,
        max_distance: f32,
        hint: Option<u32>,
    ) -> Option<PointHit> {
        WideBvh::closest_point_hinted(self, mesh, p, max_distance, hint)
    }
}

/// The squared distances from `p` to a node's child boxes, four or eight children at a time
/// (an unused slot's empty box gives infinity or NaN, and is skipped by its `EMPTY` child).
#[inline(always)]
fn box_distances<W: Wide<K>, const K: usize, const N: usize>(
    node: &super::WideNode<N>,
    p: [f32; 3],
) -> [f32; N] {
    // In lanes of `W` where they divide the width (eight children in one AVX register), else
    // four at a time.
    if N.is_multiple_of(K) {
        in_lanes::<W, K, N>(node, p)
    } else {
        in_lanes::<Four, 4, N>(node, p)
    }
}

#[inline(always)]
fn in_lanes<W: Wide<K>, const K: usize, const N: usize>(
    node: &super::WideNode<N>,
    p: [f32; 3],
) -> [f32; N] {
    let mut out = [0f32; N];
    let zero = W::splat(0.0);
    for part in 0..N / K {
        let mut sum = zero;
        for (axis, &pa) in p.iter().enumerate() {
            let q = W::splat(pa);
            let (lo, hi) = (
                W::row(&node.min[axis][K * part..]),
                W::row(&node.max[axis][K * part..]),
            );
            let gap = max(max(lo - q, q - hi), zero);
            sum = sum + gap * gap;
        }
        let lanes: &mut [f32; K] = (&mut out[K * part..K * part + K])
            .try_into()
            .expect("K lanes");
        sum.store(lanes);
    }
    out
}

/// Four lanes of `f32`: on x86-64 one SSE register (SSE2 is part of the x86-64 baseline, so
/// no run-time dispatch is needed: written as plain loops the compiler left these scalar, at
/// 2.5 times the instructions of the whole binary-tree query); elsewhere lane by lane.
#[cfg(target_arch = "x86_64")]
type Four = super::lanes::Sse;
#[cfg(not(target_arch = "x86_64"))]
type Four = super::lanes::Scalar<4>;

/// Lanes of `f32` the leaves' bounds are computed in: [`Four`] (one block) or, with AVX2,
/// eight (two blocks, the second's triangles in the upper four lanes). Each lane's
/// operations are the same in both, so each lane's bound is the same.
trait Wide<const K: usize>:
    Lanes<K>
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
{
    /// Blocks of four triangles a value spans.
    const BLOCKS: usize = K / 4;
    /// Row `axis` of corner `c` of `blocks` (one or [`Wide::BLOCKS`]; with fewer, the
    /// missing lanes repeat the first block's).
    fn corners(blocks: &[TriangleBlock], c: usize, axis: usize) -> Self;
    /// The first `K` floats of `row` (which has at least that many).
    #[inline(always)]
    fn row(row: &[f32]) -> Self {
        Self::load(row[..K].try_into().expect("K floats"))
    }
    /// The lanes, in the first `K` of eight.
    #[inline(always)]
    fn store8(self) -> [f32; 8] {
        let mut out = [0f32; 8];
        self.store((&mut out[..K]).try_into().expect("at most eight lanes"));
        out
    }
}

impl Wide<4> for Four {
    #[inline(always)]
    fn corners(blocks: &[TriangleBlock], c: usize, axis: usize) -> Self {
        Four::load(&blocks[0].v[c][axis])
    }
}

#[cfg(target_arch = "x86_64")]
impl Wide<8> for super::lanes::Avx2 {
    #[inline(always)]
    fn corners(blocks: &[TriangleBlock], c: usize, axis: usize) -> Self {
        let first = &blocks[0].v[c][axis];
        let second = blocks.get(1).map_or(first, |b| &b.v[c][axis]);
        Self::load_halves(first, second)
    }
}

/// `minps(a, b)`: `a < b ? a : b`, so where a lane is NaN, `b`'s.
#[inline(always)]
fn min<W: Lanes<K>, const K: usize>(a: W, b: W) -> W {
    b.min_nan(a)
}

/// `maxps(a, b)`: `a > b ? a : b`.
#[inline(always)]
fn max<W: Lanes<K>, const K: usize>(a: W, b: W) -> W {
    b.max_nan(a)
}

/// Three rows of lanes: a vector per lane.
#[derive(Clone, Copy)]
struct V<F>([F; 3]);

impl<F> V<F>
where
    F: Copy + std::ops::Add<Output = F> + std::ops::Sub<Output = F> + std::ops::Mul<Output = F>,
{
    #[inline(always)]
    fn sub(self, o: V<F>) -> V<F> {
        V([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }

    #[inline(always)]
    fn dot(self, o: V<F>) -> F {
        self.0[0] * o.0[0] + self.0[1] * o.0[1] + self.0[2] * o.0[2]
    }

    #[inline(always)]
    fn cross(self, o: V<F>) -> V<F> {
        let ([x, y, z], [a, b, c]) = (self.0, o.0);
        V([y * c - z * b, z * a - x * c, x * b - y * a])
    }

    #[inline(always)]
    fn scale(self, t: F) -> V<F> {
        V([self.0[0] * t, self.0[1] * t, self.0[2] * t])
    }
}

/// Lower bounds on the squared distances from `p` to the triangles of `blocks` (one block, or
/// two with eight lanes), in single precision (before the margins): the squared distance to
/// the plane where `p` projects inside the triangle, else to the nearest edge. A lane whose
/// triangle is a sliver (its corners' cross product tiny beside its edges) or degenerate
/// (NaN corners) gets NaN, so the caller tests it exactly. With the mask of the lanes the
/// caller must look at (within `bound`, or NaN or infinite); `None` when there are none.
#[inline(always)]
fn lower_bounds<W: Wide<K>, const K: usize>(
    blocks: &[TriangleBlock],
    p: [f32; 3],
    bound: f32,
) -> Option<([f32; 8], u32)> {
    // Functions rather than closures, here and below: a closure is compiled without the
    // caller's target features, so with eight lanes its AVX operations became calls.
    #[inline(always)]
    fn corner<W: Wide<K>, const K: usize>(blocks: &[TriangleBlock], c: usize) -> V<W> {
        V([
            W::corners(blocks, c, 0),
            W::corners(blocks, c, 1),
            W::corners(blocks, c, 2),
        ])
    }
    let (a, b, c) = (
        corner::<W, K>(blocks, 0),
        corner::<W, K>(blocks, 1),
        corner::<W, K>(blocks, 2),
    );
    let p = V(p.map(W::splat));
    let zero = W::splat(0.0);
    // First the triangles' boxes, which cost a fifth as much: a block whose four boxes are
    // all beyond the bound is done (unless a lane is a degenerate triangle's NaN).
    let mut boxed = zero;
    for k in 0..3 {
        let (lo, hi) = (
            min(min(a.0[k], b.0[k]), c.0[k]),
            max(max(a.0[k], b.0[k]), c.0[k]),
        );
        let gap = max(max(lo - p.0[k], p.0[k] - hi), zero);
        boxed = boxed + gap * gap;
    }
    if boxed
        .le_lanes(W::splat(bound))
        .or_bits(a.0[0].nan_lanes())
        .sign_mask()
        == 0
    {
        return None;
    }
    let (ab, bc, ca) = (b.sub(a), c.sub(b), a.sub(c));
    let (ap, bp, cp) = (p.sub(a), p.sub(b), p.sub(c));
    let n = ab.cross(c.sub(a));
    let nn = n.dot(n);
    // Inside the prism over the triangle: p is on the inner side of all three edges.
    let inside = ab
        .cross(ap)
        .dot(n)
        .ge_lanes(zero)
        .and_bits(bc.cross(bp).dot(n).ge_lanes(zero))
        .and_bits(ca.cross(cp).dot(n).ge_lanes(zero));
    let h = n.dot(ap);
    let plane = h * h / nn;
    /// The squared distance from the point (`sp` from the edge's start) to the edge `d`.
    #[inline(always)]
    fn edge<W: Wide<K>, const K: usize>(d: V<W>, sp: V<W>) -> W {
        let t = min(max(sp.dot(d) / d.dot(d), W::splat(0.0)), W::splat(1.0));
        let e = sp.sub(d.scale(t));
        e.dot(e)
    }
    let edges = min(min(edge(ab, ap), edge(bc, bp)), edge(ca, cp));
    let longest = max(max(ab.dot(ab), bc.dot(bc)), ca.dot(ca));
    let sliver = (nn - W::splat(1e-6) * longest * longest).le_lanes(zero);
    // A sliver's estimate is not to be trusted either way: NaN, so the caller tests it
    // exactly (as it does a degenerate triangle).
    let lower = sliver.select(W::splat(f32::NAN), inside.select(plane, edges));
    // NaN corners make `nn` NaN: keep the lane NaN so the caller tests it exactly.
    let lower = nn.nan_lanes().select(nn, lower);
    // The lanes the caller looks at: within the bound, or with no estimate (NaN, infinity).
    let kept = lower
        .le_lanes(W::splat(bound))
        .or_bits(lower.ge_lanes(W::splat(f32::INFINITY)))
        .or_bits(lower.nan_lanes())
        .sign_mask();
    (kept != 0).then(|| (lower.store8(), kept))
}

#[cfg(test)]
mod tests {
    use crate::{BatchOptions, Brute, BuildOptions, BuilderKind, Bvh, Isa, SplitMix64, Triangle};
    use crate::{TriangleBlocks, TriangleMesh, Vec3, WideBvh};

    /// Random triangles of every size and shape, with slivers, degenerate triangles and
    /// triangles sharing edges.
    fn soup(n: usize, seed: u64) -> TriangleMesh {
        let mut rng = SplitMix64::new(seed);
        let mut f = move || rng.next_f32();
        let mut tris = Vec::new();
        for i in 0..n {
            let c = Vec3::new(f(), f(), f()) * 10.0;
            let s = if i % 3 == 0 { 0.05 } else { 1.0 };
            let mut e = || (Vec3::new(f(), f(), f()) - 0.5) * s;
            let (a, b) = (c + e(), c + e());
            let t = match i % 7 {
                0 => Triangle::new(c, a, a),                 // repeated corner
                1 => Triangle::new(c, a, c + (a - c) * 2.0), // collinear
                2 => Triangle::new(c, a, c + (a - c) * 0.5 + (b - c) * 1e-5), // sliver
                _ => Triangle::new(c, a, b),
            };
            tris.push(t);
            if i % 5 == 0 {
                tris.push(Triangle::new(t.v[1], t.v[0], c + e()));
            }
        }
        TriangleMesh::new(tris)
    }

    #[test]
    fn every_builder_and_width_gives_brute_forces_closest_point() {
        let mesh = soup(600, 21);
        let mut rng = SplitMix64::new(8);
        let mut points: Vec<Vec3> = (0..400)
            .map(|_| Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 16.0 - 3.0)
            .collect();
        // Points on the surface and on corners, where ties are likely.
        points.extend(mesh.triangles.iter().step_by(11).map(|t| t.centroid()));
        points.extend(mesh.triangles.iter().step_by(13).map(|t| t.v[0]));
        for &kind in BuilderKind::ALL {
            let bvh = Bvh::build_primitives(&mesh, &BuildOptions::new(kind)).unwrap();
            let w8 =
                WideBvh::<8, TriangleBlocks>::over_triangles(&bvh, &mesh.triangles, Isa::best());
            let w4 =
                WideBvh::<4, TriangleBlocks>::over_triangles(&bvh, &mesh.triangles, Isa::best());
            // Every ISA's leaves: four lanes (SSE, the baseline) and eight (AVX2, AVX-512).
            let on_every_isa: Vec<_> = Isa::ALL
                .into_iter()
                .filter(|i| i.available())
                .map(|isa| w8.clone().with_isa(isa))
                .collect();
            for &p in &points {
                for max in [f32::INFINITY, 0.3] {
                    let want = Brute.closest_point(&mesh, p, max);
                    for w in &on_every_isa {
                        let isa = w.isa();
                        assert_eq!(
                            w.closest_point(&mesh, p, max),
                            want,
                            "{kind} 8 {isa:?} at {p}"
                        );
                    }
                    assert_eq!(w4.closest_point(&mesh, p, max), want, "{kind} 4 at {p}");
                }
            }
            let batch = w8
                .closest_points(&mesh, &points, f32::INFINITY, &BatchOptions::threads(2))
                .unwrap();
            for (p, got) in points.iter().zip(&batch.answers) {
                assert_eq!(*got, Brute.closest_point(&mesh, *p, f32::INFINITY));
            }
        }
    }

    #[test]
    fn ties_among_more_candidates_than_a_query_holds_go_to_the_lowest_index() {
        // A cone of 48 triangles around one apex, shuffled: from a point on the axis above
        // the apex every triangle's nearest point is the apex, at one distance, so every one
        // is a candidate (more than CANDIDATES: the list is settled part-way) and the lowest
        // index must win, as in brute force.
        let mut rng = SplitMix64::new(5);
        let apex = Vec3::new(0.3, -0.2, 0.1);
        let k = 48;
        let mut tris: Vec<Triangle> = (0..k)
            .map(|i| {
                let at = |j: usize| {
                    let a = j as f32 / k as f32 * std::f32::consts::TAU;
                    apex + Vec3::new(a.cos(), a.sin(), -0.5)
                };
                Triangle::new(apex, at(i), at(i + 1))
            })
            .collect();
        for i in (1..tris.len()).rev() {
            tris.swap(i, rng.next_u64() as usize % (i + 1));
        }
        let mesh = TriangleMesh::new(tris);
        let bvh = Bvh::build_primitives(&mesh, &BuildOptions::default()).unwrap();
        for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
            let w = WideBvh::<8, TriangleBlocks>::over_triangles(&bvh, &mesh.triangles, isa);
            ties_go_to_the_lowest_index(&w, &mesh, apex);
        }
    }

    fn ties_go_to_the_lowest_index(
        w: &WideBvh<8, TriangleBlocks>,
        mesh: &TriangleMesh,
        apex: Vec3,
    ) {
        let isa = w.isa();
        for h in [0.01f32, 1.0, 30.0] {
            let p = apex + Vec3::new(0.0, 0.0, h);
            let want = Brute.closest_point(mesh, p, f32::INFINITY);
            assert_eq!(
                want.map(|w| w.prim),
                Some(0),
                "brute force picks the lowest index"
            );
            assert_eq!(
                w.closest_point(mesh, p, f32::INFINITY),
                want,
                "{isa:?}, height {h}"
            );
            for hint in [None, Some(7), Some(47)] {
                assert_eq!(
                    w.closest_point_hinted(mesh, p, f32::INFINITY, hint),
                    want,
                    "{isa:?}, height {h}, hint {hint:?}"
                );
            }
        }
    }

    #[test]
    fn nothing_for_bad_points_and_empty_trees() {
        let mesh = soup(30, 2);
        let bvh = Bvh::build_primitives(&mesh, &BuildOptions::default()).unwrap();
        let w = WideBvh::<8, TriangleBlocks>::over_triangles(&bvh, &mesh.triangles, Isa::best());
        assert_eq!(w.closest_point(&mesh, Vec3::NAN, f32::INFINITY), None);
        assert_eq!(w.closest_point(&mesh, Vec3::ZERO, -1.0), None);
        assert_eq!(w.closest_point(&mesh, Vec3::splat(1e6), 1.0), None);
        let empty = TriangleMesh::default();
        let bvh = Bvh::build_primitives(&empty, &BuildOptions::default()).unwrap();
        let w = WideBvh::<8, TriangleBlocks>::over_triangles(&bvh, &empty.triangles, Isa::best());
        assert_eq!(w.closest_point(&empty, Vec3::ZERO, f32::INFINITY), None);
    }
}
