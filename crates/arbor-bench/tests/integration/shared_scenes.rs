//! Every shared scene, every workload: the generated rays hash to the reference of
//! WORKLOADS.md, the answers match its checksums within tolerance, the tree validates, and on
//! a strided sample the BVH answers exactly as brute force does; packets of rays answer
//! exactly as single rays do.
//!
//! The scenes live in `../shared/scenes` (or `$ARBOR_SCENES`); when they are absent the test
//! says so loudly and checks nothing.

use crate::common;

use arbor_bench::trace::{packet_options, strided, trace, trace_with};
use arbor_bench::workloads::{generate, ray_hash, Frame, Workload, PRIMARY_SIDE};
use arbor_bvh::{
    Accel, AccelKind, BatchOptions, Brute, BuildOptions, BuilderKind, Bvh, Isa, Layout, Permute,
    Primitives, PACKET_SIZES,
};
use arbor_render::{Scene, SceneGeometry};

/// A workload's reference: ray hash, hits and t_sum (0 for shadow rays, which have no t).
type Expected = (u64, u64, f64);

/// Reference answers of WORKLOADS.md (Embree 3.13.5), per scene for primary, incoherent, shadow.
const REFERENCE: &[(&str, [Expected; 3])] = &[
    (
        "suzanne",
        [
            (0xaf53347cd4c3f690, 313305, 1017097.305799),
            (0xdebe8f3539d5c537, 430909, 210789.241200),
            (0xba33e5a7a859efcb, 369465, 0.0),
        ],
    ),
    (
        "fandisk",
        [
            (0x35172f68e66bbe35, 564522, 3548796.381657),
            (0x40535f286480cb47, 522760, 537224.127119),
            (0xc602002f14272383, 440870, 0.0),
        ],
    ),
    (
        "stanford-bunny",
        [
            (0xb9cd8666d811df01, 421860, 94743.675333),
            (0x0c5566a3e8224d91, 453675, 15428.393705),
            (0x11d26e68569ff5d1, 382338, 0.0),
        ],
    ),
    (
        "dabrovic-sponza",
        [
            (0xc28a28f7758ba05d, 618642, 21599278.596207),
            (0xf4feb2db79a0daa8, 1026660, 3417173.367229),
            (0x16b17fc921834408, 972212, 0.0),
        ],
    ),
    (
        "sibenik",
        [
            (0xa6346b84b2328e15, 540494, 26893513.506886),
            (0xf0672c351b5c5f6f, 657878, 3566094.756482),
            (0x0d9228fcc1d98cbf, 598361, 0.0),
        ],
    ),
    (
        "ogre",
        [
            (0xc93c57e80c78716b, 241591, 10655104.872055),
            (0x91433a487dd46e64, 330519, 1397166.602235),
            (0xdadba268e4c8d374, 312467, 0.0),
        ],
    ),
    (
        "igea",
        [
            (0x6046608c128ce7d9, 395562, 48069.527119),
            (0x84f96d01d1032f86, 586895, 14617.695419),
            (0xfa9d8aaab9cca21e, 451067, 0.0),
        ],
    ),
    (
        "conference",
        [
            (0x1badd1d6732b6cf5, 426952, 1135100178.781738),
            (0xf4a631176d0dfe08, 998661, 441512123.305927),
            (0x46926d14a25832b0, 851104, 0.0),
        ],
    ),
];

/// Scenes with fewer triangles than this build each builder's leaf-ordered tree apart from
/// the validated one (igea and conference, the two over it, do not: see [`check_scene`]).
const BUILD_TWICE: usize = 200_000;

/// Rays per workload compared ray by ray against brute force.
const BRUTE_SAMPLE: usize = 1024;

/// Every builder, with and without the optimiser, answers this share of each workload
/// exactly as the default tree does (whose answers meet the reference in full).
const BUILDER_SAMPLE: usize = 1 << 14;

fn check_scene(dir: &std::path::Path, name: &str, reference: &[Expected; 3]) {
    let path = dir.join(format!("{name}.obj"));
    let scene = Scene::load(path.to_str().unwrap()).unwrap();
    let g = &scene.geometry;
    let frame = Frame::of(g);
    let boxes: Vec<_> = (0..g.len()).map(|i| g.bounds(i)).collect();
    // The default builder over the scene's own triangles (the indexed layout); every other
    // tree below reads a leaf-ordered copy, so the comparisons cover both layouts.
    let default = g
        .build_accel(AccelKind::Bvh2, &BuildOptions::default(), Layout::Indexed)
        .unwrap();
    default.bvh().unwrap().validate(&boxes).unwrap();
    // Each builder's tree is validated over the scene's own primitives, and traced in the
    // leaf-ordered layout. Below `BUILD_TWICE` triangles the leaf-ordered tree is built apart
    // and must be the same tree, node for node; on the two largest scenes it is the validated
    // tree's leaf-ordered copy, as the accelerator makes it, since building every builder
    // twice took 25 s of the conference test's 61 (`lbvh --optimize` alone 9.7 s a build).
    let trees: Vec<(String, Accel<SceneGeometry>)> = BuilderKind::ALL
        .iter()
        .flat_map(|&b| [(b, false), (b, true)])
        .map(|(b, optimize)| {
            let mut o = BuildOptions::new(b);
            o.optimize = optimize;
            let label = format!("{b}{}", if optimize { " --optimize" } else { "" });
            let indexed = Bvh::build_primitives(g, &o).unwrap();
            indexed
                .validate(&boxes)
                .unwrap_or_else(|e| panic!("{name} {label}: {e}"));
            let accel = if g.len() < BUILD_TWICE {
                let accel = g.build_accel(AccelKind::Bvh2, &o, Layout::Ordered).unwrap();
                assert_eq!(accel.bvh().unwrap().nodes, indexed.nodes, "{name} {label}");
                accel
            } else {
                Accel::from_structure(AccelKind::Bvh2, Layout::Ordered, g.leaf_ordered(indexed))
            };
            (label, accel)
        })
        .collect();
    let wide: Vec<(String, Accel<SceneGeometry>)> = [AccelKind::Bvh4, AccelKind::Bvh8]
        .into_iter()
        .flat_map(|k| {
            Isa::ALL
                .into_iter()
                .filter(|i| i.available())
                .map(move |i| (k, i))
        })
        .map(|(k, isa)| {
            let o = BuildOptions::default();
            let accel = g.build_accel_on(k, &o, Layout::Ordered, isa).unwrap();
            (format!("{k} {}", accel.isa()), accel)
        })
        // Spatial splits put a triangle in several leaves of the wide tree too.
        .chain(std::iter::once_with(|| {
            let o = BuildOptions::new(BuilderKind::Sbvh);
            let accel = g
                .build_accel(AccelKind::Bvh8, &o, Layout::default())
                .unwrap();
            (format!("sbvh bvh8 {}", accel.isa()), accel)
        }))
        .collect();
    let fastest = g
        .build_accel(AccelKind::Bvh, &BuildOptions::default(), Layout::default())
        .unwrap();
    for (w, &(hash, hits, t_sum)) in Workload::ALL.into_iter().zip(reference) {
        let rays = generate(w, &frame);
        assert_eq!(ray_hash(&rays), hash, "{name} {w}: ray hash");
        // The default tree on every ray: the checksums of WORKLOADS.md.
        let all = trace(&default, g, &rays, w.is_shadow(), false);
        let (h, t) = all.checksum();
        let dh = (h as f64 - hits as f64).abs() / hits as f64;
        assert!(dh <= 1e-4, "{name} {w}: {h} hits, reference {hits}");
        if !w.is_shadow() {
            let dt = (t - t_sum).abs() / t_sum;
            assert!(dt <= 2e-3, "{name} {w}: t_sum {t}, reference {t_sum}");
        }
        // Brute force on a strided sample: the same answer, ray by ray.
        let (sample, stride) = strided(&rays, BRUTE_SAMPLE);
        let brute = trace(&Brute, g, &sample, w.is_shadow(), false);
        let (ours, _) = strided(&all.answers, BRUTE_SAMPLE);
        assert!(stride > 1 && ours.len() == BRUTE_SAMPLE);
        for (i, (x, y)) in ours.iter().zip(&brute.answers).enumerate() {
            assert_eq!(
                x.is_hit(),
                y.is_hit(),
                "{name} {w}: ray {} hit/miss",
                i * stride
            );
            assert_eq!(x.t, y.t, "{name} {w}: ray {} t", i * stride);
        }
        // Every width on every ISA this machine has: the same answers again.
        let (sample, stride) = strided(&rays, BUILDER_SAMPLE);
        let (expected, _) = strided(&all.answers, BUILDER_SAMPLE);
        for (label, accel) in &wide {
            let got = trace(accel, g, &sample, w.is_shadow(), false);
            for (i, (x, y)) in got.answers.iter().zip(&expected).enumerate() {
                assert_eq!(x, y, "{name} {w} {label}: ray {}", i * stride);
            }
        }
        // Packets: the whole workload on the fastest tree (the primary image in tiles), and a
        // band of it on every width and ISA (the primary image's middle rows, the first rays
        // of the others): the single rays' answers, ray by ray, so the checksums too.
        for k in PACKET_SIZES {
            let options = packet_options(k, &rays, w);
            let got = trace_with(&fastest, g, &rays, w.is_shadow(), &options, &|h| h.prim);
            assert_eq!(got.checksum(), all.checksum(), "{name} {w} packets of {k}");
            for (i, (x, y)) in got.answers.iter().zip(&all.answers).enumerate() {
                assert_eq!(x, y, "{name} {w} packets of {k}: ray {i}");
            }
            let (band, options) = match w {
                Workload::Primary => (
                    384 * PRIMARY_SIDE..640 * PRIMARY_SIDE,
                    BatchOptions::default().packets(k).image(PRIMARY_SIDE),
                ),
                _ => (0..BUILDER_SAMPLE, BatchOptions::default().packets(k)),
            };
            for (label, accel) in &wide {
                let got = trace_with(
                    accel,
                    g,
                    &rays[band.clone()],
                    w.is_shadow(),
                    &options,
                    &|h| h.prim,
                );
                for (i, (x, y)) in got
                    .answers
                    .iter()
                    .zip(&all.answers[band.clone()])
                    .enumerate()
                {
                    assert_eq!(
                        x,
                        y,
                        "{name} {w} {label} packets of {k}: ray {}",
                        band.start + i
                    );
                }
            }
        }
        // Every other tree: exactly the default tree's answers on a larger sample.
        let (sample, stride) = strided(&rays, BUILDER_SAMPLE);
        let (expected, _) = strided(&all.answers, BUILDER_SAMPLE);
        for (label, accel) in &trees {
            let got = trace(accel, g, &sample, w.is_shadow(), false);
            for (i, (x, y)) in got.answers.iter().zip(&expected).enumerate() {
                assert_eq!(x, y, "{name} {w} {label}: ray {}", i * stride);
            }
        }
    }
}

macro_rules! scene_tests {
    ($($test:ident => $index:expr),* $(,)?) => {$(
        #[test]
        fn $test() {
            let Some(dir) = common::scenes_dir() else { return };
            let (name, reference) = &REFERENCE[$index];
            check_scene(&dir, name, reference);
        }
    )*};
}

scene_tests! {
    suzanne => 0,
    fandisk => 1,
    stanford_bunny => 2,
    dabrovic_sponza => 3,
    sibenik => 4,
    ogre => 5,
    igea => 6,
    conference => 7,
}
