//! Instanced scenes answer every workload as the same scene written out flat does: the
//! built-in `instances:N` (turned and scaled copies, so by the agreement rule of WORKLOADS.md)
//! and, when the shared scenes are present, copies of the Stanford bunny; and on a sample of
//! rays exactly as brute force over the flat scene does, triangle for triangle where the
//! distance is the same.

use crate::common;

use arbor_bench::trace::{agreement, strided, trace, trace_indexed};
use arbor_bench::workloads::{generate, Frame, Workload};
use arbor_bvh::{AccelKind, Brute, BuildOptions, BuilderKind, Layout, Primitives};
use arbor_render::Scene;

fn check(spec: &str, rays_per_workload: usize, brute_rays: usize) {
    let scene = Scene::load(spec).unwrap();
    let g = &scene.geometry;
    assert!(!g.instances.is_empty(), "{spec} has no instances");
    let flat = g.flattened();
    let frame = Frame::of(g);
    let index = g.flat_index();
    let flat_tree = flat
        .build_accel(AccelKind::Bvh, &BuildOptions::default(), Layout::default())
        .unwrap();
    for top in [AccelKind::Bvh2, AccelKind::Bvh8] {
        for builder in [BuilderKind::Sah, BuilderKind::Ploc] {
            let tlas = g
                .build_accel(top, &BuildOptions::new(builder), Layout::default())
                .unwrap();
            for w in Workload::ALL {
                let (rays, _) = strided(&generate(w, &frame), rays_per_workload);
                let shadow = w.is_shadow();
                let got = trace_indexed(&tlas, g, &rays, shadow, false, &index).answers;
                let want = trace(&flat_tree, &flat, &rays, shadow, false).answers;
                let a = agreement(&want, &got, frame.d);
                assert!(a.agrees(), "{spec} {top} {builder} {w}: {a:?}");
                assert!(
                    a.both_hit > rays.len() / 10,
                    "{spec} {w}: too few hits to test"
                );
                // Brute force over the flat scene, on a sample: the same hit or miss, and
                // the same triangle wherever the distance is exactly the same.
                let (sample, _) = strided(&rays, brute_rays);
                let brute = trace(&Brute, &flat, &sample, shadow, false).answers;
                let mine = trace_indexed(&tlas, g, &sample, shadow, false, &index).answers;
                let a = agreement(&brute, &mine, frame.d);
                assert!(
                    a.agrees(),
                    "{spec} {top} {builder} {w} against brute force: {a:?}"
                );
                for (b, m) in brute.iter().zip(&mine) {
                    if b.t == m.t && !shadow {
                        assert_eq!(b.prim, m.prim, "{spec} {w}: same distance, other triangle");
                    }
                }
            }
        }
    }
}

#[test]
fn built_in_instances_agree_with_the_flattened_scene() {
    check("instances:64", 1 << 14, 256);
}

#[test]
fn bunny_instances_agree_with_the_flattened_scene() {
    let Some(dir) = common::scenes_dir() else {
        return;
    };
    let spec = format!("instances:12:{}", dir.join("stanford-bunny.obj").display());
    check(&spec, 1 << 14, 64);
}
