//! Brute force: every primitive against every ray. The reference that accelerated queries are
//! tested against, and the baseline of the benchmark.

use crate::{Hit, PreparedRay, Primitives, Query, TraversalStats};

/// No structure: each query tests every primitive.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Brute;

impl<P: Primitives + ?Sized> Query<P> for Brute {
    fn closest_hit_from(
        &self,
        prims: &P,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        let mut found = false;
        for i in 0..prims.len() as u32 {
            found |= prims.intersect(i, ray, hit);
        }
        if let Some(s) = stats {
            s.prim_tests += prims.len() as u64;
        }
        found
    }

    fn any_hit_from(
        &self,
        prims: &P,
        ray: &PreparedRay,
        hit: &mut Hit,
        stats: Option<&mut TraversalStats>,
    ) -> bool {
        let mut tested = 0;
        let mut found = false;
        for i in 0..prims.len() as u32 {
            tested += 1;
            if prims.test::<true>(i, ray, hit) {
                found = true;
                break;
            }
        }
        if let Some(s) = stats {
            s.prim_tests += tested;
        }
        found
    }
}
