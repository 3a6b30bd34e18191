//! What a benchmark run measured, as `results.json` holds it. Every figure is labelled; the
//! unlabelled tuples of earlier versions (`build_ms`, `mrays_per_s`) are still written beside
//! the labelled fields, so readers of the old file keep working.

use serde::Serialize;

use crate::contender::ContenderId;
use crate::trace::Agreement;

/// The median time to build a contender at a thread count.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct BuildTime {
    pub threads: usize,
    pub median_ms: f64,
}

/// Rays per second of a contender at a thread count: the median, slowest and fastest run.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Rate {
    pub threads: usize,
    pub median_mrays_per_s: f64,
    pub min_mrays_per_s: f64,
    pub max_mrays_per_s: f64,
}

/// How the structure of one contender came out on one scene.
#[derive(Clone, Debug, Serialize)]
pub struct Built {
    pub contender: ContenderId,
    /// `brute`, `arbor` or `peer`.
    pub family: &'static str,
    pub build_times: Vec<BuildTime>,
    /// `(threads, median build ms)`, as before `build_times`.
    pub build_ms: Vec<(usize, f64)>,
    pub bytes: Option<usize>,
    pub bytes_per_triangle: Option<f64>,
    pub sah_cost: Option<f64>,
}

impl Built {
    pub fn push_build(&mut self, t: BuildTime) {
        self.build_times.push(t);
        self.build_ms.push((t.threads, t.median_ms));
    }

    /// The median build time at a thread count.
    pub fn build_ms_at(&self, threads: usize) -> Option<f64> {
        self.build_times
            .iter()
            .find(|b| b.threads == threads)
            .map(|b| b.median_ms)
    }
}

/// One timed run: a row of `results.csv`.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub scene: String,
    pub triangles: usize,
    pub contender: ContenderId,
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
    pub contender: ContenderId,
    pub workload: String,
    pub rays: usize,
    pub rates: Vec<Rate>,
    /// `(threads, median, min, max)` Mrays/s, as before `rates`.
    pub mrays_per_s: Vec<(usize, f64, f64, f64)>,
    pub box_tests_per_ray: Option<f64>,
    pub prim_tests_per_ray: Option<f64>,
    /// Against the first arbor builder's answers on the same rays.
    pub agreement: AgreementReport,
}

impl Traced {
    pub fn push_rate(&mut self, r: Rate) {
        self.rates.push(r);
        self.mrays_per_s.push((
            r.threads,
            r.median_mrays_per_s,
            r.min_mrays_per_s,
            r.max_mrays_per_s,
        ));
    }

    pub fn rate_at(&self, threads: usize) -> Option<&Rate> {
        self.rates.iter().find(|r| r.threads == threads)
    }
}

/// The agreement rule of WORKLOADS.md applied to one contender's answers.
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
    /// The process's peak resident memory while this scene was loaded, built by every
    /// contender and traced (the bench's own memory included), where the system can say
    /// (Linux: `VmHWM`, reset before each scene).
    pub peak_rss_bytes: Option<u64>,
    pub peak_rss_bytes_per_triangle: Option<f64>,
}

impl SceneResult {
    pub fn traced(&self, c: ContenderId, workload: &str) -> Option<&Traced> {
        self.traced
            .iter()
            .find(|t| t.contender == c && t.workload == workload)
    }

    /// Median Mrays/s of a contender at a thread count.
    pub fn rate(&self, c: ContenderId, workload: &str, threads: usize) -> Option<f64> {
        Some(
            self.traced(c, workload)?
                .rate_at(threads)?
                .median_mrays_per_s,
        )
    }

    /// The workloads traced, in the order first traced.
    pub fn workloads(&self) -> Vec<String> {
        let mut w: Vec<String> = Vec::new();
        for t in &self.traced {
            if !w.contains(&t.workload) {
                w.push(t.workload.clone());
            }
        }
        w
    }

    pub fn contenders(&self) -> Vec<ContenderId> {
        self.built.iter().map(|b| b.contender).collect()
    }

    /// The faster of the reference Embrees ([`crate::contender::REFERENCE_PEERS`]) on a
    /// workload at a thread count, and its rate.
    pub fn embree(&self, workload: &str, threads: usize) -> Option<(ContenderId, f64)> {
        crate::contender::REFERENCE_PEERS
            .into_iter()
            .filter_map(|c| self.rate(c, workload, threads).map(|r| (c, r)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// The arbor contender tracing single rays with the highest median rate on a workload at
    /// a thread count.
    pub fn best_arbor(&self, workload: &str, threads: usize) -> Option<(ContenderId, f64)> {
        self.best_of(workload, threads, |c| c.is_arbor() && !c.is_arbor_packet())
    }

    /// The arbor contender tracing packets with the highest median rate.
    pub fn best_arbor_packet(&self, workload: &str, threads: usize) -> Option<(ContenderId, f64)> {
        self.best_of(workload, threads, ContenderId::is_arbor_packet)
    }

    /// The faster of Embree's packet contenders.
    pub fn embree_packet(&self, workload: &str, threads: usize) -> Option<(ContenderId, f64)> {
        self.best_of(workload, threads, ContenderId::is_peer_packet)
    }

    fn best_of(
        &self,
        workload: &str,
        threads: usize,
        keep: impl Fn(&ContenderId) -> bool,
    ) -> Option<(ContenderId, f64)> {
        self.contenders()
            .into_iter()
            .filter(|c| keep(c))
            .filter_map(|c| self.rate(c, workload, threads).map(|r| (c, r)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }
}

/// A peer library and the version that ran, as the library itself (or Cargo.lock) says.
#[derive(Clone, Debug, Serialize)]
pub struct PeerVersion {
    pub library: &'static str,
    pub version: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct Results {
    pub machine: String,
    pub date: String,
    pub command: String,
    pub runs: usize,
    /// The peer libraries that ran, with their versions (empty without `--peers`).
    pub peers: Vec<PeerVersion>,
    pub scenes: Vec<SceneResult>,
    /// The renderer's time with single rays and with each packet size, per scene (empty
    /// unless packets ran).
    pub renders: Vec<RenderTime>,
    #[serde(skip)]
    pub rows: Vec<Row>,
}

/// The renderer's time on one scene: single rays, then packets of each size, timed in turn.
#[derive(Clone, Debug, Serialize)]
pub struct RenderTime {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub threads: usize,
    /// `(rays a packet, median seconds)`; the first is 1 (single rays).
    pub seconds: Vec<(usize, f64)>,
    /// Whether every image was bit-identical to the single rays' one.
    pub identical: bool,
}

impl Results {
    /// Every thread count measured, ascending.
    pub fn threads(&self) -> Vec<usize> {
        let mut t: Vec<usize> = self
            .scenes
            .iter()
            .flat_map(|s| {
                s.traced
                    .iter()
                    .flat_map(|t| t.rates.iter().map(|r| r.threads))
            })
            .collect();
        t.sort_unstable();
        t.dedup();
        t
    }

    /// Every contender of any scene, in order of first appearance.
    pub fn contenders(&self) -> Vec<ContenderId> {
        let mut v: Vec<ContenderId> = Vec::new();
        for c in self.scenes.iter().flat_map(|s| s.contenders()) {
            if !v.contains(&c) {
                v.push(c);
            }
        }
        v
    }

    /// The version of a peer library that ran, if it did.
    pub fn version_of(&self, library: &str) -> Option<&str> {
        self.peers
            .iter()
            .find(|p| p.library == library)
            .map(|p| p.version.as_str())
    }
}
