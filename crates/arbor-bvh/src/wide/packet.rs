//! Packet traversal: K coherent rays (K = 8 or 16, the lanes of AVX2 or AVX-512) go down a
//! wide tree together, as in Wald, Slusallek, Benthin and Wagner 2001 ("Interactive Rendering
//! with Coherent Ray Tracing"), over the wide nodes the single rays use. Each child box is
//! tested against all the packet's rays at once (one lane a ray), so a node costs a packet
//! about what it costs one ray, and camera rays through neighbouring pixels, which visit
//! nearly the same nodes, share that cost. An active mask says which rays a node or leaf is
//! for: a ray leaves it where its box test fails or where its closest hit is already nearer.
//!
//! The rays of a packet share the signs of their directions, so the near and far planes of
//! a box are chosen once a packet ([`super::traverse`] does it once a ray); a ray of another
//! octant is traced alone ([`super::WideBvh`]'s packet runs). Children are visited in the
//! order of their least entry distance over the packet's rays, and a ray whose hit comes
//! nearer than that drops out of a child when it is popped.
//!
//! Answers are exactly the single rays': the box test is conservative as the single ray's is
//! (it lets through every box the exact slab test does, with the same slack; see
//! [`slab`]), and a triangle is
//! decided for each ray by the single-ray test's operations, in lanes across rays where the
//! packet shares the watertight test's axes (and by the single-ray test itself otherwise),
//! its distance by the same double-precision code; ties are settled by [`Hit::accepts`],
//! whatever the order of testing.

use super::lanes::Lanes;
use super::leaves::Leaves;
use super::node::{WideNode, LEAF};
use super::traverse::{enters, FAR_INV_SCALE, STACK};
use crate::bvh::traverse::cull_limit;
use crate::prefetch::prefetch_lines;
use crate::query::stack::Stack;
use crate::{Hit, PreparedRay};

/// The packet sizes the wide trees trace: the lanes of AVX2 (8) and of AVX-512 (16).
pub const PACKET_SIZES: [usize; 2] = [8, 16];

/// Up to K rays that travel together, prepared in lanes: one octant, one set of the
/// watertight test's axes, directions in the range [`PreparedRay::new`] leaves unscaled.
pub(crate) struct Packet<'a, L, const K: usize> {
    /// The rays given (at most K): lane `i` is `rays[i]`.
    rays: &'a [crate::Ray],
    /// The lanes that hold a ray of the packet; the others are ignored.
    pub lanes: u32,
    pub org: [L; 3],
    pub inv: [L; 3],
    inv_far: [L; 3],
    /// `org * inv` rounded up, and `org * inv_far` rounded down ([`slab`]).
    org_inv_near: [L; 3],
    org_inv_far: [L; 3],
    /// The ranges of the packet's rays, for the whole-packet node test ([`Ranges`]).
    ranges: Ranges<f32>,
    pub tmin: L,
    pub tmin_of: [f32; K],
    pub tmax_of: [f32; K],
    /// Rows of [`WideNode::planes`] every ray enters and leaves a box by, per axis.
    near: [usize; 3],
    far: [usize; 3],
    /// The watertight test's `kx, ky, kz`, which every ray shares.
    pub axes: [usize; 3],
    pub sx: L,
    pub sy: L,
    /// Per axis, whether the rays' directions are negative.
    pub negative: [bool; 3],
    /// The origins and directions in double precision, `[axis][lane]`, for the hits'
    /// distances.
    pub org64: [[f64; K]; 3],
    pub dir64: [[f64; K]; 3],
    /// The rays prepared one by one, made the first time a test needs them (a ray on an
    /// edge, a leaf of other primitives). The caller's: kept out of the packet, which is
    /// then smaller to build.
    prepared: &'a Prepared<K>,
    /// The lanes with a valid ray ([`crate::Ray::is_valid`]), in the packet or not.
    pub valid: u32,
}

/// Where a packet keeps its rays prepared one by one ([`Packet::prepared`]).
pub(crate) type Prepared<const K: usize> = std::cell::OnceCell<[PreparedRay; K]>;

/// What the whole packet spans, per axis, for a test of a node's children against all its
/// rays at once before the test of each ray ([`cull_children`]): the origin a ray enters a
/// box's slab from at the earliest and leaves it from at the latest (the largest origin
/// coordinate on a positive axis, the least on a negative one, and the other way round), and
/// the least and largest reciprocal (and far reciprocal). `X` is `f32` in the packet, lanes
/// of the node's width in the traversal.
#[derive(Clone, Copy)]
struct Ranges<X> {
    org_near: [X; 3],
    org_far: [X; 3],
    inv_low: [X; 3],
    inv_high: [X; 3],
    inv_far_low: [X; 3],
    inv_far_high: [X; 3],
    tmin: X,
}

impl Ranges<f32> {
    /// The ranges of the rays in `lanes`, whose directions are negative on the axes
    /// `negative`. (With no lanes they are infinities, and the packet is not traversed.)
    #[inline(always)]
    fn of<L: Lanes<K>, const K: usize>(
        lanes: u32,
        negative: [bool; 3],
        org: &[L; 3],
        inv: &[L; 3],
        inv_far: &[L; 3],
        tmin: L,
    ) -> Self {
        let mut r = Ranges {
            org_near: [0.0; 3],
            org_far: [0.0; 3],
            inv_low: [0.0; 3],
            inv_high: [0.0; 3],
            inv_far_low: [0.0; 3],
            inv_far_high: [0.0; 3],
            tmin: tmin.masked_min(lanes),
        };
        for axis in 0..3 {
            let (least, most) = (org[axis].masked_min(lanes), org[axis].masked_max(lanes));
            (r.org_near[axis], r.org_far[axis]) = if negative[axis] {
                (least, most)
            } else {
                (most, least)
            };
            r.inv_low[axis] = inv[axis].masked_min(lanes);
            r.inv_high[axis] = inv[axis].masked_max(lanes);
            r.inv_far_low[axis] = inv_far[axis].masked_min(lanes);
            r.inv_far_high[axis] = inv_far[axis].masked_max(lanes);
        }
        r
    }

    /// The ranges as lanes of a node's width, for [`cull_children`].
    #[inline(always)]
    fn splat<NL: Lanes<N>, const N: usize>(&self) -> Ranges<NL> {
        Ranges {
            org_near: splat3(self.org_near),
            org_far: splat3(self.org_far),
            inv_low: splat3(self.inv_low),
            inv_high: splat3(self.inv_high),
            inv_far_low: splat3(self.inv_far_low),
            inv_far_high: splat3(self.inv_far_high),
            tmin: NL::splat(self.tmin),
        }
    }
}

#[inline(always)]
fn splat3<NL: Lanes<N>, const N: usize>(v: [f32; 3]) -> [NL; 3] {
    [NL::splat(v[0]), NL::splat(v[1]), NL::splat(v[2])]
}

/// Direction components outside `[LOW, HIGH]` (bar zero) are rescaled by
/// [`PreparedRay::new`]: such a ray is traced alone.
const LOW: f32 = 1.0 / (1u128 << 120) as f32;
const HIGH: f32 = (1u128 << 120) as f32;

impl<'a, L: Lanes<K>, const K: usize> Packet<'a, L, K> {
    /// Prepare up to K rays in lanes, computing per lane exactly what [`PreparedRay::new`]
    /// computes for each (the same operations: reciprocals, the dominant axis, the shear):
    /// the packet is the valid rays that share the first valid ray's octant and axes and need
    /// no rescaling; the others are left to be traced alone. (Plain loops and calls, no
    /// closures: a closure does not inherit the ISA of the function it is written in.)
    #[inline(always)]
    pub fn gather(rays: &'a [crate::Ray], prepared: &'a Prepared<K>) -> Self {
        debug_assert!(rays.len() <= K);
        let mut rows = [[0f32; K]; 8];
        if let Ok(full) = <&[crate::Ray; K]>::try_from(rays) {
            // SAFETY: a `Ray` is eight `f32`s, `repr(C)` (its definition asserts it).
            let m = unsafe { &*(full as *const [crate::Ray; K] as *const [[f32; 8]; K]) };
            L::transpose_rays(m, &mut rows);
        } else {
            Self::rows_of(rays, &mut rows);
        }
        let present = if rays.len() >= 32 {
            u32::MAX
        } else {
            (1u32 << rays.len()) - 1
        };
        let o = [L::load(&rows[0]), L::load(&rows[1]), L::load(&rows[2])];
        let d = [L::load(&rows[3]), L::load(&rows[4]), L::load(&rows[5])];
        let (tmin, tmax) = (L::load(&rows[6]), L::load(&rows[7]));
        let a = [d[0].abs(), d[1].abs(), d[2].abs()];
        let (zero, inf) = (L::splat(0.0), L::splat(f32::INFINITY));
        // Valid: a finite origin and direction, a non-zero direction, tmin <= tmax.
        let finite = o[0].abs().lt_mask(inf)
            & o[1].abs().lt_mask(inf)
            & o[2].abs().lt_mask(inf)
            & a[0].lt_mask(inf)
            & a[1].lt_mask(inf)
            & a[2].lt_mask(inf);
        let zero_dir = a[0].eq_mask(zero) & a[1].eq_mask(zero) & a[2].eq_mask(zero);
        let valid = present & finite & !zero_dir & tmin.le_mask(tmax);
        // Traced alone: a ray that `PreparedRay::new` rescales (a component below LOW but not
        // zero, or above HIGH), and one with a zero component, whose infinite reciprocal
        // the fused box test cannot take ([`slab`]).
        let (low, high) = (L::splat(LOW), L::splat(HIGH));
        let mut alone = 0;
        for c in a {
            alone |= c.lt_mask(low) | high.lt_mask(c);
        }
        // The dominant axis and the swap, as `PreparedRay::prepare` chooses them.
        let x_dominates = a[1].le_mask(a[0]) & a[2].le_mask(a[0]);
        let y_below_z = a[1].lt_mask(a[2]);
        let kz_of = |i: usize| {
            if x_dominates >> i & 1 != 0 {
                0
            } else {
                1 + (y_below_z >> i & 1) as usize
            }
        };
        let sign = [d[0].sign_mask(), d[1].sign_mask(), d[2].sign_mask()];
        let candidates = valid & !alone;
        let (first, kz) = match candidates {
            0 => (0, 0),
            c => {
                let f = c.trailing_zeros() as usize;
                (f, kz_of(f))
            }
        };
        let (kx, ky) = ([1, 2, 0][kz], [2, 0, 1][kz]);
        let dz_negative = d[kz].lt_mask(zero);
        let swap = if dz_negative >> first & 1 != 0 {
            kx ^ ky
        } else {
            0
        };
        let (kx, ky) = (kx ^ swap, ky ^ swap);
        // The packet: the candidates of the first one's octant, dominant axis and swap.
        let same = |m: u32| if m >> first & 1 != 0 { m } else { !m };
        let kz_mask = match kz {
            0 => x_dominates,
            1 => !x_dominates & !y_below_z,
            _ => !x_dominates & y_below_z,
        };
        let lanes = candidates
            & same(sign[0])
            & same(sign[1])
            & same(sign[2])
            & kz_mask
            & same(dz_negative);
        let one = L::splat(1.0);
        let inv = [one.div(d[0]), one.div(d[1]), one.div(d[2])];
        let far_scale = L::splat(FAR_INV_SCALE);
        let inv_far = [
            inv[0].mul(far_scale),
            inv[1].mul(far_scale),
            inv[2].mul(far_scale),
        ];
        let org_inv_near = [
            rounded(o[0].mul(inv[0]), true),
            rounded(o[1].mul(inv[1]), true),
            rounded(o[2].mul(inv[2]), true),
        ];
        let org_inv_far = [
            rounded(o[0].mul(inv_far[0]), false),
            rounded(o[1].mul(inv_far[1]), false),
            rounded(o[2].mul(inv_far[2]), false),
        ];
        let negative = |axis: usize| (sign[axis] >> first & 1) as usize;
        let (nx, ny, nz) = (3 * negative(0), 3 * negative(1), 3 * negative(2));
        let mut org64 = [[0f64; K]; 3];
        let mut dir64 = [[0f64; K]; 3];
        for axis in 0..3 {
            for i in 0..K {
                org64[axis][i] = rows[axis][i] as f64;
                dir64[axis][i] = rows[3 + axis][i] as f64;
            }
        }
        let ranges = Ranges::of(lanes, [nx != 0, ny != 0, nz != 0], &o, &inv, &inv_far, tmin);
        Packet {
            rays,
            lanes,
            valid,
            ranges,
            inv_far,
            org_inv_near,
            org_inv_far,
            inv,
            org: o,
            tmin,
            tmin_of: rows[6],
            tmax_of: rows[7],
            near: [nx, 1 + ny, 2 + nz],
            far: [3 - nx, 4 - ny, 5 - nz],
            axes: [kx, ky, kz],
            sx: d[kx].div(d[kz]),
            sy: d[ky].div(d[kz]),
            negative: [nx != 0, ny != 0, nz != 0],
            org64,
            dir64,
            prepared,
        }
    }

    /// Fewer than K rays as rows of lanes (the rest left zero), as [`Lanes::transpose_rays`]
    /// writes K of them.
    #[inline(always)]
    fn rows_of(rays: &[crate::Ray], rows: &mut [[f32; K]; 8]) {
        for (i, r) in rays.iter().enumerate() {
            let floats = [
                r.origin.x, r.origin.y, r.origin.z, r.dir.x, r.dir.y, r.dir.z, r.tmin, r.tmax,
            ];
            for (row, x) in rows.iter_mut().zip(floats) {
                row[i] = x;
            }
        }
    }

    /// Ray `i` of the packet prepared on its own: what the lanes hold for it.
    #[inline]
    pub fn prepared(&self, i: usize) -> &PreparedRay {
        &self.prepared.get_or_init(|| {
            let fill = PreparedRay::new(&self.rays[self.lanes.trailing_zeros() as usize])
                .expect("a lane of the packet holds a valid ray");
            std::array::from_fn(|k| {
                let r = self.rays.get(k).and_then(PreparedRay::new).unwrap_or(fill);
                debug_assert!(self.lanes >> k & 1 == 0 || r.t_unit == 1.0);
                r
            })
        })[i]
    }
}

/// A node or leaf to visit, for the rays in `mask`, which enter its box no nearer than
/// `t`. (The least entry distance only, not each ray's: an entry of 16 bytes moves and sorts
/// in a few instructions, where one with every ray's distance, 80 bytes for 16 rays, made a
/// tenth of the packets' time.)
#[derive(Clone, Copy)]
struct Entry {
    node: u32,
    count: u32,
    mask: u32,
    t: f32,
}

/// Closest hits (or with `ANY`, any hits) of the packet's rays, continuing from `hits`;
/// returns the mask of the rays whose hit was updated.
#[inline(always)]
pub(crate) fn traverse_packet<
    const N: usize,
    const K: usize,
    NL: Lanes<N>,
    L: Lanes<K>,
    T: Lanes<4>,
    V: Leaves,
    const ANY: bool,
>(
    nodes: &[WideNode<N>],
    leaves: &V,
    p: &Packet<L, K>,
    hits: &mut [Hit; K],
) -> u32 {
    if nodes.is_empty() {
        return 0;
    }
    let mut limits = [0f32; K];
    for (l, h) in limits.iter_mut().zip(hits.iter()) {
        *l = cull_limit(h.t);
    }
    let mut limit = L::load(&limits);
    let ranges = p.ranges.splat::<NL, N>();
    let mut limit_high = NL::splat(limit.masked_max(p.lanes));
    // The rays still searching: all of them for the closest hit, those without a hit yet for
    // any hit.
    let mut active = p.lanes;
    let mut found = 0u32;
    let mut stack: Stack<Entry, STACK> = Stack::new();
    let mut next = Entry {
        node: 0,
        count: 0,
        mask: active,
        t: 0.0,
    };
    loop {
        if next.count > 0 {
            let f = leaves.intersect_packet::<L, T, K, ANY>(
                next.node & !LEAF,
                next.count,
                p,
                hits,
                next.mask,
            );
            if f != 0 {
                found |= f;
                if ANY {
                    active &= !f;
                    if active == 0 {
                        return found;
                    }
                } else {
                    let mut m = f;
                    while m != 0 {
                        let i = m.trailing_zeros() as usize;
                        m &= m - 1;
                        limits[i] = cull_limit(hits[i].t);
                    }
                    limit = L::load(&limits);
                    limit_high = NL::splat(limit.masked_max(active));
                }
            }
        } else {
            let node = &nodes[next.node as usize];
            prefetch_lines(
                (node as *const WideNode<N> as *const u8).wrapping_add(192),
                64,
            );
            let planes = node.planes();
            let mask = next.mask & active;
            let mut pushed = 0;
            // The children some ray of the packet may enter (an unused slot never passes):
            // on camera rays most children are missed by every ray, and this one test of
            // all of them spares those each ray's test.
            let mut children = cull_children(planes, p, &ranges, limit_high);
            while children != 0 {
                let j = children.trailing_zeros() as usize;
                children &= children - 1;
                let (near, m) = test_child(planes, p, limit, j);
                let m = m & mask;
                if m != 0 {
                    let e = Entry {
                        node: node.child[j],
                        count: node.count[j],
                        mask: m,
                        t: near.masked_min(m),
                    };
                    leaves.prefetch_entry(nodes, e.node, e.count);
                    stack.push(e);
                    pushed += 1;
                }
            }
            if !ANY && pushed > 1 {
                stack.sort_top_by_descending(pushed, |e| e.t);
            }
        }
        // Pop the next entry some ray still needs: one whose box it may enter before its hit
        // (a ray whose hit is nearer than every ray's entry is done with it).
        loop {
            let Some(e) = stack.pop() else {
                return found;
            };
            let m = e.mask & active & L::splat(e.t).le_mask(limit);
            if m != 0 {
                next = Entry { mask: m, ..e };
                break;
            }
        }
    }
}

/// The children of a node whose box some ray of the packet may enter before `limit` (the
/// largest of the rays' limits), tested all at once against the packet's [`Ranges`]:
/// interval arithmetic over the slab test. On a positive axis, the earliest entry over the
/// rays is at least `(near plane - org_near) * inv`, for the least or the largest
/// reciprocal (whichever gives less: the difference may have either sign), and the latest
/// exit at most `(far plane - org_far) * inv_far` for the one that gives more; on a negative
/// axis likewise. Rounding is monotonic, so these bound every ray's rounded single-ray
/// distances too, and the test lets through every box the single-ray test of any ray of the
/// packet does: it is conservative as that test is. No distance is NaN: a packet's
/// reciprocals are finite and not zero ([`Packet::gather`]), and an unused slot's planes are
/// infinite with the signs that make it fail.
#[inline(always)]
fn cull_children<const N: usize, NL: Lanes<N>, L, const K: usize>(
    planes: &[[f32; N]; 6],
    p: &Packet<L, K>,
    r: &Ranges<NL>,
    limit: NL,
) -> u32 {
    let (x, y, z) = (
        range_slab(planes, p, r, 0),
        range_slab(planes, p, r, 1),
        range_slab(planes, p, r, 2),
    );
    enters(r.tmin, limit, x, y, z).1
}

/// [`cull_children`]'s bounds on `axis`: the earliest entry and the latest exit over the
/// packet's rays, for every child.
#[inline(always)]
fn range_slab<const N: usize, NL: Lanes<N>, L, const K: usize>(
    planes: &[[f32; N]; 6],
    p: &Packet<L, K>,
    r: &Ranges<NL>,
    axis: usize,
) -> (NL, NL) {
    // SAFETY: the rows are 0 to 5 (`Packet::gather`).
    let (near, far) = unsafe {
        (
            planes.get_unchecked(p.near[axis]),
            planes.get_unchecked(p.far[axis]),
        )
    };
    let a = NL::load(near).sub(r.org_near[axis]);
    let b = NL::load(far).sub(r.org_far[axis]);
    (
        a.mul(r.inv_low[axis]).min_nan(a.mul(r.inv_high[axis])),
        b.mul(r.inv_far_low[axis])
            .max_nan(b.mul(r.inv_far_high[axis])),
    )
}

/// The packet's rays' entry distances into child `j`'s box, and the mask of the rays whose
/// segment `[tmin, limit]` enters it (conservative, as [`super::traverse`]'s node test; the
/// NaN rule is that test's). Plain calls, no closures: a closure does not inherit the ISA of
/// the function it is written in, so its vector operations would not inline.
#[inline(always)]
fn test_child<const N: usize, const K: usize, L: Lanes<K>>(
    planes: &[[f32; N]; 6],
    p: &Packet<L, K>,
    limit: L,
    j: usize,
) -> (L, u32) {
    let (x, y, z) = (
        slab(planes, p, 0, j),
        slab(planes, p, 1, j),
        slab(planes, p, 2, j),
    );
    enters(p.tmin, limit, x, y, z)
}

/// The entry and exit distances of every ray of the packet through child `j`'s slab on
/// `axis`, each one fused multiply: `plane * inv - org * inv`, with `org * inv` rounded
/// outward ([`rounded`]: up for the entry, down for the exit, where it is `org * inv_far`).
///
/// Why that is as conservative as the single ray's `(plane - org) * inv`: the outward
/// `org * inv` moves the exact value `plane * inv - org * inv` inward to the box (the entry
/// no later, the exit no earlier), and rounding is monotonic, so the entry is at most
/// `(plane - org) * inv` rounded once, and the exit at least `(plane - org) * inv_far`
/// rounded once: one rounding after the exact product, where the single ray's test has two
/// (the subtraction's and the product's). The far slack of [`FAR_INV_SCALE`], sized for
/// more roundings than that, covers it. A product that overflows keeps its sign, so it
/// only widens the slab; a zero direction (an infinite `inv`) is never in a packet
/// ([`Packet::gather`]). The two operations a plane become one, and the per-packet cost is
/// a few operations in [`Packet::gather`].
#[inline(always)]
fn slab<const N: usize, const K: usize, L: Lanes<K>>(
    planes: &[[f32; N]; 6],
    p: &Packet<L, K>,
    axis: usize,
    j: usize,
) -> (L, L) {
    // SAFETY: the rows are 0 to 5 (`Packet::gather`) and `j < N` (the caller's loop).
    let (near, far) = unsafe {
        (
            *planes.get_unchecked(p.near[axis]).get_unchecked(j),
            *planes.get_unchecked(p.far[axis]).get_unchecked(j),
        )
    };
    (
        L::splat(near).mul_sub(p.inv[axis], p.org_inv_near[axis]),
        L::splat(far).mul_sub(p.inv_far[axis], p.org_inv_far[axis]),
    )
}

/// `x` moved outward past its rounding, up (`up`) or down: a rounded product `x` is within
/// half an ulp of the exact one, and `|x| * 2^-23` is at least an ulp of `x`, so
/// `x +- |x| * 2^-23` (itself rounded, which cannot undo a whole ulp) lies beyond the exact
/// product. The smallest normal float is added to the step for products near zero, whose
/// ulp `|x| * 2^-23` underflows. (An infinite `x` gives an infinite or NaN bound: either
/// only widens the slab, as a NaN distance is ignored by the node test.)
#[inline(always)]
fn rounded<L: Lanes<K>, const K: usize>(x: L, up: bool) -> L {
    let step = x
        .abs()
        .mul(L::splat(f32::EPSILON))
        .add(L::splat(f32::MIN_POSITIVE));
    if up {
        x.add(step)
    } else {
        x.sub(step)
    }
}

/// A packet's test of a leaf's primitives one ray at a time, by the single-ray test: the
/// leaves of any primitive, and triangle blocks whose packet does not share its axes.
#[inline(always)]
pub(crate) fn leaf_by_rays<
    V: Leaves + ?Sized,
    L: Lanes<K>,
    T: Lanes<4>,
    const K: usize,
    const ANY: bool,
>(
    leaves: &V,
    first: u32,
    count: u32,
    p: &Packet<L, K>,
    hits: &mut [Hit; K],
    mask: u32,
) -> u32 {
    let mut found = 0;
    let mut m = mask;
    while m != 0 {
        let i = m.trailing_zeros() as usize;
        m &= m - 1;
        if leaves.intersect::<T, ANY, false>(
            first,
            count,
            p.prepared(i),
            &mut hits[i],
            &mut crate::TraversalStats::default(),
        ) {
            found |= 1 << i;
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wide::lanes::Scalar;
    use crate::{Aabb, Ray, SplitMix64, Vec3};

    #[test]
    fn the_packet_node_tests_let_through_every_box_the_scalar_test_does() {
        // The fused test rounds differently from `Aabb::intersect`, and the whole packet's
        // test bounds all the rays at once; both must still let through every box that
        // test does, for every ray of the packet, or a packet could cull a box whose
        // primitive the ray alone finds.
        let mut rng = SplitMix64::new(9);
        let (mut passed, mut packed) = (0, 0);
        for round in 0..20_000 {
            // Rays and boxes about a common point, often far from zero: there `org * inv` is
            // large next to the distances, where the fused form's rounding matters most.
            // Directions in one octant.
            let scale = [1.0, 4.0, 1e3, 1e6][round % 4];
            let c = |rng: &mut SplitMix64| (rng.next_f32() - 0.5) * scale;
            let base = Vec3::new(c(&mut rng), c(&mut rng), c(&mut rng));
            let mut node = WideNode::<8>::empty();
            let mut boxes = Vec::new();
            for slot in 0..8 {
                let c = |rng: &mut SplitMix64| (rng.next_f32() - 0.5) * 4.0;
                let a = base + Vec3::new(c(&mut rng), c(&mut rng), c(&mut rng));
                let b = a + Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 2.0;
                let b = Aabb::new(a.min(b), a.max(b));
                node.set_bounds(slot, b);
                boxes.push(b);
            }
            let signs = Vec3::new(
                if rng.next_u64() & 1 == 0 { 1.0 } else { -1.0 },
                if rng.next_u64() & 1 == 0 { 1.0 } else { -1.0 },
                if rng.next_u64() & 1 == 0 { 1.0 } else { -1.0 },
            );
            let rays: Vec<Ray> = (0..16)
                .map(|_| {
                    let o = base + Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
                    // Most rays graze a corner of a box, entering by one plane about when
                    // they leave by another, where only the slack keeps the box.
                    let b = boxes[rng.next_u64() as usize % 8];
                    let k = rng.next_u64();
                    let pick = |bit: u64, lo: f32, hi: f32| if k >> bit & 1 == 0 { lo } else { hi };
                    let corner = Vec3::new(
                        pick(0, b.min.x, b.max.x),
                        pick(1, b.min.y, b.max.y),
                        pick(2, b.min.z, b.max.z),
                    );
                    let d = if k >> 3 & 3 == 0 {
                        Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32())
                    } else {
                        corner - o
                    };
                    let mut r = Ray::new(o, (d.abs() + Vec3::splat(1e-3)) * signs);
                    if k >> 5 & 1 == 0 {
                        r.tmax = rng.next_f32() * 4.0;
                    }
                    r
                })
                .collect();
            let prepared = Prepared::new();
            let p = &Packet::<Scalar<16>, 16>::gather(&rays, &prepared);
            let limits: [f32; 16] = std::array::from_fn(|i| p.tmax_of[i]);
            let limit = Scalar::<16>::load(&limits);
            let whole = cull_children(
                node.planes(),
                p,
                &p.ranges.splat::<Scalar<8>, 8>(),
                Scalar::splat(limit.masked_max(p.lanes)),
            );
            for (j, b) in boxes.iter().enumerate() {
                let (_, mask) = test_child(node.planes(), p, limit, j);
                for (i, r) in rays.iter().enumerate() {
                    if p.lanes >> i & 1 == 0 {
                        continue;
                    }
                    packed += 1;
                    let single = PreparedRay::new(r).expect("a valid ray");
                    if b.intersect(&single, r.tmax).is_some() {
                        passed += 1;
                        assert!(
                            whole >> j & 1 != 0,
                            "ray {:?}, box {b:?}: the scalar test lets it through, the \
                             whole packet's test does not",
                            r
                        );
                        assert!(
                            mask >> i & 1 != 0,
                            "ray {:?}, box {b:?}: the scalar test lets it through, the \
                             packet's does not",
                            r
                        );
                    }
                }
            }
        }
        assert!(packed > 500_000, "most rays should go in packets: {packed}");
        assert!(
            passed > 30_000,
            "the test should see many boxes hit: {passed}"
        );
    }
}
