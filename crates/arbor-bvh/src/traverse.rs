//! Queries: closest hit and any hit, sharing one iterative traversal.
//!
//! The traversal keeps a fixed-size stack of `(node, entry distance)`, visits the nearer child
//! first, and skips a popped node whose entry distance is beyond the closest hit found since it
//! was pushed. An any-hit query returns at the first primitive hit within the segment.

use crate::bvh::MAX_DEPTH;
use crate::{Bvh, Hit, PreparedRay, Primitives, Ray};

/// How far past the closest hit a box may start and still be visited, relative to the hit's
/// distance: the box's slab distances and the primitive's `t` are computed differently and
/// can differ by a few ulps, and a box culled by rounding could hide a hit at the same or a
/// hair shorter distance. Without this slack the tree and brute force can disagree in the
/// last bit or on a tie (seen on sibenik and conference). 2^-16 costs no measurable speed.
const CULL_SLACK: f32 = 1.0 / 65536.0;

/// The farthest entry distance at which a box can still hold a hit that beats `t`.
#[inline(always)]
fn cull_limit(t: f32) -> f32 {
    t + t.abs() * CULL_SLACK
}

/// Counts of the work a query did. Queries that take none compile the counting away.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraversalStats {
    pub box_tests: u64,
    pub prim_tests: u64,
}

impl std::ops::AddAssign for TraversalStats {
    fn add_assign(&mut self, o: Self) {
        self.box_tests += o.box_tests;
        self.prim_tests += o.prim_tests;
    }
}

impl Bvh {
    /// The nearest hit of the ray segment, or `None` (also for an invalid ray, see
    /// [`Ray::is_valid`]).
    pub fn closest_hit<P: Primitives + ?Sized>(&self, prims: &P, ray: &Ray) -> Option<Hit> {
        self.closest::<P, false>(prims, ray, &mut TraversalStats::default())
    }

    /// [`Bvh::closest_hit`], adding the work done to `stats`.
    pub fn closest_hit_counted<P: Primitives + ?Sized>(
        &self,
        prims: &P,
        ray: &Ray,
        stats: &mut TraversalStats,
    ) -> Option<Hit> {
        self.closest::<P, true>(prims, ray, stats)
    }

    /// Whether any primitive is hit within `[tmin, tmax]` (shadow rays).
    pub fn any_hit<P: Primitives + ?Sized>(&self, prims: &P, ray: &Ray) -> bool {
        self.any::<P, false>(prims, ray, &mut TraversalStats::default())
    }

    /// [`Bvh::any_hit`], adding the work done to `stats`.
    pub fn any_hit_counted<P: Primitives + ?Sized>(
        &self,
        prims: &P,
        ray: &Ray,
        stats: &mut TraversalStats,
    ) -> bool {
        self.any::<P, true>(prims, ray, stats)
    }

    fn closest<P: Primitives + ?Sized, const STATS: bool>(
        &self,
        prims: &P,
        ray: &Ray,
        stats: &mut TraversalStats,
    ) -> Option<Hit> {
        let r = PreparedRay::new(ray)?;
        let mut hit = Hit::none(ray.tmax);
        self.traverse::<P, false, STATS>(prims, &r, &mut hit, stats);
        hit.is_hit().then_some(hit)
    }

    fn any<P: Primitives + ?Sized, const STATS: bool>(
        &self,
        prims: &P,
        ray: &Ray,
        stats: &mut TraversalStats,
    ) -> bool {
        let Some(r) = PreparedRay::new(ray) else {
            return false;
        };
        let mut hit = Hit::none(ray.tmax);
        self.traverse::<P, true, STATS>(prims, &r, &mut hit, stats)
    }

    /// The traversal both queries share. Returns whether `hit` was updated.
    #[inline(always)]
    fn traverse<P: Primitives + ?Sized, const ANY: bool, const STATS: bool>(
        &self,
        prims: &P,
        r: &PreparedRay,
        hit: &mut Hit,
        stats: &mut TraversalStats,
    ) -> bool {
        let nodes = &self.nodes[..];
        let Some(root) = nodes.first() else {
            return false;
        };
        if STATS {
            stats.box_tests += 1;
        }
        if root.bounds().intersect(r, cull_limit(hit.t)).is_none() {
            return false;
        }
        let mut stack = [(0u32, 0f32); MAX_DEPTH];
        let mut sp = 0usize;
        let mut current = 0u32;
        let mut found = false;
        loop {
            let node = &nodes[current as usize];
            if node.is_leaf() {
                let first = node.first as usize;
                for &p in &self.order[first..first + node.count as usize] {
                    if STATS {
                        stats.prim_tests += 1;
                    }
                    if prims.intersect(p, r, hit) {
                        found = true;
                        if ANY {
                            return true;
                        }
                    }
                }
            } else {
                let (a, b) = (node.first, node.first + 1);
                if STATS {
                    stats.box_tests += 2;
                }
                let limit = cull_limit(hit.t);
                let ta = nodes[a as usize].bounds().intersect(r, limit);
                let tb = nodes[b as usize].bounds().intersect(r, limit);
                match (ta, tb) {
                    (Some(ta), Some(tb)) => {
                        let (near, far, tfar) = if ta <= tb { (a, b, tb) } else { (b, a, ta) };
                        stack[sp] = (far, tfar);
                        sp += 1;
                        current = near;
                        continue;
                    }
                    (Some(_), None) => {
                        current = a;
                        continue;
                    }
                    (None, Some(_)) => {
                        current = b;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            // Pop the next node still in front of the closest hit (with the slack above: a
            // box at the hit distance may hold a lower-indexed primitive, which wins the tie).
            loop {
                if sp == 0 {
                    return found;
                }
                sp -= 1;
                let (n, t) = stack[sp];
                if t <= cull_limit(hit.t) {
                    current = n;
                    break;
                }
            }
        }
    }
}
