//! One file per subcommand; the shared options and set-up live here.

pub mod bench;
pub mod bench_updates;
pub mod info;
pub mod render;
pub mod trace;

use anyhow::{Context, Result};
use arbor_bvh::{Accel, AccelKind, BuildOptions, Builder, BuilderKind, Layout};
use arbor_render::{Scene, SceneGeometry};

/// The options every command that builds a tree takes.
#[derive(clap::Args, Clone, Debug)]
pub struct BuildArgs {
    /// Acceleration: `bvh` (the fastest tree, today `bvh8`), `bvh2` (the binary tree),
    /// `bvh4` or `bvh8` (collapsed to 4 or 8 children a node, SIMD node tests; `ARBOR_ISA`
    /// forces scalar, sse, avx2 or avx512), or `brute` (every primitive for every ray).
    #[arg(long, default_value = "bvh")]
    pub accel: AccelKind,
    /// The BVH builder (`sah` traces fastest; `midpoint` is the reference tracer's method).
    #[arg(long, default_value = "sah")]
    pub builder: BuilderKind,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// After building, optimise the tree by reinsertion (Bittner et al. 2013).
    #[arg(long)]
    pub optimize: bool,
    /// Bins per axis for `--builder sah` (2 to 64).
    #[arg(long, default_value_t = Builder::DEFAULT_BINS)]
    pub bins: usize,
    /// Neighbour search radius for `--builder ploc`.
    #[arg(long, default_value_t = Builder::DEFAULT_PLOC_RADIUS)]
    pub ploc_radius: usize,
    /// Extra references `--builder sbvh` may make by cutting primitives, in percent of the
    /// primitives.
    #[arg(long, default_value_t = Builder::DEFAULT_DUPLICATION)]
    pub duplication: u32,
    /// Largest leaf (default: 3 for midpoint, 8 for the SAH-driven builders).
    #[arg(long)]
    pub max_leaf: Option<usize>,
    /// How the tree reaches the primitives: `ordered` copies them into leaf order (faster; the
    /// copy counts in build time and bytes), `indexed` reads the scene's own.
    #[arg(long, default_value = "ordered")]
    pub layout: Layout,
    /// Write a scene's instances out as triangles and build one flat tree over them (the
    /// reference an instanced scene's answers and speed are compared with).
    #[arg(long)]
    pub flatten: bool,
}

impl BuildArgs {
    pub fn options(&self) -> BuildOptions {
        let mut o = BuildOptions::new(self.builder);
        o.optimize = self.optimize;
        o.builder = match o.builder {
            Builder::Sah { .. } => Builder::Sah { bins: self.bins },
            Builder::Ploc { .. } => Builder::Ploc {
                radius: self.ploc_radius,
            },
            Builder::Sbvh { .. } => Builder::Sbvh {
                duplication: self.duplication,
            },
            b => b,
        };
        if let Some(m) = self.max_leaf {
            o.max_leaf_size = m;
        }
        o
    }

    /// The options of the tree over `g`: [`BuildArgs::options`], with one instance a leaf
    /// where `g` has instances unless `--max-leaf` says otherwise
    /// ([`SceneGeometry::top_level_options`]).
    pub fn top_level_options(&self, g: &SceneGeometry) -> BuildOptions {
        match self.max_leaf {
            Some(_) => self.options(),
            None => g.top_level_options(&self.options()),
        }
    }

    /// Check the numbers a user gave.
    pub fn check(&self) -> Result<()> {
        anyhow::ensure!(
            (2..=arbor_bvh::MAX_BINS).contains(&self.bins),
            "--bins must be between 2 and {}",
            arbor_bvh::MAX_BINS
        );
        anyhow::ensure!(self.ploc_radius >= 1, "--ploc-radius must be at least 1");
        anyhow::ensure!(
            self.duplication <= 1000,
            "--duplication must be between 0 and 1000 (percent of the primitives)"
        );
        anyhow::ensure!(self.max_leaf != Some(0), "--max-leaf must be at least 1");
        Ok(())
    }

    /// A rayon pool of the requested size.
    pub fn pool(&self) -> Result<rayon::ThreadPool> {
        self.check()?;
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(n) = self.threads {
            anyhow::ensure!(n > 0, "--threads must be at least 1");
            b = b.num_threads(n);
        }
        b.build().context("cannot start the worker threads")
    }
}

/// Load a scene and print its warnings.
pub fn load_scene(spec: &str) -> Result<Scene> {
    let scene = Scene::load(spec)?;
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    Ok(scene)
}

/// Build the acceleration in its layout, timed (the leaf-order copy included), in
/// milliseconds. A scene with instanced meshes first gets their trees rebuilt with the same
/// accelerator and builder (they were built with the defaults when it loaded); the time is
/// that of both levels.
pub fn build_accel(scene: &mut Scene, args: &BuildArgs) -> Result<(Accel<SceneGeometry>, f64)> {
    if args.flatten {
        *scene = scene.flattened();
    }
    let start = std::time::Instant::now();
    scene
        .geometry
        .rebuild_bottom_levels(args.accel, &args.options())
        .with_context(|| {
            format!(
                "cannot build the instanced meshes' trees of `{}`",
                scene.name
            )
        })?;
    let accel = scene
        .geometry
        .build_accel(
            args.accel,
            &args.top_level_options(&scene.geometry),
            args.layout,
        )
        .with_context(|| {
            format!(
                "cannot build an acceleration structure over `{}`",
                scene.name
            )
        })?;
    Ok((accel, start.elapsed().as_secs_f64() * 1e3))
}

/// A `--packet` value: 1 (single rays), 8 or 16.
pub(crate) fn parse_packet(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n @ (1 | 8 | 16)) => Ok(n),
        _ => Err(format!("'{s}': a packet holds 1, 8 or 16 rays")),
    }
}
