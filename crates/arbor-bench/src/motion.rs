//! The benchmark of scenes that move: per frame, what each update strategy costs and how
//! good a tree it leaves, for a deforming mesh (a wave through it) and for instances that
//! drift apart; and an instanced scene against the same scene flattened, traced on the same
//! rays (with Embree's own instances beside, when the peers are built in).
//!
//! Every frame of every strategy traces the same camera rays (a sample of the primary
//! workload of the first pose's frame), and the answers of all strategies are compared frame
//! by frame: a strategy that left a wrong tree would show as a mismatch in the table.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use arbor_bvh::{
    AccelKind, BuildOptions, BuilderKind, Isa, Layout, Ray, SahCosts, UpdateStrategy, UpdatedTree,
};
use arbor_render::{Scene, SceneGeometry, Wave};
use indicatif::{ProgressBar, ProgressStyle};

use crate::charts;
use crate::trace::{trace_indexed, Answer};
use crate::workloads::{generate, Frame, Workload};

/// How the tree of a frame is made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// A binary tree kept by a strategy (traced as it is, reading the scene's primitives).
    Binary(UpdateStrategy),
    /// The 8-wide tree of triangle blocks (the default accelerator) kept by a strategy: a
    /// refit regrows it directly, a rebuild collapses a new binary tree
    /// ([`arbor_bvh::WideUpdater`]).
    Wide(UpdateStrategy),
    /// Instances only: every instanced mesh's tree and the top level rebuilt each frame.
    RebuildAll,
}

impl Method {
    pub fn name(&self) -> String {
        match self {
            Method::Binary(s) => format!("bvh2 {}", s.name()),
            Method::Wide(s) => format!("bvh8 {}", s.name()),
            Method::RebuildAll => "rebuild-all-levels".into(),
        }
    }
}

/// One frame of one strategy.
#[derive(Clone, Copy, Debug)]
pub struct FrameResult {
    pub update_ms: f64,
    pub trace_ms: f64,
    pub sah_cost: f64,
    pub rebuilt: bool,
    /// Rays whose answer differs from the first strategy's at this frame.
    pub mismatches: usize,
}

/// A moving scene's run: per strategy, per frame.
pub struct MotionRun {
    pub scene: String,
    pub what: String,
    pub rays: usize,
    pub results: Vec<(Method, Vec<FrameResult>)>,
}

/// The plan of a motion benchmark.
pub struct MotionPlan {
    pub frames: usize,
    pub fps: f32,
    /// Camera rays traced a frame (a strided sample of the primary workload).
    pub rays: usize,
}

fn bar(len: u64, what: &str) -> ProgressBar {
    ProgressBar::new(len).with_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} {what} [{{bar:40}}] {{pos}}/{{len}} frames {{elapsed}} (eta {{eta}})"
        ))
        .expect("static template")
        .progress_chars("=> "),
    )
}

/// The camera rays of the scene's first pose.
fn camera_rays(g: &SceneGeometry, n: usize) -> (Vec<Ray>, Frame) {
    let frame = Frame::of(g);
    let (rays, _) = crate::trace::strided(&generate(Workload::Primary, &frame), n);
    (rays, frame)
}

/// Run `methods` over the poses of `scene` (each pose made by `at_time`, untimed).
pub fn run_motion(
    scene: &Scene,
    what: &str,
    methods: &[Method],
    plan: &MotionPlan,
) -> Result<MotionRun> {
    let (rays, _) = camera_rays(&scene.geometry, plan.rays);
    let poses: Vec<Scene> = (0..plan.frames)
        .map(|k| scene.at_time(k as f32 / plan.fps))
        .collect::<Result<_, _>>()?;
    let costs = SahCosts::default();
    // One untimed pass first, so that the first strategy does not pay for cold caches.
    {
        let g = &poses[0].geometry;
        let warm = g.build_accel(
            AccelKind::Bvh,
            &g.top_level_options(&BuildOptions::default()),
            Layout::default(),
        )?;
        trace_indexed(&warm, g, &rays, false, false, &|h| h.prim);
    }
    let mut results: Vec<(Method, Vec<FrameResult>)> = Vec::new();
    let mut reference: Vec<Vec<Answer>> = Vec::new();
    for &method in methods {
        let b = bar(
            plan.frames as u64,
            &format!("{} {}", scene.name, method.name()),
        );
        let mut frames = Vec::with_capacity(plan.frames);
        let mut kept: Option<UpdatedTree> = None;
        for (k, pose) in poses.iter().enumerate() {
            let g = &pose.geometry;
            let index = g.flat_index();
            let (update_ms, sah_cost, rebuilt, answers, trace_ms) = match method {
                Method::Binary(strategy) | Method::Wide(strategy) => {
                    let report = match &mut kept {
                        None => {
                            let start = Instant::now();
                            let options = g.top_level_options(&BuildOptions::default());
                            let wide = matches!(method, Method::Wide(_)).then(Isa::best);
                            let u = UpdatedTree::new(g, strategy, &options, wide)?;
                            let ms = start.elapsed().as_secs_f64() * 1e3;
                            let cost = u.sah_cost(costs);
                            kept = Some(u);
                            (ms, cost, true)
                        }
                        Some(u) => {
                            let r = u.update(g)?;
                            (r.ms, r.sah_cost, r.rebuilt)
                        }
                    };
                    let tree = kept.as_ref().expect("made above").query();
                    let t = trace_indexed(tree, g, &rays, false, false, &index);
                    (report.0, report.1, report.2, t.answers, t.seconds * 1e3)
                }
                Method::RebuildAll => {
                    let start = Instant::now();
                    let mut g = g.clone();
                    g.rebuild_bottom_levels(AccelKind::Bvh, &BuildOptions::default())?;
                    let options = g.top_level_options(&BuildOptions::default());
                    let accel = g.build_accel(AccelKind::Bvh2, &options, Layout::default())?;
                    let ms = start.elapsed().as_secs_f64() * 1e3;
                    let cost = accel.sah_cost(costs).unwrap_or(0.0);
                    let t = trace_indexed(&accel, &g, &rays, false, false, &index);
                    (ms, cost, true, t.answers, t.seconds * 1e3)
                }
            };
            let mismatches = match reference.get(k) {
                Some(r) => r.iter().zip(&answers).filter(|(a, b)| a != b).count(),
                None => {
                    reference.push(answers);
                    0
                }
            };
            frames.push(FrameResult {
                update_ms,
                trace_ms,
                sah_cost,
                rebuilt,
                mismatches,
            });
            b.inc(1);
        }
        b.finish_and_clear();
        results.push((method, frames));
    }
    Ok(MotionRun {
        scene: scene.name.clone(),
        what: what.to_string(),
        rays: rays.len(),
        results,
    })
}

/// The strategies of a deforming mesh.
pub fn deforming_methods() -> Vec<Method> {
    vec![
        Method::Binary(UpdateStrategy::Refit),
        Method::Binary(UpdateStrategy::RefitOptimize { rounds: 2 }),
        Method::Binary(UpdateStrategy::Rebuild(BuilderKind::Lbvh)),
        Method::Binary(UpdateStrategy::Rebuild(BuilderKind::Ploc)),
        Method::Binary(UpdateStrategy::Rebuild(BuilderKind::Sah)),
        Method::Binary(UpdateStrategy::DEFAULT),
        Method::Wide(UpdateStrategy::Refit),
        Method::Wide(UpdateStrategy::Rebuild(BuilderKind::Lbvh)),
        Method::Wide(UpdateStrategy::Rebuild(BuilderKind::Sah)),
        Method::Wide(UpdateStrategy::DEFAULT),
    ]
}

/// The strategies of moving instances: the top level only, refitted or rebuilt, or both
/// levels rebuilt.
pub fn instance_methods() -> Vec<Method> {
    vec![
        Method::Binary(UpdateStrategy::Refit),
        Method::Binary(UpdateStrategy::RefitOptimize { rounds: 2 }),
        Method::Binary(UpdateStrategy::Rebuild(BuilderKind::Lbvh)),
        Method::Binary(UpdateStrategy::Rebuild(BuilderKind::Sah)),
        Method::Binary(UpdateStrategy::DEFAULT),
        Method::RebuildAll,
    ]
}

/// A deforming scene: `spec` with a wave through its loose triangles that swells from rest to
/// `height` (a fraction of the mesh's largest side) over `seconds`, a crest a second.
pub fn deforming(spec: &str, height: f32, seconds: f32) -> Result<Scene> {
    let mut scene = Scene::load(spec).with_context(|| format!("cannot load {spec}"))?;
    let b = scene.geometry.scene_bounds();
    let mut wave = Wave::across(&b, height);
    wave.swell = seconds;
    scene.set_wave(wave);
    Ok(scene)
}

/// The instanced scene against itself flattened (and Embree, given as rows already made):
/// Mrays/s of each workload, median of `runs`, on the same rays, at the pool's threads.
pub struct FlatComparison {
    pub scene: String,
    pub instances: usize,
    pub triangles_seen: usize,
    pub rows: Vec<FlatRow>,
}

/// One contender of a [`FlatComparison`].
pub struct FlatRow {
    pub contender: String,
    pub build_ms: f64,
    pub bytes: usize,
    /// Mrays/s of the primary, incoherent and shadow workloads.
    pub mrays: [f64; 3],
    /// Whether every workload's answers agree with the flat tree's.
    pub agrees: bool,
}

/// A ray set's answers (closest hits, or occlusion when asked) and the seconds tracing took.
pub type Tracer<'a> = dyn Fn(&[Ray], bool) -> (Vec<Answer>, f64) + 'a;

/// Trace the three workloads with `trace` (the answers of a ray set, closest hits or
/// occlusion when asked, and the seconds the tracing took): the median Mrays/s of `runs`
/// after a warm-up, and the answers.
pub fn rates(
    trace: &Tracer,
    workloads: &[Vec<Ray>; 3],
    runs: usize,
) -> ([f64; 3], Vec<Vec<Answer>>) {
    let mut out = [0.0; 3];
    let mut answers = Vec::new();
    for (i, (w, rays)) in Workload::ALL.iter().zip(workloads).enumerate() {
        let mut times = Vec::new();
        let mut last = Vec::new();
        for _ in 0..=runs {
            let (a, seconds) = trace(rays, w.is_shadow());
            times.push(seconds);
            last = a;
        }
        times.remove(0);
        out[i] = rays.len() as f64 / crate::median(&times).unwrap_or(f64::NAN) / 1e6;
        answers.push(last);
    }
    (out, answers)
}

/// Write the motion runs and the flat comparison as `report.md` with charts in `out`.
pub fn write_report(
    out: &Path,
    runs: &[MotionRun],
    flat: Option<&FlatComparison>,
    memory: &str,
    command: &str,
) -> Result<()> {
    std::fs::create_dir_all(out)?;
    let fonts = charts::register_font();
    let mut md = String::new();
    writeln!(md, "# Scenes that move: update strategies per frame\n")?;
    writeln!(md, "Made by `{command}`.\n")?;
    writeln!(md, "{memory}\n")?;
    for run in runs {
        writeln!(md, "## {} ({})\n", run.scene, run.what)?;
        writeln!(
            md,
            "{} frames, {} camera rays a frame. Update ms is the mean over the frames after the first (which builds every strategy's tree), so a policy's rare rebuilds count in it; trace ms is the median over frames; frame ms is their sum; SAH cost is the \
             binary tree's for `bvh2` rows and the 8-wide tree's (one traversal step a wide node) for `bvh8` rows; mismatches are rays \
             whose answer differs from the first strategy's in the same frame.\n",
            run.results.first().map_or(0, |r| r.1.len()),
            run.rays
        )?;
        writeln!(md, "| strategy | update ms | trace ms | frame ms | SAH first | SAH max | SAH last | rebuilds | rebuild frames | mismatches |")?;
        writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|---|---:|")?;
        for (m, frames) in &run.results {
            // The first frame builds the tree for every strategy: the means are over the
            // updates after it.
            let later = &frames[1.min(frames.len())..];
            let l = later.len().max(1) as f64;
            let upd = later.iter().map(|f| f.update_ms).sum::<f64>() / l;
            let tr = crate::median(&frames.iter().map(|f| f.trace_ms).collect::<Vec<_>>())
                .unwrap_or(0.0);
            let max = frames.iter().map(|f| f.sah_cost).fold(0.0, f64::max);
            let rebuild_frames: Vec<usize> = later
                .iter()
                .enumerate()
                .filter(|(_, f)| f.rebuilt)
                .map(|(i, _)| i + 1)
                .collect();
            let shown = if rebuild_frames.len() == later.len() && !later.is_empty() {
                "every frame".to_string()
            } else {
                rebuild_frames
                    .iter()
                    .map(|i| i.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            writeln!(
                md,
                "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} | {} |",
                m.name(),
                upd,
                tr,
                upd + tr,
                frames.first().map_or(0.0, |f| f.sah_cost),
                max,
                frames.last().map_or(0.0, |f| f.sah_cost),
                rebuild_frames.len(),
                shown,
                frames.iter().map(|f| f.mismatches).sum::<usize>()
            )?;
        }
        writeln!(md)?;
        let stem = out.join(format!("updates-{}", slug(&run.scene)));
        // The marks are the rebuilds of the default policy on the tree queries trace by
        // default (the 8-wide one where the run has it).
        let has_wide = run
            .results
            .iter()
            .any(|(m, _)| matches!(m, Method::Wide(_)));
        if fonts.is_ok() {
            let cost: Vec<(String, Vec<(f64, f64)>)> = run
                .results
                .iter()
                .map(|(m, f)| {
                    (
                        m.name(),
                        f.iter()
                            .enumerate()
                            .map(|(i, r)| (i as f64, r.sah_cost))
                            .collect(),
                    )
                })
                .collect();
            let time: Vec<(String, Vec<(f64, f64)>)> = run
                .results
                .iter()
                .map(|(m, f)| {
                    (
                        m.name(),
                        f.iter()
                            .enumerate()
                            .skip(1)
                            .map(|(i, r)| (i as f64, r.update_ms + r.trace_ms))
                            .collect(),
                    )
                })
                .collect();
            let marks: Vec<f64> = run
                .results
                .iter()
                .find(|(m, _)| {
                    matches!(m, Method::Wide(UpdateStrategy::DEFAULT))
                        || *m == Method::Binary(UpdateStrategy::DEFAULT) && !has_wide
                })
                .map(|(_, f)| {
                    f.iter()
                        .enumerate()
                        .skip(1)
                        .filter(|(_, r)| r.rebuilt)
                        .map(|(i, _)| i as f64)
                        .collect()
                })
                .unwrap_or_default();
            charts::line_panels(
                &stem,
                &format!(
                    "{} ({}): dashed lines, the frames where {} rebuilds",
                    run.scene,
                    run.what,
                    if has_wide { "bvh8 auto" } else { "bvh2 auto" }
                ),
                &[
                    charts::LinePanel {
                        y_label: "SAH cost",
                        series: &cost,
                        log: false,
                    },
                    charts::LinePanel {
                        y_label: "frame ms (update + trace)",
                        series: &time,
                        log: false,
                    },
                ],
                "frame",
                &marks,
            )?;
            let name = stem.file_name().expect("a stem").to_string_lossy();
            writeln!(md, "![{}]({name}.png)\n", run.scene)?;
        }
    }
    if let Some(f) = flat {
        writeln!(
            md,
            "## Instanced against flattened: {} ({} instances, {} triangles seen)\n",
            f.scene, f.instances, f.triangles_seen
        )?;
        writeln!(md, "Full workloads (2^20 rays each) of the instanced scene's frame, the same rays for every row; Mrays/s, median of the runs.\n")?;
        writeln!(md, "| contender | build ms | bytes | primary | incoherent | shadow | agrees with the flat tree |")?;
        writeln!(md, "|---|---:|---:|---:|---:|---:|---|")?;
        for r in &f.rows {
            writeln!(
                md,
                "| {} | {:.1} | {} | {:.2} | {:.2} | {:.2} | {} |",
                r.contender,
                r.build_ms,
                r.bytes,
                r.mrays[0],
                r.mrays[1],
                r.mrays[2],
                if r.agrees { "yes" } else { "NO" }
            )?;
        }
        writeln!(md)?;
    }
    if let Err(e) = fonts {
        writeln!(md, "Charts were not drawn: {e}.\n")?;
    }
    std::fs::write(out.join("report.md"), md)?;
    Ok(())
}

fn slug(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect::<String>()
        .split('-')
        .filter(|p| !p.is_empty())
        .collect::<Vec<_>>()
        .join("-")
}
