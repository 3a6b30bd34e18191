use super::{Bvh, MAX_DEPTH};
use crate::Aabb;

/// A broken invariant of a tree, as [`Bvh::validate`] finds it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ValidationError {
    #[error("the tree orders {order} primitives but {expected} were given")]
    OrderLength { order: usize, expected: usize },
    #[error("primitive {0} appears in the order more than once or is out of range")]
    OrderNotPermutation(u32),
    #[error("an empty tree must have no nodes, and a non-empty one a root")]
    EmptyMismatch,
    #[error("node {node} refers to child {child}, outside the {len} nodes")]
    ChildOutOfRange {
        node: usize,
        child: usize,
        len: usize,
    },
    #[error("node {0} is reached twice (a cycle or shared child)")]
    NodeReachedTwice(usize),
    #[error("{reached} of {len} nodes are reachable from the root")]
    UnreachableNodes { reached: usize, len: usize },
    #[error("leaf {node} covers order slots {first}..{end}, outside the {len} slots")]
    LeafOutOfRange {
        node: usize,
        first: usize,
        end: usize,
        len: usize,
    },
    #[error("order slot {0} is covered by two leaves")]
    SlotCoveredTwice(usize),
    #[error("{covered} of {len} order slots are covered by leaves")]
    SlotsUncovered { covered: usize, len: usize },
    #[error("the box of node {parent} does not enclose its child {child}")]
    ChildNotEnclosed { parent: usize, child: usize },
    #[error("the box of leaf {node} does not enclose primitive {prim}")]
    PrimitiveNotEnclosed { node: usize, prim: u32 },
    #[error("primitive {0} is in no leaf")]
    PrimitiveMissing(u32),
    #[error("primitive {prim} is in leaf {node} twice")]
    PrimitiveTwiceInLeaf { node: usize, prim: u32 },
    #[error("the box of leaf {node} does not meet the box of its primitive {prim}")]
    PrimitiveNotMet { node: usize, prim: u32 },
    #[error("node {parent} has its children at {child}, not after it (refit needs children after parents)")]
    ChildBeforeParent { parent: usize, child: usize },
    #[error("depth {0} exceeds the traversal stack's limit")]
    TooDeep(usize),
}

impl Bvh {
    /// Check every invariant the queries rely on, given the primitive boxes the tree was built
    /// over: `order` is a permutation, each primitive is in exactly one leaf, every node is
    /// reached exactly once, every parent box encloses its children's boxes, every leaf box
    /// encloses its primitives' boxes, children come after their parent, and the depth fits
    /// traversal's stack.
    ///
    /// A tree with spatial splits (`sbvh`, whose order is longer than the primitives) holds
    /// a primitive's pieces in several leaves: then every primitive must be in some leaf,
    /// in none twice, and each leaf's box must meet the boxes of its primitives (it encloses
    /// the piece, which the tree does not keep). That the pieces cover the primitive is what
    /// the tests of queries against brute force check.
    pub fn validate(&self, boxes: &[Aabb]) -> Result<(), ValidationError> {
        let n = boxes.len();
        let references = self.order.len() > n;
        if self.order.len() < n || (n == 0 && references) {
            return Err(ValidationError::OrderLength {
                order: self.order.len(),
                expected: n,
            });
        }
        let mut seen = vec![false; n];
        for &p in &self.order {
            let slot = seen
                .get_mut(p as usize)
                .ok_or(ValidationError::OrderNotPermutation(p))?;
            if *slot && !references {
                return Err(ValidationError::OrderNotPermutation(p));
            }
            *slot = true;
        }
        if let Some(p) = seen.iter().position(|&s| !s) {
            return Err(ValidationError::PrimitiveMissing(p as u32));
        }
        if (n == 0) != self.nodes.is_empty() {
            return Err(ValidationError::EmptyMismatch);
        }
        if n == 0 {
            return Ok(());
        }
        let len = self.nodes.len();
        let mut reached = vec![false; len];
        let slots = self.order.len();
        let mut covered = vec![false; slots];
        let (mut n_reached, mut n_covered) = (0, 0);
        let mut stack = vec![(0usize, 1usize)];
        while let Some((i, depth)) = stack.pop() {
            if depth > MAX_DEPTH {
                return Err(ValidationError::TooDeep(depth));
            }
            if std::mem::replace(&mut reached[i], true) {
                return Err(ValidationError::NodeReachedTwice(i));
            }
            n_reached += 1;
            let node = &self.nodes[i];
            let b = node.bounds();
            if node.is_leaf() {
                let (first, end) = (
                    node.first as usize,
                    node.first as usize + node.count as usize,
                );
                if end > slots {
                    return Err(ValidationError::LeafOutOfRange {
                        node: i,
                        first,
                        end,
                        len: slots,
                    });
                }
                if references {
                    let mut here: Vec<u32> = self.order[first..end].to_vec();
                    here.sort_unstable();
                    if let Some(w) = here.windows(2).find(|w| w[0] == w[1]) {
                        return Err(ValidationError::PrimitiveTwiceInLeaf {
                            node: i,
                            prim: w[0],
                        });
                    }
                }
                for (s, (slot, &p)) in covered[first..end]
                    .iter_mut()
                    .zip(&self.order[first..end])
                    .enumerate()
                {
                    if std::mem::replace(slot, true) {
                        return Err(ValidationError::SlotCoveredTwice(first + s));
                    }
                    n_covered += 1;
                    let prim_box = &boxes[p as usize];
                    if references {
                        if b.intersection(prim_box).is_empty() {
                            return Err(ValidationError::PrimitiveNotMet { node: i, prim: p });
                        }
                    } else if !b.contains(prim_box) {
                        return Err(ValidationError::PrimitiveNotEnclosed { node: i, prim: p });
                    }
                }
            } else {
                for child in [node.first as usize, node.first as usize + 1] {
                    if child >= len {
                        return Err(ValidationError::ChildOutOfRange {
                            node: i,
                            child,
                            len,
                        });
                    }
                    if child <= i {
                        return Err(ValidationError::ChildBeforeParent { parent: i, child });
                    }
                    if !b.contains(&self.nodes[child].bounds()) {
                        return Err(ValidationError::ChildNotEnclosed { parent: i, child });
                    }
                    stack.push((child, depth + 1));
                }
            }
        }
        if n_reached != len {
            return Err(ValidationError::UnreachableNodes {
                reached: n_reached,
                len,
            });
        }
        if n_covered != slots {
            return Err(ValidationError::SlotsUncovered {
                covered: n_covered,
                len: slots,
            });
        }
        Ok(())
    }
}
