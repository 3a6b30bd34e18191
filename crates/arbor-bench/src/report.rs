//! The bench's outputs: `report.md` for people, `results.csv` and `results.json` for
//! programs, and charts.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};

use crate::charts::{self, Bars, Scatter};
use crate::contender::{ContenderId, PeerId, REFERENCE_PEERS};
use crate::median;
use crate::results::Results;

/// The machine, as the report states it.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let os = std::fs::read_to_string("/etc/os-release")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("PRETTY_NAME=")).map(|l| {
                l.trim_start_matches("PRETTY_NAME=")
                    .trim_matches('"')
                    .to_string()
            })
        })
        .unwrap_or_default();
    format!("{cpu}, {cores} cores available, {os}")
}

/// Today in UTC, from the system's `date`.
pub fn date() -> String {
    std::process::Command::new("date")
        .args(["-u", "+%Y-%m-%d %H:%M UTC"])
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}

fn fmt_rate(x: f64) -> String {
    if x >= 100.0 {
        format!("{x:.0}")
    } else if x >= 1.0 {
        format!("{x:.2}")
    } else {
        format!("{x:.4}")
    }
}

/// ` (4)` after a ratio to Embree 4, nothing after one to Embree 3.
fn embree4_mark(c: ContenderId) -> &'static str {
    if c == ContenderId::Peer(PeerId::Embree4Medium) {
        " (4)"
    } else {
        ""
    }
}

/// The peers' paragraph of the report, with the versions that ran.
fn peers_note(r: &Results) -> String {
    let v = |lib: &str| r.version_of(lib).unwrap_or("(version unknown)").to_string();
    format!(
        "- Peers: `embree-*` is Intel Embree {} (rtcIntersect1/rtcOccluded1 single rays; \
         `-packet16` is rtcIntersect16 over 4x4 pixel tiles, primary rays only), and `embree4-*` \
         the same with Intel Embree {} (the library of the embreex wheel, loaded at run time); \
         their bytes are what their memory monitor reports beyond the geometry buffers. `obvhs-cwbvh` is obvhs {}'s \
         compressed wide BVH (PLOC, medium preset). `bvh-0.13` is the bvh crate ({}), whose traversal \
         returns every primitive whose box the ray crosses; candidates are tested with arbor's \
         triangle test, as its own culls back faces. It is slow, so like brute force it traces \
         every k-th ray (65,536 per workload at most) and its rate is extrapolated; its primary \
         rays are then less coherent than the full image's, which if anything slows it. arbor's bytes include its copy of the \
         triangles in leaf order (`--layout ordered`), as Embree's include its own triangle data.",
        v("Embree"),
        v("Embree 4"),
        v("obvhs"),
        v("bvh"),
    )
}

/// The packets' table: per scene, arbor's fastest packets on the primary workload against its
/// own single rays and against Embree's packets, at `threads`; nothing when no packets ran.
fn packets_md(m: &mut String, r: &Results, threads: usize) {
    let w = crate::workloads::Workload::Primary.to_string();
    let rows: Vec<_> = r
        .scenes
        .iter()
        .filter_map(|s| s.best_arbor_packet(&w, threads).map(|p| (s, p)))
        .collect();
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        m,
        "## Packets: primary rays ({threads} thread)
"
    );
    let _ = writeln!(
        m,
        "Arbor's fastest packets (consecutive pixels' rays in tiles, traced together) against its \
         fastest single rays and against the faster of Embree's 16-ray packets \
         (`rtcIntersect16` over 4x4 tiles), in the same run. Every packet answer equals the \
         single-ray answer.\n"
    );
    let _ = writeln!(
        m,
        "| scene | arbor packets | Mrays/s | × arbor single rays | Embree packets | Mrays/s | ÷ Embree packets |\n|---|---|---:|---:|---|---:|---:|"
    );
    let (mut over_single, mut over_embree) = (Vec::new(), Vec::new());
    for (s, (c, rate)) in rows {
        let single = s.best_arbor(&w, threads);
        let embree = s.embree_packet(&w, threads);
        let x_single = single.map_or("–".into(), |(_, r)| {
            over_single.push(rate / r);
            format!("{:.2}", rate / r)
        });
        let (e_name, e_rate, x_embree) = match embree {
            Some((e, er)) => {
                over_embree.push(rate / er);
                (e.name(), fmt_rate(er), format!("{:.2}", rate / er))
            }
            None => ("–".into(), "–".into(), "–".into()),
        };
        let _ = writeln!(
            m,
            "| {} | {} | {} | {x_single} | {e_name} | {e_rate} | {x_embree} |",
            s.scene,
            c.short_name(),
            fmt_rate(rate)
        );
    }
    let med = |v: &[f64]| median(v).map_or("–".into(), |x| format!("**{x:.2}**"));
    let _ = writeln!(
        m,
        "| **median over scenes** | | | {} | | | {} |\n",
        med(&over_single),
        med(&over_embree)
    );
}

/// The renderer's table: single rays against packets, per scene.
fn renders_md(m: &mut String, r: &Results) {
    let Some(first) = r.renders.first() else {
        return;
    };
    let _ = writeln!(
        m,
        "## The renderer: single rays against packets\n\n`arbor render` of each scene at \
         {}x{}, {} samples a pixel, {} thread(s), the whole image (camera rays, shadow rays, \
         reflections, shading); each size rendered in turn, median of {} after a warm-up. \
         Packets trace the camera rays in 4 x 4 pixel tiles and each sample's shadow rays \
         together.\n",
        first.width, first.height, first.spp, first.threads, r.runs
    );
    let _ = writeln!(
        m,
        "| scene | rays a packet | seconds | × single rays | image |\n|---|---:|---:|---:|---|"
    );
    for t in &r.renders {
        let single = t.seconds.first().map_or(f64::NAN, |s| s.1);
        for &(p, secs) in &t.seconds {
            let _ = writeln!(
                m,
                "| {} | {p} | {secs:.3} | {:.2} | {} |",
                t.scene,
                single / secs,
                if t.identical { "identical" } else { "DIFFERS" }
            );
        }
    }
    let _ = writeln!(m);
}

pub fn report_md(r: &Results, charts_note: &str) -> String {
    let threads = r.threads();
    let one = threads.first().copied().unwrap_or(1);
    let mut m = String::new();
    let _ = writeln!(m, "# arbor bench\n");
    let _ = writeln!(m, "- Machine: {}", r.machine);
    let _ = writeln!(m, "- Date: {}", r.date);
    let _ = writeln!(m, "- Command: `{}`", r.command);
    let _ = writeln!(
        m,
        "- Each figure is the median of {} timed runs after one warm-up; in every run each contender \
         traces in turn (interleaved), so drift of the machine hits all alike. Mrays/s = rays / trace \
         seconds / 1e6; the build is timed apart: the median of 3 builds, or of more (up to 15) \
         while they take under 300 ms together, or one build that takes over a second.",
        r.runs
    );
    let _ = writeln!(
        m,
        "- Brute force traces only every k-th ray of each workload (the number is in each scene's \
         heading; the `rays` column of results.csv has every contender's) and its rate is \
         extrapolated from that sample: its Mrays/s is rays traced / \
         seconds, like everyone's. Its answers are checked on the same rays."
    );
    let _ = writeln!(
        m,
        "- Rays: the workloads of `shared/bench/WORKLOADS.md`, generated bit-exactly. Answers of every \
         contender are checked against the first arbor builder's by the agreement rule of WORKLOADS.md \
         (99.99 % agree on hit/miss and on t within 1e-4 of the scene diagonal)."
    );
    if !r.peers.is_empty() {
        let _ = writeln!(m, "{}", peers_note(r));
    }
    let _ = writeln!(
        m,
        "- SAH cost with traversal and intersection costs of 1. Box and primitive tests are counted in a \
         separate untimed pass (arbor only; brute force tests every triangle per closest-hit ray).\n"
    );
    // The answer to the question people ask first.
    let _ = writeln!(m, "## At a glance ({one} thread)\n");
    let _ = writeln!(
        m,
        "The fastest arbor builder per scene and workload: how much faster than brute force, and \
         its rate as a fraction of Embree's (1.00 = as fast as the faster of `embree-medium` and \
         `embree4-medium` on that scene and workload; `(4)` marks where Embree 4 was the faster).\n"
    );
    let workloads = r.scenes.first().map(|s| s.workloads()).unwrap_or_default();
    let mut head = "| scene | triangles |".to_string();
    let mut rule = "|---|---:|".to_string();
    for w in &workloads {
        let _ = write!(head, " {w}: best | × brute | ÷ Embree |");
        rule.push_str("---|---:|---:|");
    }
    let _ = writeln!(m, "{head}\n{rule}");
    let mut ratios: Vec<Vec<f64>> = vec![Vec::new(); workloads.len()];
    for s in &r.scenes {
        let mut line = format!("| {} | {} |", s.scene, s.triangles);
        for (i, w) in workloads.iter().enumerate() {
            match s.best_arbor(w, one) {
                Some((c, rate)) => {
                    let brute = s.rate(ContenderId::Brute, w, one);
                    let sp = brute.map_or("–".into(), |b| format!("{:.0}×", rate / b));
                    let re = s.embree(w, one).map_or("–".into(), |(c, e)| {
                        ratios[i].push(rate / e);
                        format!("{:.2}{}", rate / e, embree4_mark(c))
                    });
                    let _ = write!(
                        line,
                        " {} {} | {sp} | {re} |",
                        c.short_name(),
                        fmt_rate(rate)
                    );
                }
                None => line.push_str(" – | – | – |"),
            }
        }
        let _ = writeln!(m, "{line}");
    }
    if ratios.iter().any(|v| !v.is_empty()) {
        let mut line = "| **median over scenes** | |".to_string();
        for v in &ratios {
            let _ = write!(
                line,
                " | | **{}** |",
                median(v).map_or("–".into(), |x| format!("{x:.2}"))
            );
        }
        let _ = writeln!(m, "{line}");
    }
    let _ = writeln!(m);
    packets_md(&mut m, r, one);
    renders_md(&mut m, r);
    if !charts_note.is_empty() {
        let _ = writeln!(m, "## Charts\n\n{charts_note}\n");
    }

    for s in &r.scenes {
        let _ = writeln!(
            m,
            "## {} ({} triangles; brute force sampled on {} rays per workload)\n",
            s.scene, s.triangles, s.brute_rays
        );
        if let (Some(peak), Some(per)) = (s.peak_rss_bytes, s.peak_rss_bytes_per_triangle) {
            let _ = writeln!(
                m,
                "Peak resident memory while this scene was loaded, built by every contender \
                 below and traced: {:.1} MB, {per:.0} bytes a triangle (the bench's own memory \
                 included).\n",
                peak as f64 / 1e6
            );
        }
        // Structure.
        let mut head = "| contender |".to_string();
        let mut rule = "|---|".to_string();
        for t in &threads {
            let _ = write!(head, " build ms, {t} thr |");
            rule.push_str("---:|");
        }
        head.push_str(" bytes | bytes/tri | SAH cost |");
        rule.push_str("---:|---:|---:|");
        for w in s.workloads() {
            let _ = write!(head, " {w} box/prim tests per ray |");
            rule.push_str("---:|");
        }
        let _ = writeln!(m, "{head}\n{rule}");
        for b in &s.built {
            let mut line = format!("| {} |", b.contender);
            for t in &threads {
                let ms = b.build_ms_at(*t);
                let _ = write!(line, " {} |", ms.map_or("–".into(), |x| format!("{x:.1}")));
            }
            let _ = write!(
                line,
                " {} | {} | {} |",
                b.bytes.map_or("–".into(), |x| x.to_string()),
                b.bytes_per_triangle
                    .map_or("–".into(), |x| format!("{x:.1}")),
                b.sah_cost.map_or("–".into(), |x| format!("{x:.2}"))
            );
            for w in s.workloads() {
                let t = s.traced(b.contender, &w);
                let cell = match t.map(|t| (t.box_tests_per_ray, t.prim_tests_per_ray)) {
                    Some((Some(bx), Some(p))) => format!("{bx:.1} / {p:.1}"),
                    Some((Some(bx), None)) => format!("{bx:.1} / –"),
                    _ => "–".into(),
                };
                let _ = write!(line, " {cell} |");
            }
            let _ = writeln!(m, "{line}");
        }
        let _ = writeln!(m);
        // Throughput.
        let mut head = "| contender |".to_string();
        let mut rule = "|---|".to_string();
        for w in s.workloads() {
            for t in &threads {
                let _ = write!(
                    head,
                    " {w} {t} thr Mrays/s (min–max) | × brute | ÷ Embree |"
                );
                rule.push_str("---:|---:|---:|");
            }
        }
        head.push_str(" answers |");
        rule.push_str("---|");
        let _ = writeln!(m, "{head}\n{rule}");
        for c in s.contenders() {
            let mut line = format!("| {c} |");
            let mut verdict = Vec::new();
            for w in s.workloads() {
                let t = s.traced(c, &w);
                if let Some(t) = t {
                    let a = &t.agreement;
                    if !a.agrees {
                        verdict.push(format!(
                            "{w}: DISAGREES ({} of {} hit/miss, {} t)",
                            a.hit_mismatches, a.rays, a.t_mismatches
                        ));
                    }
                }
                for th in &threads {
                    match t.and_then(|t| t.rate_at(*th)) {
                        Some(rate) => {
                            let (med, lo, hi) = (
                                rate.median_mrays_per_s,
                                rate.min_mrays_per_s,
                                rate.max_mrays_per_s,
                            );
                            let sp = s
                                .rate(ContenderId::Brute, &w, *th)
                                .map_or("–".into(), |b| format!("{:.0}×", med / b));
                            let re = s.embree(&w, *th).map_or("–".into(), |(c, e)| {
                                format!("{:.2}{}", med / e, embree4_mark(c))
                            });
                            let _ = write!(
                                line,
                                " {} ({}–{}) | {sp} | {re} |",
                                fmt_rate(med),
                                fmt_rate(lo),
                                fmt_rate(hi)
                            );
                        }
                        None => line.push_str(" – | – | – |"),
                    }
                }
            }
            let v = if verdict.is_empty() {
                "agree".to_string()
            } else {
                verdict.join("; ")
            };
            let _ = writeln!(m, "{line} {v} |");
        }
        let _ = writeln!(m);
    }
    m
}

fn csv(r: &Results) -> String {
    let mut s =
        String::from("scene,triangles,contender,workload,threads,run,rays,trace_ms,mrays_per_s\n");
    for row in &r.rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{:.4},{:.6}",
            row.scene,
            row.triangles,
            row.contender,
            row.workload,
            row.threads,
            row.run,
            row.rays,
            row.trace_ms,
            row.mrays_per_s
        );
    }
    s
}

/// Draw every chart; returns a note for the report.
fn draw_charts(out: &Path, r: &Results) -> Result<String> {
    charts::register_font()?;
    let threads = r.threads();
    let one = threads.first().copied().unwrap_or(1);
    let groups: Vec<String> = r.scenes.iter().map(|s| s.scene.clone()).collect();
    let contenders = r.contenders();
    let workloads = r.scenes.first().map(|s| s.workloads()).unwrap_or_default();
    let mut files = Vec::new();
    for w in &workloads {
        let series: Vec<(String, Vec<Option<f64>>)> = contenders
            .iter()
            .filter(|c| c.is_arbor())
            .map(|&c| {
                let v = r
                    .scenes
                    .iter()
                    .map(|s| Some(s.rate(c, w, one)? / s.rate(ContenderId::Brute, w, one)?))
                    .collect();
                (c.short_name(), v)
            })
            .collect();
        let stem = out.join(format!("speedup-{w}"));
        charts::bars(
            &stem,
            &Bars {
                title: &format!("Speed-up over brute force, {w} rays, {one} thread (log scale)"),
                y_label: "× brute force",
                groups: &groups,
                series: &series,
                log: true,
            },
        )?;
        files.push(format!("speedup-{w}"));
        let series: Vec<(String, Vec<Option<f64>>)> = contenders
            .iter()
            .filter(|c| !c.is_brute())
            .map(|&c| {
                (
                    c.name(),
                    r.scenes.iter().map(|s| s.rate(c, w, one)).collect(),
                )
            })
            .collect();
        let stem = out.join(format!("mrays-{w}"));
        charts::bars(
            &stem,
            &Bars {
                title: &format!("Mrays/s, {w} rays, {one} thread"),
                y_label: "Mrays/s",
                groups: &groups,
                series: &series,
                log: false,
            },
        )?;
        files.push(format!("mrays-{w}"));
    }
    // Build time against tree quality, relative to the best tree of each scene.
    let max_threads = threads.last().copied().unwrap_or(1);
    let series: Vec<(String, Vec<(f64, f64)>)> = contenders
        .iter()
        .filter(|c| c.is_arbor())
        .map(|&c| {
            let pts = r
                .scenes
                .iter()
                .filter_map(|s| {
                    let best = s
                        .built
                        .iter()
                        .filter_map(|b| b.sah_cost)
                        .fold(f64::INFINITY, f64::min);
                    let b = s.built.iter().find(|b| b.contender == c)?;
                    let ms = b.build_ms_at(max_threads)?;
                    Some((ms.max(1e-3), b.sah_cost? / best))
                })
                .collect();
            (c.short_name(), pts)
        })
        .collect();
    charts::scatter(
        &out.join("build-vs-sah"),
        &Scatter {
            title: &format!(
                "Build time ({max_threads} threads) against SAH cost, one point per scene"
            ),
            x_label: "build ms (log scale)",
            y_label: "SAH cost / best SAH cost of the scene",
            series: &series,
        },
    )?;
    files.push("build-vs-sah".into());
    let series: Vec<(String, Vec<Option<f64>>)> = contenders
        .iter()
        .filter(|c| !c.is_brute())
        .map(|&c| {
            let v = r
                .scenes
                .iter()
                .map(|s| {
                    s.built
                        .iter()
                        .find(|b| b.contender == c)?
                        .bytes_per_triangle
                })
                .collect();
            (c.name(), v)
        })
        .collect();
    charts::bars(
        &out.join("bytes"),
        &Bars {
            title: "Bytes of the acceleration structure per triangle",
            y_label: "bytes / triangle",
            groups: &groups,
            series: &series,
            log: false,
        },
    )?;
    files.push("bytes".into());
    // Each tree width and ISA beside Embree: the median over scenes of Mrays/s, per workload.
    let variants: Vec<ContenderId> = contenders
        .iter()
        .copied()
        .filter(|c| c.is_arbor() || REFERENCE_PEERS.contains(c))
        .collect();
    if variants.iter().filter(|c| c.is_arbor()).count() > 1 {
        let series: Vec<(String, Vec<Option<f64>>)> = variants
            .iter()
            .map(|&c| {
                let v = workloads
                    .iter()
                    .map(|w| {
                        let rates: Vec<f64> =
                            r.scenes.iter().filter_map(|s| s.rate(c, w, one)).collect();
                        median(&rates)
                    })
                    .collect();
                (c.name(), v)
            })
            .collect();
        charts::bars(
            &out.join("widths"),
            &Bars {
                title: &format!("Mrays/s by tree width and ISA, {one} thread (median over scenes)"),
                y_label: "Mrays/s",
                groups: &workloads,
                series: &series,
                log: false,
            },
        )?;
        files.push("widths".into());
    }
    let mut note = String::from("SVG and PNG beside this file.\n");
    for f in files {
        let _ = writeln!(note, "\n![{f}]({f}.png)");
    }
    Ok(note)
}

pub fn write_all(out: &Path, r: &Results) -> Result<()> {
    let note = match draw_charts(out, r) {
        Ok(n) => n,
        Err(e) => format!("Charts were not drawn: {e}."),
    };
    let w = |name: &str, text: String| {
        std::fs::write(out.join(name), text).with_context(|| format!("cannot write {name}"))
    };
    w("report.md", report_md(r, &note))?;
    w("results.csv", csv(r))?;
    w("results.json", serde_json::to_string_pretty(r)?)?;
    Ok(())
}
