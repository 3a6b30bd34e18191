//! Instances: copies of whole trees placed in a scene by affine transforms, the two-level
//! structure of every production tracer (Embree's instances, OptiX's and pbrt's
//! `ObjectInstance`).
//!
//! A [`BottomLevel`] is a primitive set with its own acceleration structure, built once, in
//! its own space. An [`Instance`] places one of them with a transform (and keeps its inverse).
//! [`Instances`] is a primitive set whose primitives are instances: its box of an instance is
//! the bottom level's box carried into the scene, and its intersection test moves the ray into
//! the instance's space and continues the search in the bottom level's tree. Any structure
//! built over [`Instances`] (any builder, any width) is then the top-level tree, and its hits
//! carry the instance id beside the bottom level's primitive.
//!
//! An instance answers as one primitive: its nearest hit (closest-hit queries) or its first
//! (any-hit queries). So the all-hits query over a top level lists at most one hit an
//! instance, the nearest; a caller who needs every crossing of an instanced mesh asks its
//! bottom level with the ray moved into its space.
//!
//! Exactness: where an instance's transform is the identity, or a translation only, the ray
//! keeps its direction and only its origin moves, so the triangle test sees exactly the values
//! it would see on the scene flattened into one mesh whenever those sums are exact (a
//! translation by a power of two of coordinates on a coarser grid); other transforms round the
//! moved ray, so answers agree with the flattened scene within the benchmark's agreement rule.

use std::fmt;
use std::sync::Arc;

use glam::{Affine3A, Vec3, Vec3A};

use crate::accel::Accel;
use crate::{Aabb, Hit, Permute, PreparedRay, Primitives, Query, Ray, Triangle, TriangleMesh};

/// A primitive set in its own space, with the structure that answers queries over it.
pub struct BottomLevel<P: Primitives> {
    pub prims: P,
    pub accel: Accel<P>,
    /// The box of every primitive, in the set's own space.
    bounds: Aabb,
}

impl<P: Primitives> BottomLevel<P> {
    /// A bottom level over `prims`, traced with `accel` (built over `prims`).
    pub fn new(prims: P, accel: Accel<P>) -> Self {
        let bounds = (0..prims.len()).fold(Aabb::EMPTY, |b, i| b.union(prims.bounds(i)));
        Self {
            prims,
            accel,
            bounds,
        }
    }

    /// The box around all of its primitives, in its own space.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// Bytes of its structure (any copy of the primitives it keeps included).
    pub fn bytes(&self) -> usize {
        self.accel.bytes()
    }
}

impl<P: Primitives> fmt::Debug for BottomLevel<P> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("BottomLevel")
            .field("primitives", &self.prims.len())
            .field("accel", &self.accel)
            .finish()
    }
}

/// What an instance's transform does to a ray, from the cheapest to move to the dearest.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Motion {
    /// The identity: the ray is used as it is.
    Identity,
    /// A translation only: the ray's origin moves; its direction, and so every value the
    /// prepared ray derives from it, stays.
    Translation,
    /// Any other affine map: origin and direction are transformed and the ray prepared anew.
    Affine,
}

/// One placed copy of a bottom level: which one, where, and under what id its hits report.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Instance {
    /// Instance space to world space.
    pub transform: Affine3A,
    /// World space to instance space: what rays go through.
    pub inverse: Affine3A,
    /// The bottom level it places (an index into [`Instances::bottom_levels`]).
    pub object: u32,
    /// The id its hits carry in [`Hit::instance`]: its index in the list it was made with.
    pub id: u32,
    motion: Motion,
}

/// Why a set of instances could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InstanceError {
    #[error("instance {instance} places bottom level {object}, but there are only {count}")]
    NoSuchObject {
        instance: usize,
        object: u32,
        count: usize,
    },
    #[error("instance {instance} has a transform with a non-finite entry")]
    NotFinite { instance: usize },
    #[error(
        "instance {instance} has a transform that cannot be inverted (a zero or near-zero \
         scale flattens the mesh)"
    )]
    Singular { instance: usize },
    #[error("{0} instances; at most 2^32 - 1 can be told apart")]
    TooMany(usize),
}

impl Instance {
    /// Bottom level `object` placed by `transform`. The id is set when the instance joins a
    /// set ([`Instances::new`]).
    pub fn new(object: u32, transform: Affine3A) -> Self {
        let motion = if transform == Affine3A::IDENTITY {
            Motion::Identity
        } else if transform.matrix3 == glam::Mat3A::IDENTITY {
            Motion::Translation
        } else {
            Motion::Affine
        };
        let inverse = match motion {
            Motion::Identity => Affine3A::IDENTITY,
            // Exactly the negated translation, not a rounded matrix inverse.
            Motion::Translation => Affine3A::from_translation(-Vec3::from(transform.translation)),
            Motion::Affine => transform.inverse(),
        };
        Self {
            transform,
            inverse,
            object,
            id: 0,
            motion,
        }
    }

    /// Bottom level `object` moved by `offset`.
    pub fn translated(object: u32, offset: Vec3) -> Self {
        Self::new(object, Affine3A::from_translation(offset))
    }

    /// The world-space point of a point of its bottom level (the shading point of a hit): a
    /// plain sum for a translation, as the flattened scene computes it.
    pub fn point(&self, p: Vec3) -> Vec3 {
        match self.motion {
            Motion::Identity => p,
            Motion::Translation => p + Vec3::from(self.transform.translation),
            Motion::Affine => self.transform.transform_point3(p),
        }
    }

    /// The world-space direction of a surface normal of its bottom level: by the inverse
    /// transpose, so that it stays perpendicular to the surface under non-uniform scale. Not
    /// normalised.
    pub fn normal(&self, n: Vec3) -> Vec3 {
        Vec3::from(self.inverse.matrix3.transpose() * Vec3A::from(n))
    }

    /// The ray in this instance's space, its hits to carry this instance's id, or `None`
    /// when the moved ray cannot hit anything. `tmax` bounds the search (the best hit so
    /// far, in units of `ray.ray`).
    #[inline(always)]
    fn local_ray(&self, ray: &PreparedRay, tmax: f32) -> Option<PreparedRay> {
        let mut local = match self.motion {
            // The same prepared ray, in the units of `ray.ray` (which its `t_unit` relates to
            // the caller's ray, a conversion the world query makes, not this one).
            Motion::Identity => PreparedRay {
                t_unit: 1.0,
                ..*ray
            },
            Motion::Translation => {
                let mut r = PreparedRay {
                    t_unit: 1.0,
                    ..*ray
                };
                r.ray.origin += Vec3::from(self.inverse.translation);
                r
            }
            Motion::Affine => {
                let r = Ray::segment(
                    self.inverse.transform_point3(ray.ray.origin),
                    self.inverse.transform_vector3(ray.ray.dir),
                    ray.ray.tmin,
                    tmax,
                );
                // `t` of the moved ray is `t` of the world ray (an affine map keeps the
                // parameter), up to the power of two by which `new` may rescale a direction
                // it would not otherwise trace exactly (its `t_unit`).
                PreparedRay::new(&r)?
            }
        };
        local.instance = self.id;
        Some(local)
    }

    /// The box of `object_bounds` (a box in this instance's space) in world space, widened
    /// by a few units in the last place so that rounding in the corners' transform cannot
    /// make a ray miss the box of geometry it hits in the instance's space.
    fn world_bounds(&self, object_bounds: Aabb) -> Aabb {
        if object_bounds.is_empty() {
            return object_bounds;
        }
        let (lo, hi) = (object_bounds.min, object_bounds.max);
        let corners = (0..8).map(|c| {
            let p = Vec3::new(
                if c & 1 == 0 { lo.x } else { hi.x },
                if c & 2 == 0 { lo.y } else { hi.y },
                if c & 4 == 0 { lo.z } else { hi.z },
            );
            self.transform.transform_point3(p)
        });
        let b = Aabb::from_points(corners);
        if self.motion == Motion::Identity {
            return b;
        }
        let pad = b.min.abs().max(b.max.abs()) * (8.0 * f32::EPSILON);
        Aabb::new(b.min - pad, b.max + pad)
    }
}

/// Instances of bottom levels, as a primitive set: primitive `i` is instance `i`, its box the
/// bottom level's box in world space. Build any structure over it for the top level.
///
/// The bottom levels are shared (an [`Arc`]), so the leaf-ordered copy a top-level tree keeps
/// copies only the instances, never the geometry.
pub struct Instances<P: Primitives> {
    bottom: Arc<[BottomLevel<P>]>,
    list: Vec<Instance>,
}

impl<P: Primitives> Clone for Instances<P> {
    fn clone(&self) -> Self {
        Self {
            bottom: Arc::clone(&self.bottom),
            list: self.list.clone(),
        }
    }
}

impl<P: Primitives> fmt::Debug for Instances<P> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Instances")
            .field("bottom_levels", &self.bottom.len())
            .field("instances", &self.list.len())
            .finish()
    }
}

impl<P: Primitives> Default for Instances<P> {
    fn default() -> Self {
        Self {
            bottom: Arc::from(Vec::new()),
            list: Vec::new(),
        }
    }
}

impl<P: Primitives> Instances<P> {
    /// `list` placing `bottom` levels; each instance's id becomes its index in `list`.
    /// Refuses an instance of a bottom level that is not there and transforms that are not
    /// finite or not invertible.
    pub fn new(
        bottom: impl Into<Arc<[BottomLevel<P>]>>,
        mut list: Vec<Instance>,
    ) -> Result<Self, InstanceError> {
        let bottom = bottom.into();
        if list.len() >= u32::MAX as usize {
            return Err(InstanceError::TooMany(list.len()));
        }
        for (i, inst) in list.iter_mut().enumerate() {
            if inst.object as usize >= bottom.len() {
                return Err(InstanceError::NoSuchObject {
                    instance: i,
                    object: inst.object,
                    count: bottom.len(),
                });
            }
            if !inst.transform.is_finite() {
                return Err(InstanceError::NotFinite { instance: i });
            }
            let det = inst.transform.matrix3.determinant();
            if !inst.inverse.is_finite() || det == 0.0 || !det.is_finite() {
                return Err(InstanceError::Singular { instance: i });
            }
            inst.id = i as u32;
        }
        Ok(Self { bottom, list })
    }

    /// The bottom levels the instances place.
    pub fn bottom_levels(&self) -> &[BottomLevel<P>] {
        &self.bottom
    }

    /// The instances, in the order given (instance `i` has id `i`).
    pub fn instances(&self) -> &[Instance] {
        &self.list
    }

    /// The instance with id `id`, where this set is the one the ids were given in.
    pub fn instance(&self, id: u32) -> Option<&Instance> {
        self.list.get(id as usize)
    }

    /// The same bottom levels placed anew: `list` as in [`Instances::new`]. Rigid motion
    /// changes only this, so the bottom levels' trees are kept.
    pub fn with_instances(&self, list: Vec<Instance>) -> Result<Self, InstanceError> {
        Self::new(Arc::clone(&self.bottom), list)
    }

    /// Bytes of the bottom levels' structures, each counted once however often it is placed.
    pub fn bottom_bytes(&self) -> usize {
        self.bottom.iter().map(BottomLevel::bytes).sum()
    }

    /// Primitives seen in the scene: each bottom level's count times its instances.
    pub fn primitives_seen(&self) -> usize {
        self.list
            .iter()
            .map(|i| self.bottom[i.object as usize].prims.len())
            .sum()
    }

    #[inline(always)]
    fn search<const ANY: bool>(&self, i: u32, ray: &PreparedRay, hit: &mut Hit) -> bool {
        let inst = &self.list[i as usize];
        let Some(local) = inst.local_ray(ray, hit.t) else {
            return false;
        };
        let bottom = &self.bottom[inst.object as usize];
        // The bottom level searches in its ray's units; the best hit so far comes along so
        // that only nearer hits (or ties with lower ids) replace it.
        let mut local_hit = *hit;
        local_hit.t = hit.t / local.t_unit;
        let found = if ANY {
            bottom
                .accel
                .any_hit_from(&bottom.prims, &local, &mut local_hit, None)
        } else {
            bottom
                .accel
                .closest_hit_from(&bottom.prims, &local, &mut local_hit, None)
        };
        if found {
            *hit = local.to_ray_units(local_hit);
        }
        found
    }
}

impl Instances<TriangleMesh> {
    /// The scene as one mesh: every instance's triangles carried into world space, instance
    /// after instance, each in its bottom level's order. The triangle of hit `(instance,
    /// prim)` is at `offsets[instance] + prim`, and the order of those indices is the order
    /// of `(instance, prim)`, so ties settle alike in both.
    pub fn flattened(&self) -> (TriangleMesh, Vec<usize>) {
        let mut triangles = Vec::with_capacity(self.primitives_seen());
        let mut offsets = Vec::with_capacity(self.list.len());
        for inst in &self.list {
            offsets.push(triangles.len());
            let map = |p: Vec3| inst.point(p);
            triangles.extend(
                self.bottom[inst.object as usize]
                    .prims
                    .triangles
                    .iter()
                    .map(|t| Triangle::new(map(t.v[0]), map(t.v[1]), map(t.v[2]))),
            );
        }
        (TriangleMesh::new(triangles), offsets)
    }
}

impl<P: Primitives + Send> Primitives for Instances<P> {
    fn len(&self) -> usize {
        self.list.len()
    }

    fn bounds(&self, i: usize) -> Aabb {
        let inst = &self.list[i];
        inst.world_bounds(self.bottom[inst.object as usize].bounds)
    }

    /// The nearest hit in instance `i`: its primitive as `prim`, the instance id as
    /// `instance` (the top level's `id` is not what a hit reports).
    #[inline]
    fn intersect_as(&self, i: u32, _id: u32, ray: &PreparedRay, hit: &mut Hit) -> bool {
        self.search::<false>(i, ray, hit)
    }

    #[inline]
    fn occlude_as(&self, i: u32, _id: u32, ray: &PreparedRay, hit: &mut Hit) -> bool {
        self.search::<true>(i, ray, hit)
    }

    #[inline]
    fn occlude_as_listed(&self, i: u32, _ids: &[u32], ray: &PreparedRay, hit: &mut Hit) -> bool {
        self.search::<true>(i, ray, hit)
    }
}

impl<P: Primitives + Send + Sync> Permute for Instances<P> {
    fn permuted(&self, order: &[u32]) -> (Self, Vec<u32>) {
        let list = order.iter().map(|&i| self.list[i as usize]).collect();
        let copy = Self {
            bottom: Arc::clone(&self.bottom),
            list,
        };
        (copy, (0..order.len() as u32).collect())
    }

    /// The instances only: the bottom levels are shared, and counted by
    /// [`Instances::bottom_bytes`].
    fn bytes(&self) -> usize {
        std::mem::size_of_val(&self.list[..])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{AccelKind, Brute, BuildOptions, BuilderKind, Isa, Layout, SplitMix64};
    use glam::Quat;

    /// A value on the grid of 1/64 in [-scale, scale]: sums of such values and powers of
    /// two up to 64 are exact in f32, which makes translated instances bit-exact.
    fn grid(r: &mut SplitMix64, scale: f32) -> f32 {
        ((r.next_f32() * 2.0 - 1.0) * scale * 64.0).round() / 64.0
    }

    fn grid_point(r: &mut SplitMix64, scale: f32) -> Vec3 {
        Vec3::new(grid(r, scale), grid(r, scale), grid(r, scale))
    }

    /// Small triangles on the grid in a cube of side 4 about the origin.
    fn mesh(seed: u64, n: usize) -> TriangleMesh {
        let mut r = SplitMix64::new(seed);
        TriangleMesh::new(
            (0..n)
                .map(|_| {
                    let c = grid_point(&mut r, 2.0);
                    Triangle::new(c, c + grid_point(&mut r, 0.5), c + grid_point(&mut r, 0.5))
                })
                .collect(),
        )
    }

    fn bottom(seed: u64, n: usize, kind: AccelKind) -> BottomLevel<TriangleMesh> {
        let m = mesh(seed, n);
        let accel = Accel::build_on(
            kind,
            &m,
            &BuildOptions::default(),
            Layout::default(),
            Isa::best(),
        )
        .unwrap();
        BottomLevel::new(m, accel)
    }

    /// Rays from the grid towards grid points near the instances' places, so that most of
    /// them pass through one.
    fn rays(seed: u64, n: usize, instances: &Instances<TriangleMesh>) -> Vec<Ray> {
        let mut r = SplitMix64::new(seed);
        let list = instances.instances();
        (0..n)
            .map(|_| {
                let o = grid_point(&mut r, 40.0);
                let at = list[(r.next_u64() % list.len() as u64) as usize]
                    .transform
                    .translation;
                let to = (Vec3::from(at) * 64.0).round() / 64.0 + grid_point(&mut r, 2.0);
                Ray::new(o, to - o)
            })
            .collect()
    }

    /// The flattened answer of a hit on an instance: its triangle's index in the flat mesh.
    fn flat_index(h: &Hit, offsets: &[usize]) -> usize {
        offsets[h.instance as usize] + h.prim as usize
    }

    #[test]
    fn translated_instances_answer_bit_for_bit_like_the_flattened_scene() {
        // Two meshes, each placed at the origin (the identity) and moved by powers of two.
        let moves = [
            Vec3::ZERO,
            Vec3::new(8.0, 0.0, 0.0),
            Vec3::new(0.0, -16.0, 4.0),
            Vec3::new(-32.0, 8.0, 2.0),
            Vec3::new(0.5, 0.25, -8.0),
        ];
        for bottom_kind in [AccelKind::Bvh2, AccelKind::Bvh4, AccelKind::Bvh8] {
            let levels = vec![bottom(1, 300, bottom_kind), bottom(2, 200, AccelKind::Bvh2)];
            let list: Vec<Instance> = moves
                .iter()
                .enumerate()
                .map(|(i, &m)| Instance::translated(i as u32 % 2, m))
                .collect();
            let instances = Instances::new(levels, list).unwrap();
            let (flat, offsets) = instances.flattened();
            let rays = rays(7, 3000, &instances);
            let want: Vec<(Option<Hit>, bool)> = rays
                .iter()
                .map(|ray| (Brute.closest_hit(&flat, ray), Brute.any_hit(&flat, ray)))
                .collect();
            for &builder in BuilderKind::ALL {
                for top in [AccelKind::Bvh2, AccelKind::Bvh8, AccelKind::Brute] {
                    let tlas = Accel::build(top, &instances, &BuildOptions::new(builder)).unwrap();
                    let mut hits = 0;
                    for (ray, &(want, want_any)) in rays.iter().zip(&want) {
                        let got = tlas.closest_hit(&instances, ray);
                        match (want, got) {
                            (None, None) => {}
                            (Some(w), Some(g)) => {
                                hits += 1;
                                assert_eq!(w.prim as usize, flat_index(&g, &offsets));
                                assert_eq!((w.t, w.u, w.v), (g.t, g.u, g.v), "{ray:?}");
                                assert_eq!(w.instance, Hit::NO_INSTANCE);
                            }
                            (w, g) => panic!("{top:?} {builder:?}: {w:?} against {g:?}"),
                        }
                        assert_eq!(want_any, tlas.any_hit(&instances, ray), "{ray:?}");
                    }
                    assert!(hits > 300, "too few rays hit to test anything: {hits}");
                }
            }
        }
    }

    #[test]
    fn rotated_and_scaled_instances_agree_with_the_flattened_scene() {
        let levels = vec![bottom(3, 400, AccelKind::Bvh8)];
        let mut r = SplitMix64::new(11);
        let list: Vec<Instance> = (0..12)
            .map(|_| {
                let axis = Vec3::new(r.next_f32(), r.next_f32(), r.next_f32()) + 0.1;
                let t = Affine3A::from_scale_rotation_translation(
                    Vec3::new(0.5 + r.next_f32(), 0.5 + r.next_f32(), 0.5 + r.next_f32()),
                    Quat::from_axis_angle(axis.normalize(), 6.0 * r.next_f32()),
                    grid_point(&mut r, 10.0),
                );
                Instance::new(0, t)
            })
            .collect();
        let instances = Instances::new(levels, list).unwrap();
        let (flat, offsets) = instances.flattened();
        let d = flat
            .triangles
            .iter()
            .fold(Aabb::EMPTY, |b, t| b.union(t.bounds()))
            .extent()
            .length();
        let tlas = Accel::build(AccelKind::Bvh, &instances, &BuildOptions::default()).unwrap();
        let rays = rays(5, 4000, &instances);
        let (mut both, mut hit_mismatch, mut far, mut other_prim) = (0, 0, 0, 0);
        for ray in &rays {
            match (
                Brute.closest_hit(&flat, ray),
                tlas.closest_hit(&instances, ray),
            ) {
                (Some(w), Some(g)) => {
                    both += 1;
                    if (w.t - g.t).abs() > 1e-4 * d {
                        far += 1;
                    }
                    if w.prim as usize != flat_index(&g, &offsets) {
                        other_prim += 1;
                    }
                }
                (None, None) => {}
                _ => hit_mismatch += 1,
            }
            if Brute.any_hit(&flat, ray) != tlas.any_hit(&instances, ray) {
                hit_mismatch += 1;
            }
        }
        assert!(both > 500, "too few hits to test anything: {both}");
        // The agreement rule of the benchmark (99.99 %) allows none in this many rays; a
        // ray grazing an edge may still go to the neighbour, so allow a few in the count.
        assert!(
            hit_mismatch <= 1,
            "{hit_mismatch} rays disagree on hit or miss"
        );
        assert_eq!(far, 0, "{far} of {both} hits are at another distance");
        assert!(
            other_prim <= 2,
            "{other_prim} of {both} hits found another triangle"
        );
    }

    #[test]
    fn hits_carry_the_instance_id_and_continue_the_search() {
        // The same mesh twice, the second straight behind the first along -z: the ray hits
        // the nearer copy, and a search continuing from a nearer hit keeps it.
        let levels = vec![bottom(4, 1, AccelKind::Bvh2)];
        let tri = levels[0].prims.triangles[0];
        let c = tri.centroid();
        let list = vec![
            Instance::translated(0, Vec3::new(0.0, 0.0, -8.0)),
            Instance::translated(0, Vec3::ZERO),
        ];
        let instances = Instances::new(levels, list).unwrap();
        let tlas = Accel::build(AccelKind::Bvh8, &instances, &BuildOptions::default()).unwrap();
        let ray = Ray::new(c + Vec3::new(0.0, 0.0, 20.0), -Vec3::Z);
        let h = tlas
            .closest_hit(&instances, &ray)
            .expect("the ray hits both copies");
        assert_eq!(h.instance, 1);
        assert_eq!(h.prim, 0);
        // The batch queries answer alike, the instance id included.
        let batch = tlas
            .closest_hits(&instances, &[ray, ray], &crate::BatchOptions::default())
            .unwrap();
        assert_eq!(batch.answers, vec![Some(h), Some(h)]);
        let any = tlas
            .any_hits(&instances, &[ray], &crate::BatchOptions::default())
            .unwrap();
        assert_eq!(any.answers, vec![true]);
        let p = PreparedRay::new(&ray).unwrap();
        let mut nearer = Hit::none(1.0);
        nearer.prim = 5;
        assert!(!tlas.closest_hit_from(&instances, &p, &mut nearer, None));
        assert_eq!(nearer.prim, 5);
    }

    #[test]
    fn bad_instances_are_refused_with_a_reason() {
        let levels: Arc<[BottomLevel<TriangleMesh>]> =
            Arc::from(vec![bottom(5, 10, AccelKind::Bvh2)]);
        let make = |t: Affine3A, object| {
            Instances::new(
                Arc::clone(&levels),
                vec![Instance::translated(0, Vec3::ONE), Instance::new(object, t)],
            )
            .map(|_| ())
        };
        assert_eq!(
            make(Affine3A::IDENTITY, 3),
            Err(InstanceError::NoSuchObject {
                instance: 1,
                object: 3,
                count: 1
            })
        );
        assert_eq!(
            make(Affine3A::from_translation(Vec3::new(f32::NAN, 0.0, 0.0)), 0),
            Err(InstanceError::NotFinite { instance: 1 })
        );
        assert_eq!(
            make(Affine3A::from_scale(Vec3::new(1.0, 0.0, 1.0)), 0),
            Err(InstanceError::Singular { instance: 1 })
        );
        assert!(make(Affine3A::from_scale(Vec3::splat(2.0)), 0).is_ok());
        // No instances: an empty top level, which nothing hits.
        let none = Instances::new(Arc::clone(&levels), Vec::new()).unwrap();
        let tlas = Accel::build(AccelKind::Bvh, &none, &BuildOptions::default()).unwrap();
        assert!(tlas
            .closest_hit(&none, &Ray::new(Vec3::splat(-9.0), Vec3::ONE))
            .is_none());
    }

    #[test]
    fn a_thousand_instances_cost_the_instances_not_the_geometry() {
        let levels = vec![bottom(6, 2000, AccelKind::Bvh8)];
        let one = levels[0].bytes();
        let list = (0..1000)
            .map(|i| {
                Instance::translated(
                    0,
                    Vec3::new((i % 40) as f32 * 8.0, 0.0, (i / 40) as f32 * 8.0),
                )
            })
            .collect();
        let instances = Instances::new(levels, list).unwrap();
        let tlas = Accel::build(AccelKind::Bvh, &instances, &BuildOptions::default()).unwrap();
        assert_eq!(instances.bottom_bytes(), one);
        assert_eq!(instances.primitives_seen(), 2_000_000);
        // The bar of the instances issue: all trees in at most twice the bytes of one
        // mesh's tree plus 200 bytes an instance.
        let all = tlas.bytes() + instances.bottom_bytes();
        assert!(
            all <= 2 * one + 200 * 1000,
            "{all} bytes against one tree's {one}"
        );
    }
}
