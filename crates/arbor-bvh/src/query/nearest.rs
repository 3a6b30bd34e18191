//! Closest-point queries: the point of a primitive set nearest to a query point, by
//! branch and bound over a binary tree, the nearer child first, skipping every box farther
//! than the best point found so far.
//!
//! Distances are computed in double precision, and a box is skipped only when it is farther
//! than the best by more than rounding can explain, so a tree gives exactly brute force's
//! answer: the same primitive (at equal distances the lower index), point and distance.

use glam::{DVec3, Vec3};

use super::batch::{run_in_space_order, BatchError, BatchOptions, Batched};
use crate::bvh::traverse::{BinaryTree, Flat, Visit};
use crate::geometry::ClosestPoint;
use crate::{Aabb, Brute, Bvh, Primitives, TriangleMesh};

/// A primitive set that can say which point of a primitive is nearest to a point.
pub trait ClosestPoints: Primitives {
    /// The point of primitive `i` nearest to `p`.
    fn closest_point(&self, i: u32, p: DVec3) -> ClosestPoint;
}

impl ClosestPoints for TriangleMesh {
    #[inline]
    fn closest_point(&self, i: u32, p: DVec3) -> ClosestPoint {
        self.triangles[i as usize].closest_point(p)
    }
}

/// The answer of a closest-point query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointHit {
    /// The nearest point of the primitive set.
    pub point: Vec3,
    /// Its distance from the query point.
    pub distance: f32,
    /// The primitive it lies on.
    pub prim: u32,
    /// The primitive's surface parameters there (a triangle's barycentrics of corners 1, 2).
    pub u: f32,
    pub v: f32,
}

/// The best point found so far, in double precision.
#[derive(Clone, Copy)]
pub(crate) struct Best {
    pub(crate) c: ClosestPoint,
    pub(crate) prim: u32,
}

impl Best {
    /// Nearer wins; at the same distance the lower primitive index.
    pub(crate) fn offer(this: &mut Option<Best>, limit: f64, c: ClosestPoint, prim: u32) {
        let better = match this {
            None => c.distance_squared <= limit,
            Some(b) => {
                c.distance_squared < b.c.distance_squared
                    || (c.distance_squared == b.c.distance_squared && prim < b.prim)
            }
        };
        if better {
            *this = Some(Best { c, prim });
        }
    }

    pub(crate) fn answer(this: Option<Best>) -> Option<PointHit> {
        this.map(|b| PointHit {
            point: b.c.point.as_vec3(),
            distance: b.c.distance_squared.sqrt() as f32,
            prim: b.prim,
            u: b.c.u as f32,
            v: b.c.v as f32,
        })
    }
}

/// The squared distance from `p` to the nearest point of box `b` (0 inside).
#[inline]
fn box_distance_squared(b: &Aabb, p: DVec3) -> f64 {
    let (lo, hi) = (b.min.as_dvec3(), b.max.as_dvec3());
    let d = (lo - p).max(p - hi).max(DVec3::ZERO);
    d.length_squared()
}

/// How much farther than the best a box must be to be skipped, relative: far above the
/// rounding of the distances (about 1e-15), far below any real difference.
const SLACK: f64 = 1e-12;

/// The limit on the squared distance for `max_distance`, or `None` when nothing can be found
/// (a NaN or negative maximum, or a point that is not finite).
pub(crate) fn limit_of(p: Vec3, max_distance: f32) -> Option<f64> {
    (p.is_finite() && max_distance >= 0.0).then(|| (max_distance as f64).powi(2))
}

fn nearest<T: BinaryTree, P: ClosestPoints + ?Sized>(
    tree: &T,
    prims: &P,
    p: Vec3,
    max_distance: f32,
    hint: Option<u32>,
) -> Option<PointHit> {
    let limit = limit_of(p, max_distance)?;
    let root = tree.root()?;
    let q = p.as_dvec3();
    let mut best: Option<Best> = None;
    if let Some(h) = hint.filter(|&h| (h as usize) < prims.len()) {
        Best::offer(&mut best, limit, prims.closest_point(h, q), h);
    }
    let bound = |best: &Option<Best>| best.map_or(limit, |b| b.c.distance_squared) * (1.0 + SLACK);
    let mut stack: Vec<(u32, f64)> = Vec::with_capacity(64);
    stack.push((root, box_distance_squared(&tree.bounds(root), q)));
    while let Some((node, d)) = stack.pop() {
        if d > bound(&best) {
            continue;
        }
        match tree.visit(node) {
            Visit::Inner(a, b) => {
                let (da, db) = (
                    box_distance_squared(&tree.bounds(a), q),
                    box_distance_squared(&tree.bounds(b), q),
                );
                // The farther child first onto the stack, so the nearer is visited next.
                let (near, far) = if da <= db {
                    ((a, da), (b, db))
                } else {
                    ((b, db), (a, da))
                };
                stack.push(far);
                stack.push(near);
            }
            Visit::Leaf(leaf) => {
                leaf.any(|i| {
                    Best::offer(&mut best, limit, prims.closest_point(i, q), i);
                    false
                });
            }
        }
    }
    Best::answer(best)
}

impl Bvh {
    /// The point of `prims` (the set this tree was built over) nearest to `p`, within
    /// `max_distance` (`f32::INFINITY` for no limit); `None` when nothing lies that near, the
    /// tree is empty, or `p` is not finite.
    pub fn closest_point<P: ClosestPoints + ?Sized>(
        &self,
        prims: &P,
        p: Vec3,
        max_distance: f32,
    ) -> Option<PointHit> {
        nearest(&Flat::<false>::of(self), prims, p, max_distance, None)
    }

    /// [`Bvh::closest_point`] of many points, in parallel, answers in input order (visited
    /// in space order, each starting from its predecessor's answer; the answers do not
    /// depend on it).
    pub fn closest_points<P: ClosestPoints + Sync + ?Sized>(
        &self,
        prims: &P,
        points: &[Vec3],
        max_distance: f32,
        options: &BatchOptions,
    ) -> Result<Batched<Option<PointHit>>, BatchError> {
        let tree = Flat::<false>::of(self);
        run_in_space_order(
            points,
            options,
            |&p| p,
            |&p, hint: &mut Option<u32>| {
                let h = nearest(&tree, prims, p, max_distance, *hint);
                *hint = h.map(|h| h.prim).or(*hint);
                h
            },
        )
    }
}

/// Closest points of many points by `tree`, in parallel, answers in input order: visited in
/// space order, each starting from its predecessor's triangle (the answers do not depend on
/// it). The batch every [`ClosestPointTree`] shares.
pub(crate) fn closest_points_by<T: ClosestPointTree + ?Sized>(
    tree: &T,
    mesh: &TriangleMesh,
    points: &[Vec3],
    max_distance: f32,
    options: &BatchOptions,
) -> Result<Batched<Option<PointHit>>, BatchError> {
    run_in_space_order(
        points,
        options,
        |&p| p,
        |&p, hint: &mut Option<u32>| {
            let h = tree.closest_point_hinted(mesh, p, max_distance, *hint);
            *hint = h.map(|h| h.prim).or(*hint);
            h
        },
    )
}

/// A tree that finds the closest point of the triangle mesh it was built over: the binary
/// [`Bvh`] and the wide trees of triangle blocks. Signed distances take either.
pub trait ClosestPointTree: Sync {
    /// The point of `mesh` nearest to `p` within `max_distance`, starting from the distance
    /// to triangle `hint` where one is given (a guess that only speeds the search).
    fn closest_point_hinted(
        &self,
        mesh: &TriangleMesh,
        p: Vec3,
        max_distance: f32,
        hint: Option<u32>,
    ) -> Option<PointHit>;
}

impl ClosestPointTree for Bvh {
    fn closest_point_hinted(
        &self,
        mesh: &TriangleMesh,
        p: Vec3,
        max_distance: f32,
        hint: Option<u32>,
    ) -> Option<PointHit> {
        nearest(&Flat::<false>::of(self), mesh, p, max_distance, hint)
    }
}

impl Brute {
    /// [`Bvh::closest_point`] by testing every primitive: the reference.
    pub fn closest_point<P: ClosestPoints + ?Sized>(
        &self,
        prims: &P,
        p: Vec3,
        max_distance: f32,
    ) -> Option<PointHit> {
        let limit = limit_of(p, max_distance)?;
        let q = p.as_dvec3();
        let mut best = None;
        for i in 0..prims.len() as u32 {
            Best::offer(&mut best, limit, prims.closest_point(i, q), i);
        }
        Best::answer(best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BuildOptions, BuilderKind, SplitMix64, Triangle};

    fn soup(n: usize, seed: u64) -> TriangleMesh {
        let mut rng = SplitMix64::new(seed);
        let mut f = || rng.next_f32();
        TriangleMesh::new(
            (0..n)
                .map(|_| {
                    let c = Vec3::new(f(), f(), f()) * 10.0;
                    let e = |f: &mut dyn FnMut() -> f32| Vec3::new(f(), f(), f()) - 0.5;
                    Triangle::new(c, c + e(&mut f), c + e(&mut f))
                })
                .collect(),
        )
    }

    #[test]
    fn every_builder_gives_brute_forces_closest_point() {
        let mesh = soup(500, 11);
        let mut rng = SplitMix64::new(5);
        let points: Vec<Vec3> = (0..300)
            .map(|_| Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 14.0 - 2.0)
            .collect();
        for &kind in BuilderKind::ALL {
            let bvh = Bvh::build_primitives(&mesh, &BuildOptions::new(kind)).unwrap();
            for &p in &points {
                for max in [f32::INFINITY, 0.5] {
                    let want = Brute.closest_point(&mesh, p, max);
                    assert_eq!(bvh.closest_point(&mesh, p, max), want, "{kind} at {p}");
                    if max.is_finite() {
                        assert!(want.is_none_or(|h| h.distance <= max));
                    }
                }
            }
            let batch = bvh
                .closest_points(&mesh, &points, f32::INFINITY, &BatchOptions::threads(2))
                .unwrap();
            for (p, got) in points.iter().zip(&batch.answers) {
                assert_eq!(*got, Brute.closest_point(&mesh, *p, f32::INFINITY));
            }
        }
    }

    #[test]
    fn a_point_on_the_surface_is_its_own_closest_point() {
        let mesh = soup(200, 2);
        let bvh = Bvh::build_primitives(&mesh, &BuildOptions::default()).unwrap();
        for (i, t) in mesh.triangles.iter().enumerate().step_by(7) {
            let p = t.centroid();
            let h = bvh.closest_point(&mesh, p, f32::INFINITY).unwrap();
            assert!(h.distance <= 1e-5, "triangle {i}: {}", h.distance);
        }
    }

    #[test]
    fn nothing_for_bad_points_limits_and_empty_sets() {
        let mesh = soup(20, 1);
        let bvh = Bvh::build_primitives(&mesh, &BuildOptions::default()).unwrap();
        assert_eq!(bvh.closest_point(&mesh, Vec3::NAN, f32::INFINITY), None);
        assert_eq!(
            bvh.closest_point(&mesh, Vec3::splat(f32::INFINITY), 1.0),
            None
        );
        assert_eq!(bvh.closest_point(&mesh, Vec3::ZERO, -1.0), None);
        assert_eq!(bvh.closest_point(&mesh, Vec3::ZERO, f32::NAN), None);
        assert_eq!(bvh.closest_point(&mesh, Vec3::splat(1e6), 1.0), None);
        let empty = TriangleMesh::default();
        let none = Bvh::build_primitives(&empty, &BuildOptions::default()).unwrap();
        assert_eq!(none.closest_point(&empty, Vec3::ZERO, f32::INFINITY), None);
        assert_eq!(Brute.closest_point(&empty, Vec3::ZERO, f32::INFINITY), None);
    }
}
