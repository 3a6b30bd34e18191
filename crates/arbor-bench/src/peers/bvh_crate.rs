//! The `bvh` crate 0.13: its SAH builder and its traversal, which returns every primitive
//! whose box the ray crosses. Its own triangle test culls back faces, so candidates are
//! tested with arbor's watertight (two-sided) test, as the workloads' answers need.

use arbor_bvh::{PreparedRay, Ray, Triangle};
use bvh::aabb::{Aabb, Bounded};
use bvh::bounding_hierarchy::{BHShape, BoundingHierarchy};
use bvh::bvh::Bvh;
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

use super::Peer;
use crate::trace::Answer;

struct Shape {
    tri: Triangle,
    index: u32,
    node: usize,
}

impl Bounded<f32, 3> for Shape {
    fn aabb(&self) -> Aabb<f32, 3> {
        let b = self.tri.bounds();
        Aabb::with_bounds(
            Point3::new(b.min.x, b.min.y, b.min.z),
            Point3::new(b.max.x, b.max.y, b.max.z),
        )
    }
}

impl BHShape<f32, 3> for Shape {
    fn set_bh_node_index(&mut self, i: usize) {
        self.node = i;
    }
    fn bh_node_index(&self) -> usize {
        self.node
    }
}

struct BvhCrate {
    bvh: Bvh<f32, 3>,
    shapes: Vec<Shape>,
}

pub fn build(tris: &[Triangle]) -> Result<Box<dyn Peer>, String> {
    let mut shapes: Vec<Shape> = tris
        .iter()
        .enumerate()
        .map(|(i, &tri)| Shape {
            tri,
            index: i as u32,
            node: 0,
        })
        .collect();
    let bvh = Bvh::build_par(&mut shapes);
    Ok(Box::new(BvhCrate { bvh, shapes }))
}

impl Peer for BvhCrate {
    fn bytes(&self) -> Option<usize> {
        Some(self.bvh.nodes.len() * std::mem::size_of_val(&self.bvh.nodes[0]))
    }

    fn trace(&self, rays: &[Ray], shadow: bool) -> Vec<Answer> {
        rays.par_iter()
            .map(|r| {
                let Some(pr) = PreparedRay::new(r) else {
                    return Answer::MISS;
                };
                let ray = bvh::ray::Ray::new(
                    Point3::new(r.origin.x, r.origin.y, r.origin.z),
                    Vector3::new(r.dir.x, r.dir.y, r.dir.z),
                );
                let mut best = Answer::MISS;
                for s in self.bvh.traverse(&ray, &self.shapes) {
                    if let Some((t, _, _)) = s.tri.intersect(&pr, pr.ray.tmax) {
                        let t = t * pr.t_unit;
                        if shadow {
                            return Answer {
                                t: 1.0,
                                prim: u32::MAX,
                            };
                        }
                        if t < best.t || (t == best.t && s.index < best.prim) {
                            best = Answer { t, prim: s.index };
                        }
                    }
                }
                best
            })
            .collect()
    }
}
