//! The command line as users meet it: its JSON contract, the answer dump, and clear errors
//! (never a panic) for bad input.

use std::path::{Path, PathBuf};
use std::process::Command;

fn arbor(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_arbor"))
        .args(args)
        .output()
        .expect("run arbor")
}

/// A path in a temporary directory of its own, which is removed when this is dropped: the
/// tests leave nothing behind.
struct Temp {
    path: PathBuf,
    _dir: tempfile::TempDir,
}

impl std::ops::Deref for Temp {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<Path> for Temp {
    fn as_ref(&self) -> &Path {
        &self.path
    }
}

fn temp(name: &str) -> Temp {
    let dir = tempfile::Builder::new()
        .prefix("arbor-cli-")
        .tempdir()
        .unwrap();
    Temp {
        path: dir.path().join(name),
        _dir: dir,
    }
}

#[test]
fn trace_json_has_every_contract_field_and_dumps_answers() {
    let answers = temp("soup.answers");
    let out = arbor(&[
        "trace",
        "soup:2000",
        "--workload",
        "incoherent",
        "--rays",
        "4096",
        "--json",
        "--answers",
        answers.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "scene",
        "triangles",
        "accel",
        "builder",
        "workload",
        "rays",
        "threads",
        "build_ms",
        "trace_ms",
        "mrays_per_s",
        "hits",
        "t_sum",
        "ray_hash",
        "nodes",
        "bytes",
        "sah_cost",
        "box_tests_per_ray",
        "prim_tests_per_ray",
        "width",
        "isa",
        "layout",
    ] {
        assert!(v.get(key).is_some(), "missing `{key}` in {v}");
    }
    assert_eq!(v["rays"], 4096);
    assert_eq!(v["ray_stride"], 256);
    let hash = v["ray_hash"].as_str().unwrap();
    assert!(
        hash.len() == 16
            && hash
                .chars()
                .all(|c| c.is_ascii_hexdigit() && !c.is_ascii_uppercase())
    );
    let dump = arbor_bench::trace::read_answers(&answers).unwrap();
    assert_eq!(dump.len(), 4096);
    let (hits, t_sum) = arbor_bench::trace::checksum(&dump);
    assert_eq!(v["hits"], hits);
    assert!((v["t_sum"].as_f64().unwrap() - t_sum).abs() < 1e-9 * t_sum.max(1.0));

    // Brute force on the same strided sample gives the same answers.
    let brute_answers = temp("soup-brute.answers");
    let out = arbor(&[
        "trace",
        "soup:2000",
        "--workload",
        "incoherent",
        "--accel",
        "brute",
        "--rays",
        "4096",
        "--answers",
        brute_answers.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    assert_eq!(
        arbor_bench::trace::read_answers(&brute_answers).unwrap(),
        dump
    );
}

#[test]
fn info_reports_tree_shape() {
    for accel in ["bvh2", "bvh4", "bvh8"] {
        let out = arbor(&[
            "info",
            "default",
            "--json",
            "--builder",
            "midpoint",
            "--accel",
            accel,
        ]);
        assert!(out.status.success());
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert!(v["nodes"].as_u64().unwrap() > 1, "{accel}: {v}");
        assert!(v["sah_cost"].as_f64().unwrap() > 0.0, "{accel}: {v}");
        assert!(v["max_leaf"].as_u64().unwrap() <= 3, "{accel}: {v}");
        assert_eq!(
            v["width"].as_u64().unwrap(),
            accel[3..].parse::<u64>().unwrap()
        );
    }
}

#[test]
fn render_writes_a_png() {
    let png = temp("tiny.png");
    let out = arbor(&[
        "render",
        "--width",
        "32",
        "--height",
        "24",
        "--spp",
        "1",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(image_size(&png), (32, 24));
}

#[test]
fn render_writes_the_format_its_extension_names() {
    for (name, magic) in [
        ("seed.bmp", &b"BM"[..]),
        ("seed.jpg", &[0xFF, 0xD8][..]),
        ("seed.hdr", &b"#?RADIANCE"[..]),
    ] {
        let path = temp(name);
        let out = arbor(&[
            "render",
            "seed",
            "--width",
            "24",
            "--height",
            "12",
            "-o",
            path.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let bytes = std::fs::read(&path).unwrap();
        assert!(bytes.starts_with(magic), "{name} is not that format");
    }
}

fn image_size(p: &std::path::Path) -> (u32, u32) {
    // PNG header: width and height are big-endian u32 at bytes 16 and 20.
    let b = std::fs::read(p).unwrap();
    assert_eq!(&b[1..4], b"PNG");
    (
        u32::from_be_bytes(b[16..20].try_into().unwrap()),
        u32::from_be_bytes(b[20..24].try_into().unwrap()),
    )
}

#[test]
fn bad_input_is_a_clear_error_not_a_panic() {
    let bad = temp("bad.obj");
    std::fs::write(&bad, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n").unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["trace", "/no/such/file.obj", "--workload", "primary"],
            "/no/such/file.obj",
        ),
        (
            vec!["trace", bad.to_str().unwrap(), "--workload", "primary"],
            "bad.obj:4:",
        ),
        (vec!["info", "nosuchscene"], "unknown scene"),
        (vec!["render", "soup:0"], "no geometry"),
        (
            vec!["trace", "soup:10", "--workload", "sideways"],
            "sideways",
        ),
        (
            vec![
                "trace",
                "soup:10",
                "--workload",
                "primary",
                "--builder",
                "magic",
            ],
            "magic",
        ),
        (vec!["render", "soup:10", "--threads", "0"], "threads"),
        (
            vec!["trace", "soup:10", "--workload", "primary", "--rays", "0"],
            "rays",
        ),
        (vec!["render", "soup:10", "--camera", "1,2"], "X,Y,Z"),
        (vec!["info", "soup:99999999999"], "ARBOR_MAX_PRIMITIVES"),
        (
            vec![
                "render", "soup:10", "--width", "200000", "--height", "200000",
            ],
            "ARBOR_MAX_PIXELS",
        ),
        (vec!["render", "soup:10", "-o", "x.tiff"], ".png, .jpg"),
        (vec!["render", "soup:10", "--encoding", "gamma"], "srgb"),
        (vec!["render", "soup:10", "--look-at", "1,nan,2"], "finite"),
        (vec!["render", "soup:10", "--fov", "200"], "fov"),
        (
            vec![
                "render",
                "soup:10",
                "--camera",
                "0,0,0",
                "--look-at",
                "0,0,0",
            ],
            "coincide",
        ),
        (
            vec!["trace", "soup:10", "--workload", "primary", "--layout", "x"],
            "layout",
        ),
    ];
    for (args, needle) in cases {
        let out = arbor(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
        assert!(
            err.contains(needle),
            "{args:?}: `{err}` does not mention `{needle}`"
        );
    }
}

#[test]
fn render_places_the_camera_where_it_is_told() {
    // From inside the default room, looking at the back wall, the picture differs from the
    // scene's own view; a negative coordinate parses as a number, not a flag.
    let (own, placed) = (temp("own.png"), temp("placed.png"));
    let base = [
        "render", "default", "--width", "32", "--height", "24", "--spp", "1",
    ];
    let run = |extra: &[&str], out: &Path| {
        let mut args: Vec<&str> = base.to_vec();
        args.extend_from_slice(extra);
        args.extend_from_slice(&["-o", out.to_str().unwrap()]);
        let o = arbor(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read(out).unwrap()
    };
    let a = run(&[], &own);
    let b = run(
        &[
            "--camera",
            "-0.5,1.2,1.5",
            "--look-at",
            "0,1,-2",
            "--fov",
            "70",
        ],
        &placed,
    );
    assert_ne!(a, b);
}

#[test]
fn arbor_isa_forces_a_path_or_says_why_not() {
    let run = |isa: &str| {
        Command::new(env!("CARGO_BIN_EXE_arbor"))
            .args([
                "trace",
                "soup:500",
                "--workload",
                "incoherent",
                "--rays",
                "2048",
            ])
            .args(["--accel", "bvh8", "--json"])
            .env("ARBOR_ISA", isa)
            .output()
            .expect("run arbor")
    };
    let bad = run("mmx");
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown ISA"));
    let scalar = run("scalar");
    assert!(scalar.status.success());
    let v: serde_json::Value = serde_json::from_slice(&scalar.stdout).unwrap();
    assert_eq!(v["isa"], "scalar");
    assert_eq!(v["width"], 8);
}

#[test]
fn a_missing_file_is_named_once_and_a_binary_file_is_called_one() {
    let out = arbor(&["info", "nothere.obj"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert_eq!(err.matches("No such file").count(), 1, "{err}");
    let bin = temp("random.obj");
    let bytes: Vec<u8> = (0..300u32)
        .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8 | 0x80)
        .collect();
    std::fs::write(&bin, bytes).unwrap();
    let out = arbor(&["info", bin.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("binary file"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

fn ok(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn an_animation_writes_its_frames_and_a_gif() {
    let dir = temp("frames");
    let out = arbor(&[
        "render",
        "instances:4",
        "--frames",
        "3",
        "--fps",
        "6",
        "--width",
        "32",
        "--height",
        "24",
        "--spp",
        "1",
        "-o",
        dir.to_str().unwrap(),
    ]);
    ok(&out);
    for f in ["frame_0000.png", "frame_0001.png", "frame_0002.png"] {
        assert_eq!(image_size(&dir.join(f)), (32, 24), "{f}");
    }
    let gif = std::fs::read(dir.join("animation.gif")).unwrap();
    assert_eq!(&gif[..6], b"GIF89a");
    // The instances move: the first and last frames differ.
    assert_ne!(
        std::fs::read(dir.join("frame_0000.png")).unwrap(),
        std::fs::read(dir.join("frame_0002.png")).unwrap()
    );
    // Kept by refit or by the policy, the trees give exactly the frames a rebuild gives.
    let frames = |scene: &str, update: &str, extra: &[&str]| {
        let d = temp(&format!("update-{}-{update}", scene.replace(':', "-")));
        let mut args = vec![
            "render",
            scene,
            "--frames",
            "4",
            "--fps",
            "2",
            "--width",
            "24",
            "--height",
            "18",
            "--spp",
            "1",
            "--update",
            update,
            "-o",
            d.to_str().unwrap(),
        ];
        args.extend(extra);
        let out = arbor(&args);
        ok(&out);
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        let pngs: Vec<Vec<u8>> = (0..4)
            .map(|k| std::fs::read(d.join(format!("frame_{k:04}.png"))).unwrap())
            .collect();
        (pngs, stderr)
    };
    for (scene, extra) in [("default", vec!["--wave", "0.1"]), ("instances:6", vec![])] {
        let (rebuilt, _) = frames(scene, "rebuild", &extra);
        for update in ["refit", "auto"] {
            let (kept, said) = frames(scene, update, &extra);
            assert!(kept == rebuilt, "{scene} --update {update}: other frames");
            assert!(said.contains("kept up to date"), "{said}");
        }
    }
    // A deforming mesh from any scene, and bad counts said plainly.
    ok(&arbor(&[
        "render",
        "default",
        "--wave",
        "0.05",
        "--frames",
        "2",
        "--width",
        "16",
        "--height",
        "12",
        "--spp",
        "1",
        "-o",
        temp("wave").to_str().unwrap(),
    ]));
    for (args, what) in [
        (vec!["--frames", "0"], "--frames must be at least 1"),
        (
            vec!["--frames", "2", "--fps", "0"],
            "--fps must be a positive number",
        ),
        (
            vec!["--frames", "2", "--wave", "nan"],
            "--wave must be a non-negative number",
        ),
    ] {
        let mut a = vec!["render", "instances:2", "-o"];
        let d = temp("bad-frames");
        a.push(d.to_str().unwrap());
        a.extend(args);
        let out = arbor(&a);
        assert!(!out.status.success());
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(e.contains(what) && !e.contains("panicked"), "{e}");
    }
}

#[test]
fn instanced_scenes_report_their_trees_and_trace_like_their_flat_selves() {
    let out = arbor(&["info", "instances:50", "--json"]);
    ok(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["instances"], 50);
    assert_eq!(v["instanced_meshes"], 1);
    let one = v["bottom_bytes"].as_u64().unwrap();
    let all = v["all_bytes"].as_u64().unwrap();
    assert!(
        all > one && all <= 2 * one + 200 * 50,
        "{all} against {one}"
    );
    assert!(v["triangles_seen"].as_u64().unwrap() > 50 * 2000);
    let trace = |extra: &[&str]| {
        let mut a = vec![
            "trace",
            "instances:20",
            "--workload",
            "incoherent",
            "--rays",
            "20000",
            "--json",
        ];
        a.extend(extra);
        let out = arbor(&a);
        ok(&out);
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let (inst, flat) = (trace(&[]), trace(&["--flatten"]));
    assert_eq!(inst["ray_hash"], flat["ray_hash"]);
    let (a, b) = (
        inst["hits"].as_u64().unwrap(),
        flat["hits"].as_u64().unwrap(),
    );
    assert!(a > 2000 && a.abs_diff(b) <= 2, "{a} against {b} hits");
    for (spec, what) in [
        ("instances:0", "no geometry"),
        ("instances:x", "is not a count"),
        ("instances:3:/no/such.obj", "/no/such.obj"),
        ("instances:3:", "give an OBJ file after the second colon"),
    ] {
        let out = arbor(&["info", spec]);
        assert!(!out.status.success());
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(e.contains(what) && !e.contains("panicked"), "{spec}: {e}");
    }
}

#[test]
fn bench_updates_writes_a_report_with_every_strategy() {
    let dir = temp("updates");
    ok(&arbor(&[
        "bench-updates",
        "--mesh",
        "default",
        "--instances",
        "instances:6",
        "--flat",
        "instances:3",
        "--frames",
        "4",
        "--rays",
        "256",
        "--runs",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]));
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for row in [
        "| bvh2 refit |",
        "| bvh2 auto-1.3-sah |",
        "| bvh8 refit |",
        "| bvh8 rebuild-lbvh |",
        "| rebuild-all-levels |",
        "| arbor instanced",
        "| arbor flattened",
    ] {
        assert!(report.contains(row), "no `{row}` in\n{report}");
    }
    assert!(!report.contains("| NO |"), "{report}");
}
