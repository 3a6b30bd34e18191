//! `arbor bench`: brute force, every builder and the peer libraries on the same rays, with
//! one warm-up and N timed runs each, contenders interleaved run by run so machine drift hits
//! all alike. Writes `report.md`, `results.csv`, `results.json` and charts.
//!
//! A run goes scene by scene: generate the workloads, then at each thread count build every
//! contender ([`build_contenders`]), time each workload ([`time_workload`]) and fold the
//! times and answers into the results ([`summarise`]).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use arbor_bvh::{
    Accel, AccelKind, Brute, BuildOptions, BuilderKind, Isa, Layout, Primitives, Ray, SahCosts,
};
use arbor_render::{Scene, SceneGeometry};
use indicatif::{ProgressBar, ProgressStyle};

use crate::contender::ContenderId;
use crate::median;
use crate::memory;
use crate::report;
use crate::results::{BuildTime, Built, Rate, Results, Row, SceneResult, Traced};
use crate::trace::{agreement, packet_options, strided, trace, trace_with, Answer};
use crate::workloads::{generate, Frame, Workload};

/// What to measure.
#[derive(Clone, Debug)]
pub struct Plan {
    /// Scene specs: OBJ paths or built-ins.
    pub scenes: Vec<String>,
    /// Builders, each with or without `--optimize`.
    pub builders: Vec<(BuilderKind, bool)>,
    /// Tree widths to time for each builder: 2 (the binary tree), 4 and 8.
    pub widths: Vec<usize>,
    /// ISAs of the wide trees' node tests: `None` the best for each width; more than one
    /// gives a row per ISA (each lowered to one that fits the width, duplicates dropped).
    pub isas: Vec<Option<Isa>>,
    pub workloads: Vec<Workload>,
    pub threads: Vec<usize>,
    /// Packet sizes (8, 16) the widest tree also traces the primary workload in.
    pub packets: Vec<usize>,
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

enum Engine {
    /// A tree, and the rays it traces together (1: single rays).
    Arbor(Accel<SceneGeometry>, usize),
    Brute,
    #[cfg(feature = "peers")]
    Peer(Box<dyn crate::peers::Peer>),
}

/// A contender ready to trace.
struct Contender {
    id: ContenderId,
    engine: Engine,
    primary_only: bool,
    /// Trace only every k-th ray, at most this many (brute force and slow peers).
    max_rays: Option<usize>,
}

impl Contender {
    fn trace(&self, g: &SceneGeometry, rays: &[Ray], workload: Workload) -> Vec<Answer> {
        let shadow = workload.is_shadow();
        match &self.engine {
            Engine::Arbor(a, 1) => trace(a, g, rays, shadow, false).answers,
            Engine::Arbor(a, packet) => {
                let options = packet_options(*packet, rays, workload);
                trace_with(a, g, rays, shadow, &options, &|h| h.prim).answers
            }
            Engine::Brute => trace(&Brute, g, rays, shadow, false).answers,
            #[cfg(feature = "peers")]
            Engine::Peer(p) => p.trace(rays, shadow),
        }
    }
}

/// A contender and how its build came out.
struct BuiltContender {
    contender: Contender,
    build_ms: f64,
    bytes: Option<usize>,
    sah_cost: Option<f64>,
}

/// A build slower than this is timed once rather than three times.
const SLOW_BUILD_MS: f64 = 1000.0;

/// Builds faster than this are repeated past `runs`, until their time together reaches it
/// (at most [`MOST_BUILDS`]): three builds of a few milliseconds on a shared machine gave
/// medians a third apart from one bench run to the next.
const BUILD_BUDGET_MS: f64 = 300.0;

/// The most builds a contender is timed over.
const MOST_BUILDS: usize = 15;

fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start worker threads")
}

/// Whether a contender's builds so far (`times`, ms) are enough: `runs` of them and
/// [`BUILD_BUDGET_MS`] together (or [`MOST_BUILDS`]), or one slower than [`SLOW_BUILD_MS`].
fn builds_enough(times: &[f64], runs: usize) -> bool {
    let spent: f64 = times.iter().sum();
    let last = times.last().copied().unwrap_or(0.0);
    (times.len() >= runs && (spent >= BUILD_BUDGET_MS || times.len() >= MOST_BUILDS))
        || last > SLOW_BUILD_MS
}

/// Build each contender `runs` times or more ([`builds_enough`]), in rounds: every
/// contender once a round, in turn, so that drift of the machine hits all alike (one
/// contender's builds after another's, sah's and embree-medium's medians moved by a fifth
/// against each other from one bench run to the next). Each contender's previous build is
/// dropped before it builds again. Returns the last builds, each with its median ms.
fn build_in_rounds<'a>(
    runs: usize,
    makers: Vec<Box<dyn Fn() -> Result<BuiltContender> + 'a>>,
) -> Result<Vec<BuiltContender>> {
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); makers.len()];
    let mut built: Vec<Option<BuiltContender>> = makers.iter().map(|_| None).collect();
    while times.iter().any(|t| !builds_enough(t, runs)) {
        for (i, make) in makers.iter().enumerate() {
            if builds_enough(&times[i], runs) {
                continue;
            }
            built[i] = None;
            let start = Instant::now();
            let b = make()?;
            times[i].push(start.elapsed().as_secs_f64() * 1e3);
            built[i] = Some(b);
        }
    }
    Ok(built
        .into_iter()
        .zip(&times)
        .map(|(b, t)| BuiltContender {
            build_ms: median(t).expect("one build at least"),
            ..b.expect("built at least once")
        })
        .collect())
}

/// The (width, ISA) of each arbor contender of a builder: the binary tree once, each wide
/// width once per distinct ISA it runs on.
fn arbor_variants(plan: &Plan) -> Vec<(usize, Option<Isa>)> {
    let mut v: Vec<(usize, Option<Isa>)> = Vec::new();
    for &w in &plan.widths {
        if w == 2 {
            v.push((2, None));
            continue;
        }
        let mut seen: Vec<Isa> = Vec::new();
        for &isa in &plan.isas {
            let runs_on = isa.unwrap_or_else(Isa::best).for_width(w);
            if !seen.contains(&runs_on) {
                seen.push(runs_on);
                v.push((w, isa.map(|i| i.for_width(w))));
            }
        }
    }
    v
}

/// Build every contender at one thread count.
fn build_contenders(
    plan: &Plan,
    g: &SceneGeometry,
    threads: usize,
    brute_rays: usize,
) -> Result<Vec<BuiltContender>> {
    let pool = pool(threads)?;
    let build_runs = plan.runs.clamp(1, 3);
    let mut makers: Vec<Box<dyn Fn() -> Result<BuiltContender> + '_>> = Vec::new();
    for &(builder, optimize) in &plan.builders {
        let options = BuildOptions {
            optimize,
            ..BuildOptions::new(builder)
        };
        // Each variant traces single rays; the widest tree on the best ISA also traces each
        // packet size asked for (primary rays only, as Embree's packets do).
        let widest = plan.widths.iter().copied().filter(|&w| w > 2).max();
        let mut variants: Vec<(usize, Option<Isa>, usize)> = arbor_variants(plan)
            .into_iter()
            .map(|(w, i)| (w, i, 1))
            .collect();
        if let Some(w) = widest {
            variants.extend(plan.packets.iter().map(|&p| (w, None, p)));
        }
        for (width, isa, packet) in variants {
            let kind = match width {
                2 => AccelKind::Bvh2,
                4 => AccelKind::Bvh4,
                _ => AccelKind::Bvh8,
            };
            let (pool, options) = (&pool, options.clone());
            // The timed build includes the collapse and the leaf-order copy: they are part
            // of getting ready to trace.
            makers.push(Box::new(move || {
                let accel = pool.install(|| {
                    g.build_accel_on(
                        kind,
                        &options,
                        Layout::Ordered,
                        isa.unwrap_or_else(Isa::best),
                    )
                })?;
                Ok(BuiltContender {
                    bytes: Some(accel.bytes()),
                    sah_cost: accel.sah_cost(SahCosts::default()),
                    build_ms: 0.0,
                    contender: Contender {
                        id: ContenderId::Arbor {
                            builder,
                            optimize,
                            width,
                            isa,
                            packet,
                        },
                        engine: Engine::Arbor(accel, packet),
                        primary_only: packet > 1,
                        max_rays: None,
                    },
                })
            }));
        }
    }
    #[cfg(feature = "peers")]
    if plan.peers {
        for kind in crate::peers::all() {
            let pool = &pool;
            makers.push(Box::new(move || {
                let p = pool
                    .install(|| (kind.build)(&g.triangles, threads))
                    .map_err(|e| anyhow::anyhow!("{}: {e}", kind.id.name()))?;
                Ok(BuiltContender {
                    bytes: p.bytes(),
                    sah_cost: None,
                    build_ms: 0.0,
                    contender: Contender {
                        id: ContenderId::Peer(kind.id),
                        engine: Engine::Peer(p),
                        primary_only: kind.primary_only,
                        max_rays: kind.max_rays,
                    },
                })
            }));
        }
    }
    #[cfg(not(feature = "peers"))]
    if plan.peers {
        bail!("this arbor was built without peers: build with `cargo build --release --features peers` (after scripts/install-peers)");
    }
    let mut out = vec![BuiltContender {
        contender: Contender {
            id: ContenderId::Brute,
            engine: Engine::Brute,
            primary_only: false,
            max_rays: Some(brute_rays),
        },
        build_ms: 0.0,
        bytes: Some(0),
        sah_cost: None,
    }];
    out.extend(build_in_rounds(build_runs, makers)?);
    Ok(out)
}

/// What timing one workload gave: per contender, the run times (ms) and the warm-up's answers.
struct Timed {
    times: Vec<Vec<f64>>,
    answers: Vec<Vec<Answer>>,
}

/// One warm-up and `plan.runs` timed runs of every active contender, interleaved.
#[allow(clippy::too_many_arguments)]
fn time_workload(
    plan: &Plan,
    pool: &rayon::ThreadPool,
    scene: &Scene,
    workload: Workload,
    threads: usize,
    active: &[&Contender],
    rays: &[&[Ray]],
    rows: &mut Vec<Row>,
    bar: &ProgressBar,
) -> Timed {
    let g = &scene.geometry;
    let mut timed = Timed {
        times: vec![Vec::new(); active.len()],
        answers: vec![Vec::new(); active.len()],
    };
    for run in 0..=plan.runs {
        for (k, c) in active.iter().enumerate() {
            let r = rays[k];
            let start = Instant::now();
            let answers = pool.install(|| c.trace(g, r, workload));
            let secs = start.elapsed().as_secs_f64();
            bar.inc(1);
            if run == 0 {
                timed.answers[k] = answers;
                continue;
            }
            timed.times[k].push(secs * 1e3);
            rows.push(Row {
                scene: scene.name.clone(),
                triangles: g.triangles.len(),
                contender: c.id,
                workload: workload.to_string(),
                threads,
                run,
                rays: r.len(),
                trace_ms: secs * 1e3,
                mrays_per_s: r.len() as f64 / secs / 1e6,
            });
        }
    }
    timed
}

/// Fold one workload's times into `traced`: a rate per thread count, and on first sight the
/// test counts and the agreement with the first arbor builder.
#[allow(clippy::too_many_arguments)]
fn summarise(
    pool: &rayon::ThreadPool,
    g: &SceneGeometry,
    frame: &Frame,
    workload: Workload,
    threads: usize,
    all_rays: &[Ray],
    active: &[&Contender],
    timed: &Timed,
    traced: &mut Vec<Traced>,
) {
    let shadow = workload.is_shadow();
    let reference = active
        .iter()
        .position(|c| c.id.is_arbor())
        .map(|k| &timed.answers[k])
        .expect("at least one builder");
    for (k, c) in active.iter().enumerate() {
        let r = timed.answers[k].len();
        let mrays = |ms: f64| r as f64 / (ms / 1e3) / 1e6;
        let times = &timed.times[k];
        let slowest = times.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let fastest = times.iter().copied().fold(f64::INFINITY, f64::min);
        let rate = Rate {
            threads,
            median_mrays_per_s: mrays(median(times).expect("one run at least")),
            min_mrays_per_s: mrays(slowest),
            max_mrays_per_s: mrays(fastest),
        };
        if let Some(t) = traced
            .iter_mut()
            .find(|t| t.contender == c.id && t.workload == workload.name())
        {
            t.push_rate(rate);
            continue;
        }
        let expected: Vec<Answer> = match c.max_rays {
            Some(m) if m < all_rays.len() => strided(reference, m).0,
            _ => reference.clone(),
        };
        let (box_tests, prim_tests) = match &c.engine {
            Engine::Arbor(a, _) => {
                let s = pool.install(|| trace(a, g, all_rays, shadow, true)).stats;
                let n = all_rays.len().max(1) as f64;
                (Some(s.box_tests as f64 / n), Some(s.prim_tests as f64 / n))
            }
            // Brute force tests every primitive for a closest hit; for any hit it depends.
            Engine::Brute => (Some(0.0), (!shadow).then_some(g.len() as f64)),
            #[cfg(feature = "peers")]
            Engine::Peer(_) => (None, None),
        };
        let mut t = Traced {
            contender: c.id,
            workload: workload.to_string(),
            rays: r,
            rates: Vec::new(),
            mrays_per_s: Vec::new(),
            box_tests_per_ray: box_tests,
            prim_tests_per_ray: prim_tests,
            agreement: agreement(&timed.answers[k], &expected, frame.d).into(),
        };
        t.push_rate(rate);
        traced.push(t);
    }
}

/// Measure one scene at every thread count.
fn run_scene(
    plan: &Plan,
    spec: &str,
    rows: &mut Vec<Row>,
    bar: &ProgressBar,
) -> Result<SceneResult> {
    let peak_measured = memory::reset_peak();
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
        let contenders = build_contenders(plan, g, threads, brute_rays)?;
        for b in &contenders {
            let time = BuildTime {
                threads,
                median_ms: b.build_ms,
            };
            let id = b.contender.id;
            match built.iter_mut().find(|x| x.contender == id) {
                Some(x) => x.push_build(time),
                None => {
                    let mut x = Built {
                        contender: id,
                        family: id.family(),
                        build_times: Vec::new(),
                        build_ms: Vec::new(),
                        bytes: b.bytes,
                        bytes_per_triangle: b
                            .bytes
                            .map(|n| n as f64 / g.triangles.len().max(1) as f64),
                        sah_cost: b.sah_cost,
                    };
                    x.push_build(time);
                    built.push(x);
                }
            }
        }
        let pool = pool(threads)?;
        for (w, rays) in &workloads {
            // Packet tracers answer only the full primary image (its rays come in tiles).
            let full_primary = *w == Workload::Primary && plan.rays.is_none();
            let active: Vec<&Contender> = contenders
                .iter()
                .map(|b| &b.contender)
                .filter(|c| !c.primary_only || full_primary)
                .collect();
            // Brute force and slow peers trace a strided sample.
            let samples: Vec<Option<Vec<Ray>>> = active
                .iter()
                .map(|c| {
                    c.max_rays
                        .filter(|&m| m < rays.len())
                        .map(|m| strided(rays, m).0)
                })
                .collect();
            let rays_for: Vec<&[Ray]> = samples
                .iter()
                .map(|s| s.as_deref().unwrap_or(rays))
                .collect();
            bar.inc_length(((plan.runs + 1) * active.len()) as u64);
            let timed = time_workload(
                plan, &pool, &scene, *w, threads, &active, &rays_for, rows, bar,
            );
            summarise(
                &pool,
                g,
                &frame,
                *w,
                threads,
                rays,
                &active,
                &timed,
                &mut traced,
            );
        }
    }
    let peak_rss_bytes = if peak_measured { memory::peak() } else { None };
    Ok(SceneResult {
        scene: scene.name.clone(),
        triangles: g.triangles.len(),
        brute_rays,
        built,
        traced,
        peak_rss_bytes,
        peak_rss_bytes_per_triangle: peak_rss_bytes
            .map(|b| b as f64 / g.triangles.len().max(1) as f64),
    })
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
        peers: peer_versions(plan),
        scenes: Vec::new(),
        renders: Vec::new(),
        rows: Vec::new(),
    };
    #[cfg(feature = "peers")]
    if plan.peers {
        for why in crate::peers::unavailable() {
            eprintln!("warning: {why}");
        }
    }
    for spec in &plan.scenes {
        let scene = run_scene(plan, spec, &mut results.rows, &bar)?;
        results.scenes.push(scene);
        // Write as we go, so a long run that is stopped still leaves its results.
        report::write_all(&plan.out, &results)?;
    }
    if !plan.packets.is_empty() {
        results.renders = render_times(plan, &bar)?;
    }
    bar.finish_and_clear();
    report::write_all(&plan.out, &results)?;
    Ok(results)
}

/// Interiors, in the order the renderer's timing prefers one of them.
const INTERIORS: [&str; 3] = ["sibenik", "conference", "dabrovic-sponza"];

/// The renderer with single rays against each packet size, in turn, `plan.runs` times after
/// a warm-up: the built-in default scene and the first interior of the plan's scenes, at
/// 640 x 480 and 4 samples a pixel, on the plan's first thread count.
fn render_times(plan: &Plan, bar: &ProgressBar) -> Result<Vec<crate::results::RenderTime>> {
    let interior = INTERIORS
        .iter()
        .find_map(|name| plan.scenes.iter().find(|s| s.contains(name)));
    let threads = plan.threads.first().copied().unwrap_or(1);
    let pool = pool(threads)?;
    let sizes: Vec<usize> = std::iter::once(1)
        .chain(plan.packets.iter().copied())
        .collect();
    let mut out = Vec::new();
    for spec in std::iter::once(&"default".to_string()).chain(interior) {
        bar.set_message(format!("rendering {spec}"));
        let scene = Scene::load(spec).with_context(|| format!("cannot load {spec}"))?;
        let accel = pool.install(|| {
            scene.geometry.build_accel(
                AccelKind::Bvh,
                &scene.geometry.top_level_options(&BuildOptions::default()),
                Layout::default(),
            )
        })?;
        let options = |packet| arbor_render::RenderOptions {
            width: 640,
            height: 480,
            spp: 4,
            packet,
            ..arbor_render::RenderOptions::for_scene(&scene)
        };
        let mut times = vec![Vec::new(); sizes.len()];
        let mut first: Option<arbor_render::Image> = None;
        let mut identical = true;
        for run in 0..=plan.runs {
            for (k, &packet) in sizes.iter().enumerate() {
                let start = Instant::now();
                let image = pool.install(|| arbor_render::render(&scene, &accel, &options(packet)));
                let secs = start.elapsed().as_secs_f64();
                match &first {
                    None => first = Some(image),
                    Some(f) => identical &= same_bits(f, &image),
                }
                if run > 0 {
                    times[k].push(secs);
                }
            }
        }
        out.push(crate::results::RenderTime {
            scene: scene.name.clone(),
            width: 640,
            height: 480,
            spp: 4,
            threads,
            seconds: sizes
                .iter()
                .zip(&times)
                .map(|(&p, t)| (p, median(t).expect("one run at least")))
                .collect(),
            identical,
        });
    }
    Ok(out)
}

/// Whether two images hold the same bits.
fn same_bits(a: &arbor_render::Image, b: &arbor_render::Image) -> bool {
    a.pixels.len() == b.pixels.len()
        && a.pixels
            .iter()
            .zip(&b.pixels)
            .all(|(x, y)| x.to_array().map(f32::to_bits) == y.to_array().map(f32::to_bits))
}

#[cfg(feature = "peers")]
fn peer_versions(plan: &Plan) -> Vec<crate::results::PeerVersion> {
    if plan.peers {
        crate::peers::versions()
    } else {
        Vec::new()
    }
}

#[cfg(not(feature = "peers"))]
fn peer_versions(_: &Plan) -> Vec<crate::results::PeerVersion> {
    Vec::new()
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
