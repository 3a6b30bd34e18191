//! The tree: a flat array of 32-byte nodes and the order of primitives in its leaves.

mod node;
mod nodes;
mod refit;
mod stats;
pub(crate) mod traverse;
mod validate;

pub use node::Node;
pub use nodes::Nodes;
pub use stats::{BvhStats, SahCosts};
pub use validate::ValidationError;

/// The deepest tree any builder makes and traversal's fixed stack holds: builders switch to
/// object-median splits (which halve the count) long before this.
pub const MAX_DEPTH: usize = 128;

/// A bounding volume hierarchy.
///
/// `nodes[0]` is the root. An inner node's children are `nodes[first]` and `nodes[first + 1]`
/// (siblings are stored together, on one cache line: [`Nodes`]); a leaf covers `order[first .. first + count]`, which are
/// indices into the caller's primitives. An empty tree (no primitives) has no nodes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bvh {
    pub nodes: Nodes,
    pub order: Vec<u32>,
}

impl Bvh {
    /// Bytes of the structure: nodes and primitive order.
    pub fn bytes(&self) -> usize {
        self.nodes.bytes() + self.order.len() * 4
    }
}
