//! `arbor bench`: brute force, every builder and the peer libraries on the same rays, with
//! one warm-up and N timed runs each, contenders interleaved run by run so machine drift hits
//! all alike. Writes `report.md`, `results.csv`, `results.json` and charts.

pub mod charts;
mod report;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use arbor_bvh::{Accel, AccelKind, BuildOptions, BuilderKind, Primitives, Ray, SahCosts};
use arbor_render::{Scene, SceneGeometry};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use crate::trace::{agreement, strided, trace, Agreement, Answer, Layout, Prepared};
use crate::workloads::{generate, Frame, Workload};

/// What to measure.
#[derive(Clone, Debug)]
pub struct Plan {
    /// Scene specs: OBJ paths or built-ins.
    pub scenes: Vec<String>,
    /// Builders, each with or without `--optimize`.
    pub builders: Vec<(BuilderKind, bool)>,
    pub workloads: Vec<Workload>,
    pub threads: Vec<usize>,
    pub runs: usize,
    pub peers: bool,
    /// Rays of each workload brute force traces (every k-th); its rate is extrapolated.
    /// `None`: as many as take about 2^25 triangle tests (64 to 4,096): its cost per ray is
    /// the same for every ray, so a small sample times it well.
    pub brute_rays: Option<usize>,
    /// Trace only this many rays of each workload (every k-th), for every contender.
    pub rays: Option<usize>,
    pub out: PathBuf,
    /// The command line, for the report.
    pub command: String,
}

/// How the structure of one contender came out on one scene.
#[derive(Clone, Debug, Serialize)]
pub struct Built {
    pub contender: String,
    /// `(threads, median build ms)`.
    pub build_ms: Vec<(usize, f64)>,
    pub bytes: Option<usize>,
    pub bytes_per_triangle: Option<f64>,
    pub sah_cost: Option<f64>,
}

/// One timed run.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub scene: String,
    pub triangles: usize,
    pub contender: String,
    pub workload: String,
    pub threads: usize,
    pub run: usize,
    pub rays: usize,
    pub trace_ms: f64,
    pub mrays_per_s: f64,
}

/// A contender on one workload of one scene.
#[derive(Clone, Debug, Serialize)]
pub struct Traced {
    pub contender: String,
    pub workload: String,
    pub rays: usize,
    /// `(threads, median, min, max)` Mrays/s.
    pub mrays_per_s: Vec<(usize, f64, f64, f64)>,
    pub box_tests_per_ray: Option<f64>,
    pub prim_tests_per_ray: Option<f64>,
    /// Against the first arbor builder's answers on the same rays.
    pub agreement: AgreementReport,
}

#[derive(Clone, Debug, Serialize)]
pub struct AgreementReport {
    pub rays: usize,
    pub hit_mismatches: usize,
    pub t_mismatches: usize,
    pub agrees: bool,
}

impl From<Agreement> for AgreementReport {
    fn from(a: Agreement) -> Self {
        Self {
            rays: a.rays,
            hit_mismatches: a.hit_mismatches,
            t_mismatches: a.t_mismatches,
            agrees: a.agrees(),
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct SceneResult {
    pub scene: String,
    pub triangles: usize,
    /// Rays per workload brute force traced.
    pub brute_rays: usize,
    pub built: Vec<Built>,
    pub traced: Vec<Traced>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Results {
    pub machine: String,
    pub date: String,
    pub command: String,
    pub runs: usize,
    pub scenes: Vec<SceneResult>,
    #[serde(skip)]
    pub rows: Vec<Row>,
}

enum Engine {
    Arbor(Prepared),
    Brute,
    #[cfg(feature = "peers")]
    Peer(Box<dyn crate::peers::Peer>),
}

struct Contender {
    name: String,
    engine: Engine,
    primary_only: bool,
    /// Trace only every k-th ray, at most this many (brute force and slow peers).
    max_rays: Option<usize>,
}

impl Contender {
    fn trace(&self, g: &SceneGeometry, rays: &[Ray], shadow: bool) -> Vec<Answer> {
        match &self.engine {
            Engine::Arbor(a) => a.trace(g, rays, shadow, false).answers,
            Engine::Brute => trace(&Accel::Brute, g, rays, shadow, false).answers,
            #[cfg(feature = "peers")]
            Engine::Peer(p) => p.trace(rays, shadow),
        }
    }
}

/// A build slower than this is timed once rather than three times.
const SLOW_BUILD_MS: f64 = 1000.0;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start worker threads")
}

/// The name of a builder contender.
pub fn builder_name(b: BuilderKind, optimize: bool) -> String {
    if optimize {
        format!("arbor-{b}+opt")
    } else {
        format!("arbor-{b}")
    }
}

/// Build every contender at one thread count; returns them with `(name, build ms, bytes,
/// SAH cost)`.
#[allow(clippy::type_complexity)]
fn build_all(
    plan: &Plan,
    g: &SceneGeometry,
    threads: usize,
    brute_rays: usize,
) -> Result<Vec<(Contender, f64, Option<usize>, Option<f64>)>> {
    let pool = pool(threads)?;
    let build_runs = plan.runs.clamp(1, 3);
    let mut out = Vec::new();
    out.push((
        Contender {
            name: "brute".into(),
            engine: Engine::Brute,
            primary_only: false,
            max_rays: Some(brute_rays),
        },
        0.0,
        Some(0),
        None,
    ));
    for &(b, optimize) in &plan.builders {
        let mut o = BuildOptions::new(b);
        o.optimize = optimize;
        let mut times = Vec::new();
        let mut accel = None;
        for _ in 0..build_runs {
            let start = Instant::now();
            let a = pool.install(|| Accel::build(AccelKind::Bvh, g, &o))?;
            accel = Some(Prepared::new(a, g, Layout::Ordered));
            times.push(start.elapsed().as_secs_f64() * 1e3);
            if times[times.len() - 1] > SLOW_BUILD_MS {
                break;
            }
        }
        let accel = accel.expect("at least one build");
        let bvh = accel.accel.bvh().expect("a tree");
        let (bytes, sah) = (accel.bytes(), bvh.sah_cost(SahCosts::default()));
        out.push((
            Contender {
                name: builder_name(b, optimize),
                engine: Engine::Arbor(accel),
                primary_only: false,
                max_rays: None,
            },
            median(&mut times),
            Some(bytes),
            Some(sah),
        ));
    }
    #[cfg(feature = "peers")]
    if plan.peers {
        for kind in crate::peers::all() {
            let mut times = Vec::new();
            let mut built = None;
            for _ in 0..build_runs {
                let start = Instant::now();
                let p = pool
                    .install(|| (kind.build)(&g.triangles, threads))
                    .map_err(|e| anyhow::anyhow!("{}: {e}", kind.name))?;
                times.push(start.elapsed().as_secs_f64() * 1e3);
                built = Some(p);
                if times[times.len() - 1] > SLOW_BUILD_MS {
                    break;
                }
            }
            let p = built.expect("at least one build");
            let bytes = p.bytes();
            out.push((
                Contender {
                    name: kind.name.to_string(),
                    engine: Engine::Peer(p),
                    primary_only: kind.primary_only,
                    max_rays: kind.max_rays,
                },
                median(&mut times),
                bytes,
                None,
            ));
        }
    }
    #[cfg(not(feature = "peers"))]
    if plan.peers {
        bail!("this arbor was built without peers: build with `cargo build --release --features peers` (after scripts/install-peers)");
    }
    Ok(out)
}

/// Run the plan and write everything to `plan.out`.
pub fn run(plan: &Plan) -> Result<Results> {
    if plan.builders.is_empty() {
        bail!("--builders must name at least one builder: its answers are the reference");
    }
    std::fs::create_dir_all(&plan.out)
        .with_context(|| format!("cannot create {}", plan.out.display()))?;
    let bar = ProgressBar::new(0).with_style(
        ProgressStyle::with_template(
            "{spinner} bench [{bar:40}] {pos}/{len} {msg} ({elapsed}, eta {eta})",
        )
        .expect("static template")
        .progress_chars("=> "),
    );
    let mut results = Results {
        machine: report::machine(),
        date: report::date(),
        command: plan.command.clone(),
        runs: plan.runs,
        scenes: Vec::new(),
        rows: Vec::new(),
    };
    for spec in &plan.scenes {
        let scene = Scene::load(spec).with_context(|| format!("scene {spec}"))?;
        let g = &scene.geometry;
        bar.set_message(scene.name.clone());
        let frame = Frame::of(g);
        let workloads: Vec<(Workload, Vec<Ray>)> = plan
            .workloads
            .iter()
            .map(|&w| {
                let all = generate(w, &frame);
                match plan.rays {
                    Some(n) => (w, strided(&all, n).0),
                    None => (w, all),
                }
            })
            .collect();
        let brute_rays = plan
            .brute_rays
            .unwrap_or(((1usize << 25) / g.len().max(1)).clamp(64, 4096));
        let mut built: Vec<Built> = Vec::new();
        let mut traced: Vec<Traced> = Vec::new();
        for &threads in &plan.threads {
            let contenders = build_all(plan, g, threads, brute_rays)?;
            for (c, ms, bytes, sah) in &contenders {
                match built.iter_mut().find(|b| b.contender == c.name) {
                    Some(b) => b.build_ms.push((threads, *ms)),
                    None => built.push(Built {
                        contender: c.name.clone(),
                        build_ms: vec![(threads, *ms)],
                        bytes: *bytes,
                        bytes_per_triangle: bytes
                            .map(|b| b as f64 / g.triangles.len().max(1) as f64),
                        sah_cost: *sah,
                    }),
                }
            }
            let pool = pool(threads)?;
            for (w, rays) in &workloads {
                let shadow = w.is_shadow();
                let active: Vec<&Contender> = contenders
                    .iter()
                    .map(|(c, ..)| c)
                    .filter(|c| !c.primary_only || (*w == Workload::Primary && plan.rays.is_none()))
                    .collect();
                let samples: Vec<Option<Vec<Ray>>> = active
                    .iter()
                    .map(|c| {
                        c.max_rays
                            .filter(|&m| m < rays.len())
                            .map(|m| strided(rays, m).0)
                    })
                    .collect();
                let rays_of = |k: usize| -> &[Ray] { samples[k].as_deref().unwrap_or(rays) };
                bar.inc_length(((plan.runs + 1) * active.len()) as u64);
                let mut times: Vec<Vec<f64>> = vec![Vec::new(); active.len()];
                let mut first_answers: Vec<Vec<Answer>> = vec![Vec::new(); active.len()];
                for run in 0..=plan.runs {
                    for (k, c) in active.iter().enumerate() {
                        let r = rays_of(k);
                        let start = Instant::now();
                        let answers = pool.install(|| c.trace(g, r, shadow));
                        let secs = start.elapsed().as_secs_f64();
                        bar.inc(1);
                        if run == 0 {
                            first_answers[k] = answers;
                            continue;
                        }
                        times[k].push(secs * 1e3);
                        results.rows.push(Row {
                            scene: scene.name.clone(),
                            triangles: g.triangles.len(),
                            contender: c.name.clone(),
                            workload: w.to_string(),
                            threads,
                            run,
                            rays: r.len(),
                            trace_ms: secs * 1e3,
                            mrays_per_s: r.len() as f64 / secs / 1e6,
                        });
                    }
                }
                // The reference: the first arbor builder, on all rays.
                let reference = active
                    .iter()
                    .position(|c| matches!(c.engine, Engine::Arbor(_)))
                    .map(|k| first_answers[k].clone())
                    .expect("at least one builder");
                for (k, c) in active.iter().enumerate() {
                    let mut ms = times[k].clone();
                    let r = rays_of(k).len();
                    let mrays = |t: f64| r as f64 / (t / 1e3) / 1e6;
                    let med = median(&mut ms);
                    let stat = (threads, mrays(med), mrays(ms[ms.len() - 1]), mrays(ms[0]));
                    if let Some(t) = traced
                        .iter_mut()
                        .find(|t| t.contender == c.name && t.workload == w.name())
                    {
                        t.mrays_per_s.push(stat);
                        continue;
                    }
                    let expected: Vec<Answer> = match c.max_rays {
                        Some(m) if m < rays.len() => strided(&reference, m).0,
                        _ => reference.clone(),
                    };
                    let (box_tests, prim_tests) = match &c.engine {
                        Engine::Arbor(a) => {
                            let s = pool.install(|| a.trace(g, rays, shadow, true)).stats;
                            let n = rays.len().max(1) as f64;
                            (Some(s.box_tests as f64 / n), Some(s.prim_tests as f64 / n))
                        }
                        Engine::Brute => (
                            Some(0.0),
                            Some(if shadow { f64::NAN } else { g.len() as f64 }),
                        ),
                        #[cfg(feature = "peers")]
                        Engine::Peer(_) => (None, None),
                    };
                    traced.push(Traced {
                        contender: c.name.clone(),
                        workload: w.to_string(),
                        rays: r,
                        mrays_per_s: vec![stat],
                        box_tests_per_ray: box_tests,
                        prim_tests_per_ray: prim_tests.filter(|x| x.is_finite()),
                        agreement: agreement(&first_answers[k], &expected, frame.d).into(),
                    });
                }
            }
        }
        results.scenes.push(SceneResult {
            scene: scene.name.clone(),
            triangles: g.triangles.len(),
            brute_rays,
            built,
            traced,
        });
        // Write as we go, so a long run that is stopped still leaves its results.
        report::write_all(&plan.out, &results)?;
    }
    bar.finish_and_clear();
    report::write_all(&plan.out, &results)?;
    Ok(results)
}

/// The scenes of a directory: every `.obj`, by file name.
pub fn scenes_in(dir: &Path) -> Result<Vec<String>> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read the scene directory {}", dir.display()))?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("obj")))
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    v.sort();
    if v.is_empty() {
        bail!("no .obj files in {}", dir.display());
    }
    Ok(v)
}
