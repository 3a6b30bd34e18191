//! One query interface for every structure: closest hit and any hit for a single ray, which
//! continue from a given hit (so a query can be resumed, or nested inside another structure's
//! query), take an optional statistics sink, and have batch forms over slices of rays.
//!
//! A structure implements [`Query`] once, by its two `*_from` methods; the single-ray
//! conveniences and the batch queries ([`Query::closest_hits`], [`Query::any_hits`]) come
//! with the trait.

mod all_hits;
mod batch;
pub(crate) mod nearest;
pub(crate) mod stack;
mod stats;
mod winding;
mod winding_cells;

pub use batch::{BatchError, BatchOptions, Batched};
pub(crate) use nearest::closest_points_by;
pub use nearest::{ClosestPointTree, ClosestPoints, PointHit};
pub use stats::TraversalStats;
pub use winding::{WindingNumbers, DEFAULT_BETA};

use crate::{Hit, PreparedRay, Primitives, Ray};

/// Closest-hit and any-hit queries over a primitive set `P`.
///
/// `P` is the set the structure was built over; the structure never owns it (a leaf-ordered
/// layout reads its own copy, and ignores the set it is given). The trait is object safe, so
/// `Box<dyn Query<P>>` holds any structure.
pub trait Query<P: Primitives + ?Sized>: Send + Sync {
    /// Continue a closest-hit search. `hit` is the best hit so far: [`PreparedRay::no_hit`]
    /// to start afresh, or the answer of an earlier query with the same prepared ray (another
    /// structure's, say) to improve on; its `t` is in the units of `ray.ray`
    /// ([`PreparedRay::to_ray_units`] converts to those of the ray it was made from); only hits that [`Hit::accepts`] replace it. Returns whether `hit`
    /// was replaced. With `stats`, the box and primitive tests are added to it (a slower path:
    /// time the one without).
    fn closest_hit_from(
        &self,
        prims: &P,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool;

    /// Continue an any-hit search: look for any primitive hit within `[ray.tmin, hit.t]` and
    /// return at the first, writing it into `hit` (which primitive is found first depends on
    /// the structure; only the yes or no is the same for all).
    fn any_hit_from(
        &self,
        prims: &P,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool;

    /// The nearest hit of the ray segment, or `None` (also for an invalid ray, see
    /// [`Ray::is_valid`]).
    fn closest_hit(&self, prims: &P, ray: &Ray) -> Option<Hit> {
        let r = PreparedRay::new(ray)?;
        let mut hit = r.no_hit();
        self.closest_hit_from(prims, &r, &mut hit, None)
            .then(|| r.to_ray_units(hit))
    }

    /// Whether any primitive is hit within `[tmin, tmax]` (shadow rays).
    fn any_hit(&self, prims: &P, ray: &Ray) -> bool {
        PreparedRay::new(ray).is_some_and(|r| self.any_hit_from(prims, &r, &mut r.no_hit(), None))
    }

    /// [`Query::closest_hit`], adding the work done to `stats`.
    fn closest_hit_counted(&self, prims: &P, ray: &Ray, stats: &mut TraversalStats) -> Option<Hit> {
        let r = PreparedRay::new(ray)?;
        let mut hit = r.no_hit();
        self.closest_hit_from(prims, &r, &mut hit, Some(stats))
            .then(|| r.to_ray_units(hit))
    }

    /// [`Query::any_hit`], adding the work done to `stats`.
    fn any_hit_counted(&self, prims: &P, ray: &Ray, stats: &mut TraversalStats) -> bool {
        PreparedRay::new(ray)
            .is_some_and(|r| self.any_hit_from(prims, &r, &mut r.no_hit(), Some(stats)))
    }

    /// Closest hits of a run of rays on this thread, one per ray into `out` (as long as
    /// `rays`). The batch queries hand each task's rays to this; a structure may override it
    /// to do per run what it would otherwise do per ray (the wide trees choose their ISA once
    /// and run the whole run inside its code). Out of line (a call a run costs nothing), so a
    /// profiler can single out the queries (`scripts/instructions-per-ray`).
    #[inline(never)]
    fn closest_hits_into(&self, prims: &P, rays: &[Ray], out: &mut [Option<Hit>]) {
        let out_at = out.as_ptr();
        for (i, (ray, o)) in rays.iter().zip(out).enumerate() {
            crate::prefetch::rays_ahead(rays, out_at, i);
            *o = self.closest_hit(prims, ray);
        }
    }

    /// [`Query::closest_hits_into`] for any hits (shadow rays).
    #[inline(never)]
    fn any_hits_into(&self, prims: &P, rays: &[Ray], out: &mut [bool]) {
        let out_at = out.as_ptr();
        for (i, (ray, o)) in rays.iter().zip(out).enumerate() {
            crate::prefetch::rays_ahead(rays, out_at, i);
            *o = self.any_hit(prims, ray);
        }
    }

    /// [`Query::closest_hits_into`] for coherent rays, which a structure may trace as
    /// packets of `packet` consecutive rays (8 or 16: neighbouring pixels' camera rays, a
    /// tile of 4 x 4 of them, or shadow rays from neighbouring points toward one light). The
    /// answers are those of [`Query::closest_hits_into`], bit for bit, only sooner for rays
    /// that travel together. By default (and for other sizes) rays are traced one by one;
    /// the wide trees trace packets.
    #[inline(never)]
    fn closest_hits_packed_into(
        &self,
        prims: &P,
        rays: &[Ray],
        out: &mut [Option<Hit>],
        packet: usize,
    ) {
        let _ = packet;
        self.closest_hits_into(prims, rays, out)
    }

    /// [`Query::closest_hits_packed_into`] for any hits (shadow rays).
    #[inline(never)]
    fn any_hits_packed_into(&self, prims: &P, rays: &[Ray], out: &mut [bool], packet: usize) {
        let _ = packet;
        self.any_hits_into(prims, rays, out)
    }

    /// Closest hits of many rays, in parallel over chunks of the slice with rayon, answers in
    /// input order. Each structure gets its own compiled copy, so the rays of a batch call
    /// its traversal directly; a wrapper ([`crate::Accel`], `Box`, `&`) passes the whole batch
    /// to the structure it wraps, one dynamic call a batch rather than a ray.
    fn closest_hits(
        &self,
        prims: &P,
        rays: &[Ray],
        options: &BatchOptions,
    ) -> Result<Batched<Option<Hit>>, BatchError>
    where
        P: Sync,
    {
        batch::closest_hits(self, prims, rays, options)
    }

    /// Whether each of many rays hits anything (shadow rays), in parallel, in input order.
    fn any_hits(
        &self,
        prims: &P,
        rays: &[Ray],
        options: &BatchOptions,
    ) -> Result<Batched<bool>, BatchError>
    where
        P: Sync,
    {
        batch::any_hits(self, prims, rays, options)
    }
}

/// The whole [`Query`] of a wrapper, handed to the structure it wraps: single rays, and whole
/// batches (one dynamic call a batch, not a ray, when the wrapped structure is a `dyn`).
macro_rules! forward_query {
    ($this:ident => $inner:expr) => {
        #[inline(always)]
        fn closest_hit_from(
            &$this,
            prims: &P,
            ray: &PreparedRay,
            hit: &mut Hit,
            stats: Option<&mut TraversalStats>,
        ) -> bool {
            $inner.closest_hit_from(prims, ray, hit, stats)
        }

        #[inline(always)]
        fn any_hit_from(
            &$this,
            prims: &P,
            ray: &PreparedRay,
            hit: &mut Hit,
            stats: Option<&mut TraversalStats>,
        ) -> bool {
            $inner.any_hit_from(prims, ray, hit, stats)
        }

        fn closest_hits_into(&$this, prims: &P, rays: &[Ray], out: &mut [Option<Hit>]) {
            $inner.closest_hits_into(prims, rays, out)
        }

        fn any_hits_into(&$this, prims: &P, rays: &[Ray], out: &mut [bool]) {
            $inner.any_hits_into(prims, rays, out)
        }

        fn closest_hits_packed_into(
            &$this,
            prims: &P,
            rays: &[Ray],
            out: &mut [Option<Hit>],
            packet: usize,
        ) {
            $inner.closest_hits_packed_into(prims, rays, out, packet)
        }

        fn any_hits_packed_into(&$this, prims: &P, rays: &[Ray], out: &mut [bool], packet: usize) {
            $inner.any_hits_packed_into(prims, rays, out, packet)
        }

        fn closest_hits(
            &$this,
            prims: &P,
            rays: &[Ray],
            options: &BatchOptions,
        ) -> Result<Batched<Option<Hit>>, BatchError>
        where
            P: Sync,
        {
            $inner.closest_hits(prims, rays, options)
        }

        fn any_hits(
            &$this,
            prims: &P,
            rays: &[Ray],
            options: &BatchOptions,
        ) -> Result<Batched<bool>, BatchError>
        where
            P: Sync,
        {
            $inner.any_hits(prims, rays, options)
        }
    };
}
pub(crate) use forward_query;

/// A reference to a query is a query, so `&dyn Query<P>` has the batch forms too.
impl<P: Primitives + ?Sized, Q: Query<P> + ?Sized> Query<P> for &Q {
    forward_query!(self => (**self));
}

/// Structures behind a box answer as the structure does, so `Box<dyn Query<P>>` is a query
/// (and has the batch forms too).
impl<P: Primitives + ?Sized, Q: Query<P> + ?Sized> Query<P> for Box<Q> {
    forward_query!(self => (**self));
}
