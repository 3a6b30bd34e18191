use std::path::PathBuf;

use anyhow::{bail, Result};
use arbor_bench::run::{run, scenes_in, Plan};
use arbor_bench::workloads::Workload;
use arbor_bvh::{BuilderKind, Isa};

#[derive(clap::Args)]
pub struct Args {
    /// Directory whose .obj files are the scenes.
    #[arg(long, default_value = "../shared/scenes")]
    pub scenes: PathBuf,
    /// More scenes, comma-separated: built-ins or files ("" for none).
    #[arg(long, default_value = "soup:1000000")]
    pub extra: String,
    /// Only scenes whose name contains one of these (comma-separated).
    #[arg(long)]
    pub only: Option<String>,
    /// Builders, comma-separated; `NAME+opt` adds `--optimize`.
    #[arg(long, default_value = "midpoint,sah,ploc")]
    pub builders: String,
    /// Tree widths for each builder, comma-separated: 2 (binary), 4, 8.
    #[arg(long, default_value = "2,4,8")]
    pub widths: String,
    /// ISAs of the wide trees' node tests, comma-separated: `best`, `scalar`, `sse`, `avx2`, `avx512`
    /// (each lowered to one that fits the width and the machine; a row per distinct one).
    #[arg(long, default_value = "best,scalar")]
    pub isas: String,
    /// Packet sizes, comma-separated (8, 16; "" for none): the widest tree on the best ISA
    /// also traces the primary workload in packets of each, beside Embree's packets.
    #[arg(long, default_value = "16")]
    pub packets: String,
    /// Workloads, comma-separated.
    #[arg(long, default_value = "primary,incoherent,shadow")]
    pub workloads: String,
    /// Thread counts, comma-separated.
    #[arg(long, default_value = "1,2")]
    pub threads: String,
    /// Timed runs per measurement, after one warm-up.
    #[arg(long, default_value_t = 5)]
    pub runs: usize,
    /// Output directory.
    #[arg(long, default_value = "bench-out")]
    pub out: PathBuf,
    /// Include the peer libraries (needs a build with `--features peers`).
    #[arg(long)]
    pub peers: bool,
    /// Rays of each workload brute force traces (every k-th); its rate is extrapolated.
    /// Default: about 2^25 triangle tests a run (4,096 rays at most, 64 at least).
    #[arg(long)]
    pub brute_rays: Option<usize>,
    /// Trace only N rays of each workload, for every contender (a quick look; not comparable
    /// to the full workloads).
    #[arg(long)]
    pub rays: Option<usize>,
}

fn list(s: &str) -> impl Iterator<Item = &str> {
    s.split(',').map(str::trim).filter(|x| !x.is_empty())
}

pub fn run_cmd(a: Args) -> Result<()> {
    let mut scenes = if a.scenes.as_os_str().is_empty() {
        Vec::new()
    } else {
        scenes_in(&a.scenes)?
    };
    scenes.extend(list(&a.extra).map(String::from));
    if let Some(only) = &a.only {
        let keys: Vec<&str> = list(only).collect();
        scenes.retain(|s| keys.iter().any(|k| s.contains(k)));
    }
    if scenes.is_empty() {
        bail!("no scenes to bench");
    }
    let builders = list(&a.builders)
        .map(|b| {
            let (name, opt) = match b.strip_suffix("+opt") {
                Some(n) => (n, true),
                None => (b, false),
            };
            Ok((
                name.parse::<BuilderKind>().map_err(anyhow::Error::msg)?,
                opt,
            ))
        })
        .collect::<Result<Vec<_>>>()?;
    let widths = list(&a.widths)
        .map(|w| match w {
            "2" | "4" | "8" => Ok(w.parse::<usize>().expect("a digit")),
            _ => bail!("--widths: `{w}` is not 2, 4 or 8"),
        })
        .collect::<Result<Vec<_>>>()?;
    let isas = list(&a.isas)
        .map(|i| match i {
            "best" => Ok(None),
            _ => {
                let isa: Isa = i.parse().map_err(anyhow::Error::msg)?;
                anyhow::ensure!(isa.available(), "--isas: this machine does not have {isa}");
                Ok(Some(isa))
            }
        })
        .collect::<Result<Vec<_>>>()?;
    if widths.is_empty() || isas.is_empty() {
        bail!("--widths and --isas must name at least one");
    }
    let packets = list(&a.packets)
        .map(|p| match p {
            "8" | "16" => Ok(p.parse::<usize>().expect("digits")),
            _ => bail!("--packets: `{p}` is not 8 or 16"),
        })
        .collect::<Result<Vec<_>>>()?;
    let workloads = list(&a.workloads)
        .map(|w| w.parse::<Workload>().map_err(anyhow::Error::msg))
        .collect::<Result<Vec<_>>>()?;
    let threads = list(&a.threads)
        .map(|t| match t.parse::<usize>() {
            Ok(n) if n > 0 => Ok(n),
            _ => bail!("--threads: `{t}` is not a positive count"),
        })
        .collect::<Result<Vec<_>>>()?;
    if a.runs == 0 || a.brute_rays == Some(0) || a.rays == Some(0) {
        bail!("--runs, --brute-rays and --rays must be at least 1");
    }
    if workloads.is_empty() || threads.is_empty() {
        bail!("--workloads and --threads must name at least one");
    }
    let plan = Plan {
        scenes,
        builders,
        widths,
        isas,
        workloads,
        threads,
        packets,
        runs: a.runs,
        peers: a.peers,
        brute_rays: a.brute_rays,
        rays: a.rays,
        out: a.out.clone(),
        command: std::env::args().collect::<Vec<_>>().join(" "),
    };
    let r = run(&plan)?;
    eprintln!(
        "bench: {} scenes, {} measurements -> {}",
        r.scenes.len(),
        r.rows.len(),
        a.out.join("report.md").display()
    );
    Ok(())
}
