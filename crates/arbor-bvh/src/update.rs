//! Keeping a tree fit for geometry that moves: a strategy per frame ([`UpdateStrategy`]),
//! applied by an [`Updater`] that reports what each frame cost and how good the tree is.
//!
//! Refitting keeps the topology and only regrows the boxes, so it is the cheapest update, but
//! the tree was built for where the primitives were: as they move apart, boxes overlap and
//! grow, and the SAH cost rises (Wald, Boulos and Shirley 2007, "Ray Tracing Deformable
//! Scenes Using Dynamic Bounding Volume Hierarchies", rebuild when it has grown too much).
//! A few rounds of reinsertion (Bittner et al. 2013) repair the worst nodes; a rebuild starts
//! afresh. [`UpdateStrategy::Auto`] refits until the cost has grown past a set factor of the
//! freshly built tree's, then rebuilds, and says so in the frame's [`UpdateReport`].

use std::time::Instant;

use crate::{
    optimize_rounds, BuildError, BuildOptions, BuilderKind, Bvh, Isa, Permute, Primitives, Query,
    SahCosts, Triangle, TriangleBlocks, TriangleMesh, WideBvh,
};

/// What to do to the tree when its primitives have moved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum UpdateStrategy {
    /// Regrow the boxes bottom-up; never change the topology.
    Refit,
    /// Refit, then this many rounds of the reinsertion optimiser.
    RefitOptimize { rounds: usize },
    /// Build a new tree with this builder every frame.
    Rebuild(BuilderKind),
    /// Refit while the SAH cost stays within `growth` times that of the tree last built (by
    /// `builder`), and rebuild with `builder` when it grows past it.
    Auto { growth: f64, builder: BuilderKind },
}

impl UpdateStrategy {
    /// The default policy: rebuild with binned SAH when refitting has made the tree 1.3 times
    /// as costly as a fresh one.
    pub const DEFAULT: UpdateStrategy = UpdateStrategy::Auto {
        growth: 1.3,
        builder: BuilderKind::Sah,
    };

    /// A short name for tables and charts: `refit`, `refit+opt2`, `rebuild-lbvh`, `auto-1.3`.
    pub fn name(&self) -> String {
        match self {
            UpdateStrategy::Refit => "refit".into(),
            UpdateStrategy::RefitOptimize { rounds } => format!("refit+opt{rounds}"),
            UpdateStrategy::Rebuild(b) => format!("rebuild-{}", b.name()),
            UpdateStrategy::Auto { growth, builder } => format!("auto-{growth}-{}", builder.name()),
        }
    }
}

/// What one frame's update did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpdateReport {
    /// Whether the tree was built anew this frame.
    pub rebuilt: bool,
    /// Milliseconds the update took.
    pub ms: f64,
    /// SAH cost of the tree after the update.
    pub sah_cost: f64,
    /// SAH cost the tree had when it was last built.
    pub built_cost: f64,
}

/// A binary tree kept up to date by a strategy.
#[derive(Clone, Debug)]
pub struct Updater {
    strategy: UpdateStrategy,
    options: BuildOptions,
    costs: SahCosts,
    bvh: Bvh,
    built_cost: f64,
}

impl Updater {
    /// Build the first tree over `prims` with `options`, its builder replaced by the
    /// strategy's where the strategy names one.
    pub fn new<P: Primitives + ?Sized>(
        prims: &P,
        strategy: UpdateStrategy,
        options: &BuildOptions,
    ) -> Result<Self, BuildError> {
        // The strategy's builder, with the rest of the caller's options (leaf size, costs).
        let options = match strategy {
            UpdateStrategy::Rebuild(b) | UpdateStrategy::Auto { builder: b, .. } => BuildOptions {
                builder: crate::Builder::new(b),
                ..options.clone()
            },
            _ => options.clone(),
        };
        let bvh = Bvh::build_primitives(prims, &options)?;
        let costs = options.costs;
        Ok(Self {
            strategy,
            built_cost: bvh.sah_cost(costs),
            options,
            costs,
            bvh,
        })
    }

    /// The tree as it stands.
    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    pub fn strategy(&self) -> UpdateStrategy {
        self.strategy
    }

    /// Bring the tree up to date with `prims` (the same primitives, moved), timed.
    pub fn update<P: Primitives + ?Sized>(
        &mut self,
        prims: &P,
    ) -> Result<UpdateReport, BuildError> {
        let start = Instant::now();
        let mut rebuilt = false;
        match self.strategy {
            UpdateStrategy::Refit => self.bvh.refit_primitives(prims),
            UpdateStrategy::RefitOptimize { rounds } => {
                self.bvh.refit_primitives(prims);
                self.bvh = optimize_rounds(&self.bvh, self.costs, rounds).bvh;
            }
            UpdateStrategy::Rebuild(_) => {
                self.rebuild(prims)?;
                rebuilt = true;
            }
            UpdateStrategy::Auto { growth, .. } => {
                self.bvh.refit_primitives(prims);
                if self.bvh.sah_cost(self.costs) > growth * self.built_cost {
                    self.rebuild(prims)?;
                    rebuilt = true;
                }
            }
        }
        let ms = start.elapsed().as_secs_f64() * 1e3;
        Ok(UpdateReport {
            rebuilt,
            ms,
            sah_cost: self.bvh.sah_cost(self.costs),
            built_cost: self.built_cost,
        })
    }

    fn rebuild<P: Primitives + ?Sized>(&mut self, prims: &P) -> Result<(), BuildError> {
        self.bvh = Bvh::build_primitives(prims, &self.options)?;
        self.built_cost = self.bvh.sah_cost(self.costs);
        Ok(())
    }
}

/// The strategies for the 8-wide tree of triangle blocks that queries trace fastest: a refit
/// regrows the wide tree itself ([`WideBvh::refit`]); a rebuild, or a refit with
/// reinsertion, updates the binary tree as [`Updater`] does and collapses it again.
#[derive(Clone, Debug)]
pub struct WideUpdater {
    binary: Updater,
    tree: WideBvh<8, TriangleBlocks>,
    isa: Isa,
    built_cost: f64,
}

impl WideUpdater {
    /// Build the first tree over `triangles`, its node tests on `isa`.
    pub fn new(
        triangles: &[Triangle],
        strategy: UpdateStrategy,
        options: &BuildOptions,
        isa: Isa,
    ) -> Result<Self, BuildError> {
        let mesh = TriangleMesh::new(triangles.to_vec());
        let binary = Updater::new(&mesh, strategy, options)?;
        let tree = WideBvh::over_triangles(binary.bvh(), triangles, isa);
        Ok(Self {
            built_cost: tree.sah_cost(binary.costs),
            binary,
            tree,
            isa,
        })
    }

    /// The tree as it stands.
    pub fn tree(&self) -> &WideBvh<8, TriangleBlocks> {
        &self.tree
    }

    /// Bring the tree up to date with `triangles` (the same ones, moved), timed.
    pub fn update(&mut self, triangles: &[Triangle]) -> Result<UpdateReport, BuildError> {
        let start = Instant::now();
        let costs = self.binary.costs;
        let rebuilt = match self.binary.strategy {
            UpdateStrategy::Refit => {
                self.tree.refit(triangles);
                false
            }
            UpdateStrategy::Auto { growth, .. } => {
                self.tree.refit(triangles);
                let grown = self.tree.sah_cost(costs) > growth * self.built_cost;
                if grown {
                    self.binary
                        .rebuild(&TriangleMesh::new(triangles.to_vec()))?;
                    self.tree = WideBvh::over_triangles(self.binary.bvh(), triangles, self.isa);
                }
                grown
            }
            // A rebuild, or a refit with reinsertion: the binary tree's update, collapsed.
            UpdateStrategy::Rebuild(_) | UpdateStrategy::RefitOptimize { .. } => {
                let report = self.binary.update(&TriangleMesh::new(triangles.to_vec()))?;
                self.tree = WideBvh::over_triangles(self.binary.bvh(), triangles, self.isa);
                report.rebuilt
            }
        };
        if rebuilt {
            self.built_cost = self.tree.sah_cost(costs);
        }
        Ok(UpdateReport {
            rebuilt,
            ms: start.elapsed().as_secs_f64() * 1e3,
            sah_cost: self.tree.sah_cost(costs),
            built_cost: self.built_cost,
        })
    }
}

/// A tree kept by an update strategy over a primitive set: the 8-wide tree of triangle blocks
/// ([`WideUpdater`]) where the set holds triangles only and a wide tree is asked for, else
/// the binary tree ([`Updater`]).
#[derive(Clone, Debug)]
pub enum UpdatedTree {
    Binary(Updater),
    Wide(WideUpdater),
}

impl UpdatedTree {
    /// Build the first tree over `prims`: 8-wide on `wide`'s ISA when given and `prims`
    /// holds triangles only, else binary.
    pub fn new<P: Permute>(
        prims: &P,
        strategy: UpdateStrategy,
        options: &BuildOptions,
        wide: Option<Isa>,
    ) -> Result<Self, BuildError> {
        Ok(match (wide, prims.as_triangles()) {
            (Some(isa), Some(tris)) => {
                UpdatedTree::Wide(WideUpdater::new(tris, strategy, options, isa)?)
            }
            _ => UpdatedTree::Binary(Updater::new(prims, strategy, options)?),
        })
    }

    /// Bring the tree up to date with `prims` (the same primitives, moved), timed.
    pub fn update<P: Permute>(&mut self, prims: &P) -> Result<UpdateReport, BuildError> {
        match self {
            UpdatedTree::Binary(u) => u.update(prims),
            UpdatedTree::Wide(u) => u.update(prims.as_triangles().ok_or(BuildError::NotTriangles)?),
        }
    }

    /// The tree as it stands, to query.
    pub fn query<P: Primitives + ?Sized>(&self) -> &dyn Query<P> {
        match self {
            UpdatedTree::Binary(u) => u.bvh(),
            UpdatedTree::Wide(u) => u.tree(),
        }
    }

    /// Its SAH cost (one traversal step a wide node).
    pub fn sah_cost(&self, costs: SahCosts) -> f64 {
        match self {
            UpdatedTree::Binary(u) => u.bvh().sah_cost(costs),
            UpdatedTree::Wide(u) => u.tree().sah_cost(costs),
        }
    }

    /// Children a node: 2 or 8.
    pub fn width(&self) -> usize {
        match self {
            UpdatedTree::Binary(_) => 2,
            UpdatedTree::Wide(_) => 8,
        }
    }
}

/// What the tests of moving trees share: small triangles scattered in a unit cube that drift
/// apart, each along its own direction, and rays through them.
#[cfg(test)]
pub(crate) struct Drift {
    pub base: Vec<Triangle>,
    pub velocity: Vec<crate::Vec3>,
    pub rays: Vec<crate::Ray>,
}

#[cfg(test)]
impl Drift {
    /// `n` triangles moving at up to `speed` / 2 along each axis, and `rays` rays.
    pub fn new(seed: u64, n: usize, speed: f32, rays: usize) -> Self {
        use crate::{Ray, SplitMix64, Vec3};
        let mut r = SplitMix64::new(seed);
        let mut p = || Vec3::new(r.next_f32(), r.next_f32(), r.next_f32());
        let base: Vec<Triangle> = (0..n)
            .map(|_| {
                let c = p();
                Triangle::new(c, c + (p() - 0.5) * 0.1, c + (p() - 0.5) * 0.1)
            })
            .collect();
        let velocity = (0..n).map(|_| (p() - 0.5) * speed).collect();
        let rays = (0..rays)
            .map(|_| Ray::new(p() * 4.0 - 6.0, p() - 0.2))
            .collect();
        Self {
            base,
            velocity,
            rays,
        }
    }

    /// The triangles at `time`.
    pub fn at(&self, time: f32) -> Vec<Triangle> {
        self.base
            .iter()
            .zip(&self.velocity)
            .map(|(t, v)| Triangle {
                v: t.v.map(|q| q + *v * time),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Aabb, Brute, Query};

    /// The drifting triangles at `time`, as a mesh.
    fn drifted(d: &Drift, time: f32) -> TriangleMesh {
        TriangleMesh::new(d.at(time))
    }

    #[test]
    fn every_strategy_keeps_a_valid_tree_that_answers_like_brute_force() {
        let d = Drift::new(3, 800, 2.0, 300);
        for strategy in [
            UpdateStrategy::Refit,
            UpdateStrategy::RefitOptimize { rounds: 2 },
            UpdateStrategy::Rebuild(BuilderKind::Lbvh),
            UpdateStrategy::Auto {
                growth: 1.2,
                builder: BuilderKind::Sah,
            },
        ] {
            let mut u =
                Updater::new(&drifted(&d, 0.0), strategy, &BuildOptions::default()).unwrap();
            let mut rebuilt = 0;
            let mut refit_costs = Vec::new();
            for frame in 1..=10 {
                let mesh = drifted(&d, frame as f32 * 0.2);
                let report = u.update(&mesh).unwrap();
                rebuilt += report.rebuilt as usize;
                refit_costs.push(report.sah_cost);
                let boxes: Vec<Aabb> = (0..mesh.len()).map(|i| mesh.bounds(i)).collect();
                u.bvh().validate(&boxes).unwrap();
                for ray in &d.rays {
                    assert_eq!(
                        u.bvh().closest_hit(&mesh, ray),
                        Brute.closest_hit(&mesh, ray)
                    );
                }
                if let UpdateStrategy::Auto { growth, .. } = strategy {
                    assert!(report.sah_cost <= growth * report.built_cost + 1e-9);
                }
            }
            match strategy {
                UpdateStrategy::Refit | UpdateStrategy::RefitOptimize { .. } => {
                    assert_eq!(rebuilt, 0);
                }
                UpdateStrategy::Rebuild(_) => assert_eq!(rebuilt, 10),
                // Triangles drifting apart make the refitted tree decay, so the policy must
                // have rebuilt at least once, and not every frame.
                UpdateStrategy::Auto { .. } => assert!((1..10).contains(&rebuilt), "{rebuilt}"),
            }
            if strategy == UpdateStrategy::Refit {
                assert!(
                    refit_costs[9] > refit_costs[0],
                    "refit should decay: {refit_costs:?}"
                );
            }
        }
    }

    #[test]
    fn the_wide_updater_keeps_exact_answers_and_rebuilds_by_the_policy() {
        let d = Drift::new(5, 600, 2.0, 200);
        for strategy in [
            UpdateStrategy::Refit,
            UpdateStrategy::RefitOptimize { rounds: 1 },
            UpdateStrategy::Rebuild(BuilderKind::Lbvh),
            UpdateStrategy::Auto {
                growth: 1.2,
                builder: BuilderKind::Sah,
            },
        ] {
            let mut u =
                WideUpdater::new(&d.base, strategy, &BuildOptions::default(), Isa::best()).unwrap();
            let mut rebuilt = 0;
            for frame in 1..=8 {
                let mesh = drifted(&d, frame as f32 * 0.2);
                let report = u.update(&mesh.triangles).unwrap();
                rebuilt += report.rebuilt as usize;
                let boxes: Vec<Aabb> = (0..mesh.len()).map(|i| mesh.bounds(i)).collect();
                u.tree().validate(&boxes).unwrap();
                for ray in &d.rays {
                    assert_eq!(
                        u.tree().closest_hit(&mesh, ray),
                        Brute.closest_hit(&mesh, ray)
                    );
                }
            }
            if let UpdateStrategy::Auto { .. } = strategy {
                assert!((1..8).contains(&rebuilt), "{rebuilt}");
            }
        }
    }
}
