//! The wide node: the boxes of up to N children as six rows of N floats (structure of
//! arrays, so one vector instruction handles one plane of every child), and what each child
//! is. 256 bytes (four cache lines) for N = 8, 128 bytes for N = 4; both sizes are asserted.

use crate::Aabb;

/// Marks a child slot that holds a leaf: the low bits are the first primitive slot.
pub const LEAF: u32 = 1 << 31;
/// An unused child slot (its box is empty, so no ray enters it).
pub const EMPTY: u32 = u32::MAX;

/// One node of an N-wide tree.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct WideNode<const N: usize> {
    /// `min[axis][child]`.
    pub min: [[f32; N]; 3],
    /// `max[axis][child]`.
    pub max: [[f32; N]; 3],
    /// An inner child's node index; `LEAF | first slot` for a leaf; [`EMPTY`] when unused.
    pub child: [u32; N],
    /// A leaf child's primitive count (0 for inner and unused children).
    pub count: [u32; N],
}

const _: () = assert!(std::mem::size_of::<WideNode<8>>() == 256);
const _: () = assert!(std::mem::size_of::<WideNode<4>>() == 128);

impl<const N: usize> WideNode<N> {
    /// A node with every slot unused.
    #[inline]
    pub fn empty() -> Self {
        Self {
            min: [[f32::INFINITY; N]; 3],
            max: [[f32::NEG_INFINITY; N]; 3],
            child: [EMPTY; N],
            count: [0; N],
        }
    }

    #[inline]
    pub fn set_bounds(&mut self, slot: usize, b: Aabb) {
        for axis in 0..3 {
            self.min[axis][slot] = b.min[axis];
            self.max[axis][slot] = b.max[axis];
        }
    }

    #[inline]
    pub fn bounds(&self, slot: usize) -> Aabb {
        Aabb::new(
            glam::Vec3::new(self.min[0][slot], self.min[1][slot], self.min[2][slot]),
            glam::Vec3::new(self.max[0][slot], self.max[1][slot], self.max[2][slot]),
        )
    }

    /// The six planes of every child's box as one array: `min` x, y, z, then `max` x, y, z.
    /// A ray picks its near and far planes once ([`super::traverse`]), so a node test reads
    /// them by index with no choice per node.
    #[inline(always)]
    pub(crate) fn planes(&self) -> &[[f32; N]; 6] {
        // SAFETY: `repr(C)`: `min` and `max`, each three `[f32; N]`, come first and next to
        // each other (no padding between arrays of `f32`), so the first `6 N` floats of the
        // node are these six rows in this order.
        unsafe { &*(self as *const Self as *const [[f32; N]; 6]) }
    }

    /// The slots in use.
    pub fn slots(&self) -> impl Iterator<Item = usize> + '_ {
        (0..N).filter(|&i| self.child[i] != EMPTY)
    }

    /// The used slots reordered by the surface area of their boxes, smallest first (unused
    /// slots last): any-hit traversal visits the hit children from the last slot down, so
    /// the largest box first (see [`super::traverse`]).
    pub(crate) fn order_slots_by_area(&mut self) {
        let mut slots = [(0f32, 0usize); N];
        let mut used = 0;
        for s in self.slots() {
            slots[used] = (self.bounds(s).area(), s);
            used += 1;
        }
        // Stable, so equal areas keep their slots' order.
        slots[..used].sort_by(|a, b| a.0.total_cmp(&b.0));
        let old = *self;
        *self = Self::empty();
        for (to, &(_, from)) in slots[..used].iter().enumerate() {
            self.set_bounds(to, old.bounds(from));
            self.child[to] = old.child[from];
            self.count[to] = old.count[from];
        }
    }

    pub fn is_leaf_slot(&self, slot: usize) -> bool {
        self.child[slot] != EMPTY && self.child[slot] & LEAF != 0
    }
}
