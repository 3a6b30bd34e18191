//! All hits along a ray: every primitive the segment crosses, nearest first, each once, at
//! most a given number. (A primitive in several leaves, cut by spatial splits, is listed
//! once.)
//!
//! The traversal visits every box the segment enters, culling only by the segment's own end
//! or, once `max_hits` hits are held, by the farthest of them: a farther box can add nothing.
//! Ties are ordered as [`crate::Hit::accepts`] orders them (distance, instance, primitive), so
//! a tree and brute force list the same hits in the same order.

use super::batch::{run, BatchError, BatchOptions, Batched};
use crate::bvh::traverse::{cull_limit, BinaryTree, Flat, TraversalStack, Visit};
use crate::{Brute, Bvh, Hit, PreparedRay, Primitives, Ray};

/// The hits held so far, sorted, at most `cap`.
struct Held {
    hits: Vec<Hit>,
    cap: usize,
}

impl Held {
    fn new(cap: usize) -> Self {
        Self {
            hits: Vec::new(),
            cap,
        }
    }

    /// The distance beyond which nothing can enter the list.
    fn limit(&self, r: &PreparedRay) -> f32 {
        if self.hits.len() < self.cap {
            r.ray.tmax
        } else {
            self.hits.last().map_or(r.ray.tmax, |h| h.t)
        }
    }

    /// Test primitive `i` alone and keep its hit if it makes the list.
    fn test<P: Primitives + ?Sized>(&mut self, prims: &P, i: u32, r: &PreparedRay) {
        let mut h = Hit::none(self.limit(r));
        if !prims.intersect(i, r, &mut h) {
            return;
        }
        // After every held hit that comes before this one.
        let at = self
            .hits
            .partition_point(|x| h.accepts(x.t, x.instance, x.prim));
        // A primitive cut by spatial splits sits in several leaves, and gives the same hit
        // in each: that hit is then already held, right where this one would go.
        let held = self
            .hits
            .get(at)
            .is_some_and(|x| (x.t, x.instance, x.prim) == (h.t, h.instance, h.prim));
        if at < self.cap && !held {
            self.hits.insert(at, h);
            self.hits.truncate(self.cap);
        }
    }

    fn answer(self, r: &PreparedRay) -> Vec<Hit> {
        self.hits.into_iter().map(|h| r.to_ray_units(h)).collect()
    }
}

fn all<T: BinaryTree, P: Primitives + ?Sized>(
    tree: &T,
    prims: &P,
    ray: &Ray,
    max_hits: usize,
) -> Vec<Hit> {
    let (Some(r), Some(root)) = (PreparedRay::new(ray), tree.root()) else {
        return Vec::new();
    };
    if max_hits == 0 {
        return Vec::new();
    }
    let mut held = Held::new(max_hits);
    // Depth first, the first child next and the second on the stack, which then holds at
    // most one entry a level, as the closest-hit traversal's does.
    let mut stack = T::Stack::default();
    let mut next = Some(root);
    while let Some(node) = next.take().or_else(|| stack.pop().map(|(n, _)| n)) {
        let limit = cull_limit(held.limit(&r));
        if tree.bounds(node).intersect(&r, limit).is_none() {
            continue;
        }
        match tree.visit(node) {
            Visit::Inner(a, b) => {
                stack.push((b, 0.0));
                next = Some(a);
            }
            Visit::Leaf(leaf) => {
                leaf.any(|i| {
                    held.test(prims, i, &r);
                    false
                });
            }
        }
    }
    held.answer(&r)
}

impl Bvh {
    /// Every hit of the ray segment on `prims` (the set this tree was built over), nearest
    /// first, at most `max_hits` (the nearest ones). An invalid ray has none.
    pub fn all_hits<P: Primitives + ?Sized>(
        &self,
        prims: &P,
        ray: &Ray,
        max_hits: usize,
    ) -> Vec<Hit> {
        all(&Flat::<false>::of(self), prims, ray, max_hits)
    }

    /// [`Bvh::all_hits`] of many rays, in parallel, answers in input order.
    pub fn all_hits_batch<P: Primitives + Sync + ?Sized>(
        &self,
        prims: &P,
        rays: &[Ray],
        max_hits: usize,
        options: &BatchOptions,
    ) -> Result<Batched<Vec<Hit>>, BatchError> {
        run(rays, options, |ray, _| self.all_hits(prims, ray, max_hits))
    }
}

impl Brute {
    /// [`Bvh::all_hits`] by testing every primitive: the reference.
    pub fn all_hits<P: Primitives + ?Sized>(
        &self,
        prims: &P,
        ray: &Ray,
        max_hits: usize,
    ) -> Vec<Hit> {
        let Some(r) = PreparedRay::new(ray) else {
            return Vec::new();
        };
        let mut held = Held::new(max_hits);
        for i in 0..prims.len() as u32 {
            held.test(prims, i, &r);
        }
        held.answer(&r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BuildOptions, BuilderKind, SplitMix64, Triangle, TriangleMesh, Vec3};

    /// Parallel squares one unit apart along z, each of two triangles, all crossed by rays
    /// along z; plus a random soup.
    fn layers_and_soup() -> TriangleMesh {
        let mut t = Vec::new();
        for k in 0..6 {
            let z = k as f32;
            let (a, b, c, d) = (
                Vec3::new(-1.0, -1.0, z),
                Vec3::new(1.0, -1.0, z),
                Vec3::new(1.0, 1.0, z),
                Vec3::new(-1.0, 1.0, z),
            );
            t.push(Triangle::new(a, b, c));
            t.push(Triangle::new(a, c, d));
        }
        let mut rng = SplitMix64::new(9);
        let mut f = || rng.next_f32() * 4.0 - 2.0;
        for _ in 0..300 {
            let c = Vec3::new(f(), f(), f() + 2.5);
            t.push(Triangle::new(
                c,
                c + Vec3::new(f(), f(), f()) * 0.3,
                c + Vec3::new(f(), f(), f()) * 0.3,
            ));
        }
        TriangleMesh::new(t)
    }

    #[test]
    fn every_builder_lists_brute_forces_hits_in_order() {
        let mesh = layers_and_soup();
        let mut rng = SplitMix64::new(4);
        let rays: Vec<Ray> = (0..400)
            .map(|_| {
                let o = Vec3::new(rng.next_f32(), rng.next_f32(), -1.0) * 1.6
                    - Vec3::new(0.8, 0.8, 0.0);
                let d = Vec3::new(rng.next_f32() - 0.5, rng.next_f32() - 0.5, 1.0);
                Ray::new(o, d)
            })
            .collect();
        for &kind in BuilderKind::ALL {
            let bvh = Bvh::build_primitives(&mesh, &BuildOptions::new(kind)).unwrap();
            for ray in &rays {
                for cap in [usize::MAX, 3, 1] {
                    let want = Brute.all_hits(&mesh, ray, cap);
                    assert_eq!(bvh.all_hits(&mesh, ray, cap), want, "{kind} cap {cap}");
                    assert!(want.len() <= cap);
                    assert!(want.windows(2).all(|w| w[0].t <= w[1].t));
                    // The first is the closest hit.
                    use crate::Query;
                    assert_eq!(want.first().copied(), Brute.closest_hit(&mesh, ray));
                }
            }
        }
    }

    #[test]
    fn a_ray_through_the_layers_hits_each_once_nearest_first() {
        let mesh = layers_and_soup();
        let layers = TriangleMesh::new(mesh.triangles[..12].to_vec());
        let bvh = Bvh::build_primitives(&layers, &BuildOptions::default()).unwrap();
        // Beside the squares' diagonals: one triangle of each square, once.
        let ray = Ray::new(Vec3::new(0.3, -0.2, -1.0), Vec3::Z);
        let hits = bvh.all_hits(&layers, &ray, usize::MAX);
        let t: Vec<f32> = hits.iter().map(|h| h.t).collect();
        assert_eq!(t, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        // On the diagonals, the edge two triangles share: both (the watertight test counts an
        // edge as inside), each once, the lower index first at each distance.
        let edge = Ray::new(Vec3::new(0.3, 0.3, -1.0), Vec3::Z);
        let on_edge: Vec<(f32, u32)> = bvh
            .all_hits(&layers, &edge, usize::MAX)
            .iter()
            .map(|h| (h.t, h.prim))
            .collect();
        let want: Vec<(f32, u32)> = (0..12).map(|i| ((i / 2 + 1) as f32, i)).collect();
        assert_eq!(on_edge, want);
        let batch = bvh
            .all_hits_batch(&layers, &[ray, ray], 2, &BatchOptions::threads(2))
            .unwrap();
        assert_eq!(batch.answers, vec![hits[..2].to_vec(), hits[..2].to_vec()]);
        assert!(bvh.all_hits(&layers, &ray, 0).is_empty());
        assert!(bvh
            .all_hits(&layers, &Ray::new(Vec3::ZERO, Vec3::ZERO), 5)
            .is_empty());
    }
}
