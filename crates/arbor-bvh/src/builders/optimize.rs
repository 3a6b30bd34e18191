//! Insertion-based optimisation (Bittner, Hapala and Havran 2013, "Fast Insertion-Based
//! Optimization of Bounding Volume Hierarchies"): take out the inner nodes with the largest
//! surface area, and put their two subtrees back where each adds the least area, with the
//! branch-and-bound search of the insertion builder. Works on any builder's tree; leaves
//! are kept as they are.

use super::arena::{Arena, NONE};
use crate::{Bvh, SahCosts};

/// Rounds without at least this relative gain end the optimisation.
const MIN_GAIN: f64 = 1e-3;
/// How many rounds in a row may fall short of `MIN_GAIN`.
const PATIENCE: usize = 3;
/// At most this many rounds.
const MAX_ROUNDS: usize = 100;

/// What [`optimize`] made of a tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Optimized {
    pub bvh: Bvh,
    /// SAH cost of the tree given.
    pub cost_before: f64,
    /// SAH cost of `bvh`, never above `cost_before`.
    pub cost_after: f64,
}

/// The optimised tree, and its SAH cost before and after. A round of reinsertions can make
/// the tree worse (each choice is greedy); the best tree seen is the one returned, so the
/// cost never rises.
pub fn optimize(bvh: &Bvh, costs: SahCosts) -> Optimized {
    optimize_rounds(bvh, costs, MAX_ROUNDS)
}

/// [`optimize`] for at most `rounds` rounds (each revisits one percent of the inner nodes):
/// the cheap repair a refitted tree gets between frames.
pub fn optimize_rounds(bvh: &Bvh, costs: SahCosts, rounds: usize) -> Optimized {
    let mut arena = Arena::from_bvh(bvh);
    let before = arena.sah_cost(costs);
    if arena.root == NONE || arena.nodes.len() < 7 {
        return Optimized {
            bvh: bvh.clone(),
            cost_before: before,
            cost_after: before,
        };
    }
    let mut cost = before;
    let mut best = (before, arena.clone());
    let mut stalled = 0;
    // Each round revisits one percent of the inner nodes, the largest first.
    let inner = arena.nodes.iter().filter(|n| !n.is_leaf()).count();
    let batch = (inner / 100).max(1);
    for _ in 0..rounds {
        let mut candidates: Vec<u32> = (0..arena.nodes.len() as u32)
            .filter(|&i| {
                let n = &arena.nodes[i as usize];
                !n.is_leaf() && n.parent != NONE
            })
            .collect();
        let area = |i: u32| arena.nodes[i as usize].bounds.area();
        // Largest first, ties by index: a total order, so the batch and its order are the
        // same as a sort of all the candidates would give. Only the batch is sorted: sorting
        // every inner node each round had been 60 % of the time of `lbvh --optimize` on
        // conference (perf; the build took 9.7 s).
        let order = |&a: &u32, &b: &u32| area(b).total_cmp(&area(a)).then(a.cmp(&b));
        if candidates.len() > batch {
            candidates.select_nth_unstable_by(batch, order);
            candidates.truncate(batch);
        }
        candidates.sort_unstable_by(order);
        for n in candidates {
            let node = arena.nodes[n as usize];
            if node.is_leaf() || node.parent == NONE {
                continue;
            }
            let freed = arena.detach(n);
            let (l, r) = (node.left, node.right);
            arena.nodes[l as usize].parent = NONE;
            arena.nodes[r as usize].parent = NONE;
            // The larger subtree first: it constrains where the smaller one fits.
            let (first, second) =
                if arena.nodes[l as usize].bounds.area() >= arena.nodes[r as usize].bounds.area() {
                    (l, r)
                } else {
                    (r, l)
                };
            arena.insert_subtree(first, n);
            arena.insert_subtree(second, freed);
        }
        let new = arena.sah_cost(costs);
        if new < best.0 {
            best = (new, arena.clone());
        }
        if new > cost * (1.0 - MIN_GAIN) {
            stalled += 1;
            if stalled >= PATIENCE {
                break;
            }
        } else {
            stalled = 0;
        }
        cost = new;
    }
    Optimized {
        bvh: best.1.to_bvh(None),
        cost_before: before,
        cost_after: best.0,
    }
}
