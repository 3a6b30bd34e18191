use super::Bvh;
use crate::{Aabb, Primitives};

impl Bvh {
    /// Recompute every box bottom-up after primitives moved, keeping the topology: one pass
    /// over the nodes, linear in their number. Every builder lays children out after their
    /// parent ([`Bvh::validate`] checks it), so a reverse sweep sees children first.
    ///
    /// `boxes[i]` is the new box of primitive `i`. Quality degrades as primitives move far
    /// from where the tree was built for; rebuild when the SAH cost has grown too much.
    pub fn refit(&mut self, boxes: &[Aabb]) {
        for i in (0..self.nodes.len()).rev() {
            let n = self.nodes[i];
            let b = if n.is_leaf() {
                self.order[n.first as usize..(n.first + n.count) as usize]
                    .iter()
                    .fold(Aabb::EMPTY, |b, &p| b.union(boxes[p as usize]))
            } else {
                self.nodes[n.first as usize]
                    .bounds()
                    .union(self.nodes[n.first as usize + 1].bounds())
            };
            self.nodes[i].set_bounds(b);
        }
    }

    /// [`Bvh::refit`] from a primitive set's current boxes.
    pub fn refit_primitives<P: Primitives + ?Sized>(&mut self, prims: &P) {
        let boxes: Vec<Aabb> = (0..prims.len()).map(|i| prims.bounds(i)).collect();
        self.refit(&boxes);
    }
}
