//! Refitting a wide tree of triangle blocks after its triangles moved: the blocks are filled
//! again from the triangles their lanes name, then every node's child boxes are regrown
//! bottom-up. The topology (and the collapse's choices) stay, as in [`crate::Bvh::refit`];
//! it saves the binary tree's refit followed by a fresh collapse, and keeps the wide tree's
//! faster traversal for geometry that deforms.

use rayon::prelude::*;

use super::node::LEAF;
use super::{TriangleBlocks, WideBvh};
use crate::{triangle_bounds, Aabb, Triangle};

impl<const N: usize> WideBvh<N, TriangleBlocks> {
    /// Refit to `triangles`: the set the tree was built over (the same count, in the same
    /// order), moved.
    ///
    /// # Panics
    /// When `triangles` is shorter than the set the tree was built over.
    pub fn refit(&mut self, triangles: &[Triangle]) {
        self.leaves
            .blocks
            .par_iter_mut()
            .with_min_len(1024)
            .for_each(|b| {
                for lane in 0..4 {
                    let id = b.id[lane];
                    if id != u32::MAX {
                        b.set(lane, id, &triangles[id as usize]);
                    }
                }
            });
        // Children are stored after their parents (`validate` checks it), so a reverse sweep
        // meets every child's boxes before its parent's.
        for n in (0..self.nodes.len()).rev() {
            let node = self.nodes[n];
            for s in node.slots() {
                let b = if node.is_leaf_slot(s) {
                    let first = (node.child[s] & !LEAF) as usize;
                    (0..node.count[s] as usize).fold(Aabb::EMPTY, |b, k| {
                        let id = self.leaves.blocks[first + k / 4].id[k % 4];
                        b.union(triangle_bounds(&triangles[id as usize]))
                    })
                } else {
                    let kid = &self.nodes[node.child[s] as usize];
                    kid.slots().fold(Aabb::EMPTY, |u, k| u.union(kid.bounds(k)))
                };
                self.nodes[n].set_bounds(s, b);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::update::Drift;
    use crate::{Brute, BuildOptions, Bvh, Isa, Query, TriangleMesh, Vec3};

    use super::*;

    #[test]
    fn a_refitted_wide_tree_validates_and_answers_like_brute_force() {
        let d = Drift::new(9, 1500, 1.0, 400);
        let (base, rays) = (&d.base, &d.rays);
        let mesh = TriangleMesh::new(base.clone());
        let bvh = Bvh::build_primitives(&mesh, &BuildOptions::default()).unwrap();
        let mut wide4 = WideBvh::<4, TriangleBlocks>::over_triangles(&bvh, base, Isa::best());
        let mut wide8 = WideBvh::<8, TriangleBlocks>::over_triangles(&bvh, base, Isa::best());
        let cost0 = wide8.sah_cost(crate::SahCosts::default());
        for frame in 1..=5 {
            let mut moved = d.at(frame as f32);
            // One triangle collapses to a line: degenerate, never hit, still in its leaf.
            moved[7] = Triangle::new(Vec3::ZERO, Vec3::ONE, Vec3::splat(2.0));
            let mesh = TriangleMesh::new(moved.clone());
            let boxes: Vec<Aabb> = moved.iter().map(triangle_bounds).collect();
            wide4.refit(&moved);
            wide8.refit(&moved);
            wide4.validate(&boxes).unwrap();
            wide8.validate(&boxes).unwrap();
            for ray in rays {
                let want = Brute.closest_hit(&mesh, ray);
                assert_eq!(wide4.closest_hit(&mesh, ray), want);
                assert_eq!(wide8.closest_hit(&mesh, ray), want);
                assert_eq!(wide8.any_hit(&mesh, ray), want.is_some());
            }
        }
        // Triangles flying apart make the refitted tree costlier: the refit did regrow boxes.
        assert!(wide8.sah_cost(crate::SahCosts::default()) > cost0);
    }
}
