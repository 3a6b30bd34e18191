use super::{Bvh, Node};

/// The constants of the surface area heuristic: the cost of one box (traversal) step and of
/// one primitive test. arbor reports SAH costs with both equal to 1 unless told otherwise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SahCosts {
    pub traversal: f32,
    pub intersection: f32,
}

impl Default for SahCosts {
    fn default() -> Self {
        Self {
            traversal: 1.0,
            intersection: 1.0,
        }
    }
}

/// Shape of a tree, as `arbor info` prints it.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhStats {
    pub nodes: usize,
    pub leaves: usize,
    pub depth: usize,
    pub min_leaf: usize,
    pub max_leaf: usize,
    pub mean_leaf: f64,
    /// Number of leaves holding `i` primitives, for `i` up to the largest leaf.
    pub leaf_histogram: Vec<usize>,
    pub sah_cost: f64,
    pub bytes: usize,
}

impl Bvh {
    /// The SAH cost of the tree (MacDonald and Booth 1990): the expected cost of a random ray
    /// that hits the root, `sum(inner) Ct A(n) / A(root) + sum(leaf) Ci N(n) A(n) / A(root)`.
    pub fn sah_cost(&self, c: SahCosts) -> f64 {
        let Some(root) = self.nodes.first() else {
            return 0.0;
        };
        let root_area = root.bounds().area() as f64;
        let mut sum = 0.0f64;
        for n in &self.nodes {
            let a = n.bounds().area() as f64;
            sum += if n.is_leaf() {
                c.intersection as f64 * n.count as f64 * a
            } else {
                c.traversal as f64 * a
            };
        }
        if root_area > 0.0 {
            sum / root_area
        } else {
            // A zero-area root (all primitives on one point): every node has zero area; the
            // cost of a ray is then one step per inner node on the way to each leaf, which
            // we approximate by the leaf-size-weighted count.
            self.nodes
                .iter()
                .map(|n| {
                    if n.is_leaf() {
                        c.intersection as f64 * n.count as f64
                    } else {
                        c.traversal as f64
                    }
                })
                .sum()
        }
    }

    /// Node count, depth, leaf sizes, SAH cost and bytes.
    pub fn stats(&self, c: SahCosts) -> BvhStats {
        let mut leaves = 0;
        let mut depth = 0;
        let mut hist = Vec::new();
        let (mut min_leaf, mut max_leaf, mut sum_leaf) = (usize::MAX, 0, 0usize);
        if !self.nodes.is_empty() {
            let mut stack = vec![(0u32, 1usize)];
            while let Some((i, d)) = stack.pop() {
                let n: &Node = &self.nodes[i as usize];
                depth = depth.max(d);
                if n.is_leaf() {
                    let c = n.count as usize;
                    leaves += 1;
                    min_leaf = min_leaf.min(c);
                    max_leaf = max_leaf.max(c);
                    sum_leaf += c;
                    if hist.len() <= c {
                        hist.resize(c + 1, 0);
                    }
                    hist[c] += 1;
                } else {
                    stack.push((n.first, d + 1));
                    stack.push((n.first + 1, d + 1));
                }
            }
        }
        BvhStats {
            nodes: self.nodes.len(),
            leaves,
            depth,
            min_leaf: if leaves == 0 { 0 } else { min_leaf },
            max_leaf,
            mean_leaf: if leaves == 0 {
                0.0
            } else {
                sum_leaf as f64 / leaves as f64
            },
            leaf_histogram: hist,
            sah_cost: self.sah_cost(c),
            bytes: self.bytes(),
        }
    }
}
