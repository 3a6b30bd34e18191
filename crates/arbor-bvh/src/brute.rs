//! Brute force: every primitive against every ray. The reference that accelerated queries are
//! tested against, and the baseline of the benchmark.

use crate::{Hit, PreparedRay, Primitives, Ray, TraversalStats};

/// Closest hit by testing every primitive.
pub fn closest_hit<P: Primitives + ?Sized>(
    prims: &P,
    ray: &Ray,
    stats: Option<&mut TraversalStats>,
) -> Option<Hit> {
    let r = PreparedRay::new(ray)?;
    let mut hit = Hit::none(ray.tmax);
    for i in 0..prims.len() as u32 {
        prims.intersect(i, &r, &mut hit);
    }
    if let Some(s) = stats {
        s.prim_tests += prims.len() as u64;
    }
    hit.is_hit().then_some(hit)
}

/// Any hit by testing primitives until one is hit.
pub fn any_hit<P: Primitives + ?Sized>(
    prims: &P,
    ray: &Ray,
    stats: Option<&mut TraversalStats>,
) -> bool {
    let Some(r) = PreparedRay::new(ray) else {
        return false;
    };
    let mut hit = Hit::none(ray.tmax);
    let mut tested = 0;
    let mut found = false;
    for i in 0..prims.len() as u32 {
        tested += 1;
        if prims.intersect(i, &r, &mut hit) {
            found = true;
            break;
        }
    }
    if let Some(s) = stats {
        s.prim_tests += tested;
    }
    found
}
