//! Insertion (Bittner, Hapala and Havran 2015, "Incremental BVH construction for ray
//! tracing"; Goldsmith and Salmon 1987): one primitive at a time, in input order, into the
//! place that adds the least surface area. The tree it grows is a [`DynamicBvh`], laid out
//! for queries at the end.

use crate::{BuildInput, BuildOptions, Bvh, DynamicBvh};

pub(crate) fn build(input: &BuildInput, o: &BuildOptions) -> Bvh {
    let mut t = DynamicBvh::new();
    for (i, b) in input.boxes.iter().enumerate() {
        t.insert(i as u32, *b)
            .expect("BuildInput boxes are checked");
    }
    t.to_bvh(o.costs, o.max_leaf_size)
}
