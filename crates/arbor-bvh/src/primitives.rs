//! The interface between a tree and the geometry it indexes.

use glam::Vec3;

use crate::{Aabb, Bvh, Hit, OrderedBvh, PreparedRay, Structure, Triangle};

/// A set of primitives a tree can be built over and queried against.
///
/// The tree never owns geometry: it stores indices `0..len()` into the caller's set, and a
/// query calls [`Primitives::intersect`] for each candidate.
pub trait Primitives: Sync {
    /// Number of primitives.
    fn len(&self) -> usize;

    /// Whether there are no primitives.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The box of primitive `i`. A primitive with a non-finite coordinate must report a
    /// non-finite box so that building refuses it.
    fn bounds(&self, i: usize) -> Aabb;

    /// For spatial splits (`sbvh`): the boxes of primitive `i`'s parts on either side of the
    /// plane `x[axis] = pos`, each within `within` (the box of the part already cut out), or
    /// `None` when the primitive is not to be split: it then goes whole to one side. Must be
    /// conservative: every point of the primitive on a side lies in that side's box. `None`
    /// unless overridden (spheres and instances stay whole).
    fn split_bounds(&self, i: usize, axis: usize, pos: f32, within: &Aabb) -> Option<(Aabb, Aabb)> {
        let _ = (i, axis, pos, within);
        None
    }

    /// The point builders sort and split primitive `i` by; the box centre unless overridden.
    ///
    /// Triangles keep the box centre too (as Embree bins them), not their corners' mean: a
    /// long thin triangle's mean sits near its two close corners, far from the middle of the
    /// box a split has to place, and binning by it put boxes that overlap on both sides of
    /// planes. Measured on the eight shared scenes, 8-wide trees: the box centre lowered the
    /// SAH cost of every builder's tree on all of them but suzanne's `sah` and `sweep` trees
    /// (968 triangles, whose 8-wide cost moves by 15 % with the bin count either way): `lbvh`
    /// by 5 to 33 % (conference 39.6 to 26.4), `sah` by 1 to 9 %, `midpoint` by 7 to 33 %.
    fn centroid(&self, i: usize) -> Vec3 {
        self.bounds(i).center()
    }

    /// [`Primitives::bounds`] and [`Primitives::centroid`] of primitive `i` together, as the
    /// builders read them. Must equal the two: a set whose centroid is its box's centre
    /// overrides it to take the box once (the renderer's scenes: the box was computed twice
    /// a triangle, a call each, in the build's first pass).
    #[inline]
    fn bounds_and_centroid(&self, i: usize) -> (Aabb, Vec3) {
        (self.bounds(i), self.centroid(i))
    }

    /// Intersect primitive `i` with the ray up to `hit.t`, as primitive `id`: when the hit
    /// is accepted by [`Hit::accepts`] (with the ray's instance and `id`), write it with
    /// `prim = id` and return `true`. `id` is `i` except where a layout has copied the
    /// primitives into another order ([`crate::LeafOrdered`]) and reports the original index.
    fn intersect_as(&self, i: u32, id: u32, ray: &PreparedRay, hit: &mut Hit) -> bool;

    /// [`Primitives::intersect_as`] primitive `i` as `ids[i]`: how a leaf-ordered copy tests
    /// its primitives. A set may read `ids` only when the ray hits (triangles do).
    #[inline(always)]
    fn intersect_as_listed(&self, i: u32, ids: &[u32], ray: &PreparedRay, hit: &mut Hit) -> bool {
        self.intersect_as(i, ids[i as usize], ray, hit)
    }

    /// [`Primitives::intersect_as`] primitive `i` as itself.
    #[inline(always)]
    fn intersect(&self, i: u32, ray: &PreparedRay, hit: &mut Hit) -> bool {
        self.intersect_as(i, i, ray, hit)
    }

    /// Whether primitive `i` blocks the ray before `hit.t`, for any-hit queries: like
    /// [`Primitives::intersect_as`], but a composite primitive (an instance of a whole tree)
    /// may stop at the first thing it finds rather than look for the nearest.
    #[inline(always)]
    fn occlude_as(&self, i: u32, id: u32, ray: &PreparedRay, hit: &mut Hit) -> bool {
        self.intersect_as(i, id, ray, hit)
    }

    /// [`Primitives::occlude_as`] primitive `i` as `ids[i]`.
    #[inline(always)]
    fn occlude_as_listed(&self, i: u32, ids: &[u32], ray: &PreparedRay, hit: &mut Hit) -> bool {
        self.intersect_as_listed(i, ids, ray, hit)
    }

    /// The test a traversal runs on primitive `i`: [`Primitives::occlude_as`] for an any-hit
    /// query (`ANY`), [`Primitives::intersect_as`] for a closest-hit one.
    #[inline(always)]
    fn test<const ANY: bool>(&self, i: u32, ray: &PreparedRay, hit: &mut Hit) -> bool {
        if ANY {
            self.occlude_as(i, i, ray, hit)
        } else {
            self.intersect_as(i, i, ray, hit)
        }
    }
}

/// A primitive set that can copy itself into another order, for the leaf-ordered layout.
pub trait Permute: Primitives + Sized {
    /// The primitives in the order `order` lists them (`order` is a permutation of
    /// `0..len()`), and for each position of `order` the index its primitive has in the copy.
    /// A set of one kind returns the identity; a set that keeps kinds apart (triangles, then
    /// spheres) keeps each kind in the given order and says where each one went.
    fn permuted(&self, order: &[u32]) -> (Self, Vec<u32>);

    /// Bytes the set takes in memory, as the benchmark counts a layout's copy.
    fn bytes(&self) -> usize;

    /// The triangles, when the set holds triangles only and index `i` is `triangles[i]`:
    /// wide trees then test them four at a time in SIMD blocks.
    fn as_triangles(&self) -> Option<&[Triangle]> {
        None
    }

    /// The leaf-ordered structure of a tree built over this set: [`OrderedBvh`] over a
    /// [`Permute::permuted`] copy. A set of several kinds that holds only one may return a
    /// copy of a plainer type that tests its primitives without asking which kind each is.
    fn leaf_ordered(&self, bvh: Bvh) -> Box<dyn Structure<Self>>
    where
        Self: Send + Sync + 'static,
    {
        Box::new(OrderedBvh::new(bvh, self))
    }
}

/// Triangles by their corners, indexed in the order given (file order for a loaded mesh).
#[derive(Clone, Debug, Default)]
pub struct TriangleMesh {
    pub triangles: Vec<Triangle>,
}

impl TriangleMesh {
    pub fn new(triangles: Vec<Triangle>) -> Self {
        Self { triangles }
    }

    /// [`crate::Accel::build_with_layout`] over this mesh. The same call, compiled once
    /// here: a generic build compiles every tree's traversal, for every ISA, again in each
    /// crate that calls it (a release build shares no generic code between crates), and
    /// everything a built accelerator runs goes through its structure's table, which is
    /// made where it is built.
    #[inline(never)]
    pub fn build_accel(
        &self,
        kind: crate::AccelKind,
        options: &crate::BuildOptions,
        layout: crate::Layout,
    ) -> Result<crate::Accel<Self>, crate::BuildError> {
        crate::Accel::build_with_layout(kind, self, options, layout)
    }

    /// [`crate::Accel::build_on`] over this mesh, compiled once here (as
    /// [`TriangleMesh::build_accel`]).
    #[inline(never)]
    pub fn build_accel_on(
        &self,
        kind: crate::AccelKind,
        options: &crate::BuildOptions,
        layout: crate::Layout,
        isa: crate::Isa,
    ) -> Result<crate::Accel<Self>, crate::BuildError> {
        crate::Accel::build_on(kind, self, options, layout, isa)
    }
}

/// The box of a triangle, or a NaN box when a corner is not finite (so that builders refuse
/// it rather than silently dropping the bad corner, as `min`/`max` would).
#[inline(always)]
pub fn triangle_bounds(t: &Triangle) -> Aabb {
    // The corners in SIMD registers: their nine coordinates checked with one branch, not
    // nine, and combined by the plain comparisons of `Aabb::union_point` (the same box, bit
    // for bit, as `Triangle::bounds`). The fold over scalar components, with the 36-byte
    // triangle read a float at a time, made the builders' first pass over the triangles
    // four times as slow (conference's centroids, 1 thread: 5.9 ms, now 1.3). Not in
    // `Triangle::bounds`: the traversal's hit test builds its triangle from a block's lanes,
    // a float at a time, and there the conversions cost 2 to 3 % more instructions a ray
    // (callgrind, sibenik, incoherent rays).
    use glam::Vec3A;
    let [a, b, c] = t.v.map(Vec3A::from);
    if (a.is_finite_mask() & b.is_finite_mask() & c.is_finite_mask()).all() {
        // On x86-64 glam's `min` and `max` are `minps` and `maxps`: exactly `x < y ? x : y`
        // and `x > y ? x : y`.
        #[cfg(target_arch = "x86_64")]
        let (lesser, greater) = (Vec3A::min, Vec3A::max);
        #[cfg(not(target_arch = "x86_64"))]
        let (lesser, greater) = (
            |x: Vec3A, y: Vec3A| Vec3A::select(x.cmplt(y), x, y),
            |x: Vec3A, y: Vec3A| Vec3A::select(x.cmpgt(y), x, y),
        );
        Aabb::new(
            lesser(lesser(a, b), c).into(),
            greater(greater(a, b), c).into(),
        )
    } else {
        Aabb::new(Vec3::NAN, Vec3::NAN)
    }
}

impl Primitives for TriangleMesh {
    fn len(&self) -> usize {
        self.triangles.len()
    }

    #[inline]
    fn bounds(&self, i: usize) -> Aabb {
        triangle_bounds(&self.triangles[i])
    }

    #[inline]
    fn bounds_and_centroid(&self, i: usize) -> (Aabb, Vec3) {
        let b = self.bounds(i);
        (b, b.center())
    }

    fn split_bounds(&self, i: usize, axis: usize, pos: f32, within: &Aabb) -> Option<(Aabb, Aabb)> {
        self.triangles[i].split_bounds(axis, pos, within)
    }

    #[inline(always)]
    fn intersect_as(&self, i: u32, id: u32, ray: &PreparedRay, hit: &mut Hit) -> bool {
        self.triangles[i as usize].intersect_hit(ray, id, hit)
    }

    #[inline(always)]
    fn intersect_as_listed(&self, i: u32, ids: &[u32], ray: &PreparedRay, hit: &mut Hit) -> bool {
        self.triangles[i as usize].intersect_hit_lazy(ray, || ids[i as usize], hit)
    }
}

impl Permute for TriangleMesh {
    fn permuted(&self, order: &[u32]) -> (Self, Vec<u32>) {
        let triangles = order.iter().map(|&i| self.triangles[i as usize]).collect();
        (Self { triangles }, (0..order.len() as u32).collect())
    }

    fn bytes(&self) -> usize {
        std::mem::size_of_val(&self.triangles[..])
    }

    fn as_triangles(&self) -> Option<&[Triangle]> {
        Some(&self.triangles)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The builders' box of a triangle is `Triangle::bounds`' bit for bit (zeros of both
    /// signs and repeated coordinates among the corners), and NaN where a corner is not
    /// finite.
    #[test]
    fn triangle_bounds_are_the_folds_box() {
        let mut rng = crate::SplitMix64::new(5);
        let mut coordinate = || match rng.next_u64() % 6 {
            0 => 0.0,
            1 => -0.0,
            2 => 1.0,
            _ => (rng.next_f32() - 0.5) * 1e3,
        };
        let bits = |b: Aabb| [b.min.to_array(), b.max.to_array()].map(|v| v.map(f32::to_bits));
        for _ in 0..20_000 {
            let mut corner = || Vec3::new(coordinate(), coordinate(), coordinate());
            let t = Triangle::new(corner(), corner(), corner());
            assert_eq!(bits(triangle_bounds(&t)), bits(t.bounds()), "{t:?}");
        }
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let t = Triangle::new(Vec3::ZERO, Vec3::new(1.0, bad, 0.0), Vec3::ONE);
            assert!(triangle_bounds(&t).min.is_nan(), "{bad}");
        }
    }
}
