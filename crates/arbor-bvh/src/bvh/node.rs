use crate::Aabb;
use glam::Vec3;

/// One tree node in 32 bytes: a box and either the first child (inner, `count == 0`) or the
/// first primitive slot and the number of primitives (leaf, `count > 0`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Zeroable)]
pub struct Node {
    pub min: [f32; 3],
    pub first: u32,
    pub max: [f32; 3],
    pub count: u32,
}

const _: () = assert!(std::mem::size_of::<Node>() == 32);

impl Node {
    #[inline]
    pub fn leaf(bounds: Aabb, first: u32, count: u32) -> Self {
        debug_assert!(count > 0);
        Self {
            min: bounds.min.to_array(),
            first,
            max: bounds.max.to_array(),
            count,
        }
    }

    #[inline]
    pub fn inner(bounds: Aabb, first_child: u32) -> Self {
        Self {
            min: bounds.min.to_array(),
            first: first_child,
            max: bounds.max.to_array(),
            count: 0,
        }
    }

    #[inline(always)]
    pub fn is_leaf(&self) -> bool {
        self.count > 0
    }

    #[inline(always)]
    pub fn bounds(&self) -> Aabb {
        Aabb::new(Vec3::from_array(self.min), Vec3::from_array(self.max))
    }

    pub fn set_bounds(&mut self, b: Aabb) {
        self.min = b.min.to_array();
        self.max = b.max.to_array();
    }
}
