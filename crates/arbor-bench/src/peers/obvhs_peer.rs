//! obvhs 0.4: its CWBVH (compressed wide BVH, 8 children) built by its PLOC with the medium
//! preset, traced with its own traversal and its own triangle test.

use std::time::Duration;

use arbor_bvh::{Ray, Triangle};
use glam::Vec3A;
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::cwbvh::CwBvh;
use obvhs::ray::{Ray as ORay, RayHit};
use obvhs::BvhBuildParams;
use rayon::prelude::*;

use super::Peer;
use crate::trace::Answer;

struct Obvhs {
    bvh: CwBvh,
    tris: Vec<obvhs::triangle::Triangle>,
}

pub fn build(tris: &[Triangle]) -> Result<Box<dyn Peer>, String> {
    let tris: Vec<obvhs::triangle::Triangle> = tris
        .iter()
        .map(|t| obvhs::triangle::Triangle {
            v0: Vec3A::from(t.v[0]),
            v1: Vec3A::from(t.v[1]),
            v2: Vec3A::from(t.v[2]),
        })
        .collect();
    let bvh = build_cwbvh_from_tris(
        &tris,
        BvhBuildParams::medium_build(),
        &mut Duration::default(),
    );
    Ok(Box::new(Obvhs { bvh, tris }))
}

impl Peer for Obvhs {
    fn bytes(&self) -> Option<usize> {
        Some(
            self.bvh.nodes.len() * std::mem::size_of_val(&self.bvh.nodes[0])
                + self.bvh.primitive_indices.len() * 4,
        )
    }

    fn trace(&self, rays: &[Ray], shadow: bool) -> Vec<Answer> {
        let b = &self.bvh;
        let isect = |r: &ORay, id: usize| self.tris[b.primitive_indices[id] as usize].intersect(r);
        rays.par_iter()
            .map(|r| {
                let ray = ORay::new(Vec3A::from(r.origin), Vec3A::from(r.dir), r.tmin, r.tmax);
                if shadow {
                    if b.ray_traverse_miss(ray, isect) {
                        Answer::MISS
                    } else {
                        Answer {
                            t: 1.0,
                            prim: u32::MAX,
                        }
                    }
                } else {
                    let mut hit = RayHit::none();
                    if b.ray_traverse(ray, &mut hit, isect) {
                        Answer {
                            t: hit.t,
                            prim: b.primitive_indices[hit.primitive_id as usize],
                        }
                    } else {
                        Answer::MISS
                    }
                }
            })
            .collect()
    }
}
