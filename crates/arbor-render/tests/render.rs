//! Images: brute force and the BVH give bit-identical images, in either layout, and so do 1
//! and N threads.

use arbor_bvh::{Accel, AccelKind, BuildOptions, Layout};
use arbor_render::{render, Image, RenderOptions, Scene};

fn small(scene: &Scene) -> RenderOptions {
    RenderOptions {
        width: 48,
        height: 36,
        spp: 4,
        ..RenderOptions::for_scene(scene)
    }
}

fn render_with(scene: &Scene, kind: AccelKind, threads: usize) -> Image {
    render_in(scene, kind, Layout::default(), threads)
}

fn render_in(scene: &Scene, kind: AccelKind, layout: Layout, threads: usize) -> Image {
    let accel =
        Accel::build_with_layout(kind, &scene.geometry, &BuildOptions::default(), layout).unwrap();
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| render(scene, &accel, &small(scene)))
}

#[test]
fn brute_force_and_bvh_give_bit_identical_images() {
    let scene = Scene::load("default").unwrap();
    let bvh = render_with(&scene, AccelKind::Bvh, 2);
    let brute = render_with(&scene, AccelKind::Brute, 2);
    assert_eq!(bvh.pixels.len(), 48 * 36);
    // Not a blank image: the scene is lit and varied.
    let distinct: std::collections::HashSet<_> = bvh
        .pixels
        .iter()
        .map(|p| p.to_array().map(f32::to_bits))
        .collect();
    assert!(distinct.len() > 500);
    for (i, (a, b)) in bvh.pixels.iter().zip(&brute.pixels).enumerate() {
        assert_eq!(
            a.to_array().map(f32::to_bits),
            b.to_array().map(f32::to_bits),
            "pixel {i}"
        );
    }
}

fn bits(img: &Image) -> Vec<[u32; 3]> {
    img.pixels
        .iter()
        .map(|p| p.to_array().map(f32::to_bits))
        .collect()
}

#[test]
fn both_layouts_give_bit_identical_images() {
    // The default scene mixes triangles and spheres, so the leaf-ordered copy keeps two kinds.
    let scene = Scene::load("default").unwrap();
    assert!(!scene.geometry.spheres.is_empty() && !scene.geometry.triangles.is_empty());
    let ordered = render_in(&scene, AccelKind::Bvh2, Layout::Ordered, 2);
    let indexed = render_in(&scene, AccelKind::Bvh2, Layout::Indexed, 2);
    assert!(bits(&ordered) == bits(&indexed));
}

#[test]
fn every_width_gives_the_image_of_brute_force() {
    let scene = Scene::load("default").unwrap();
    let brute = bits(&render_with(&scene, AccelKind::Brute, 2));
    for kind in [AccelKind::Bvh2, AccelKind::Bvh4, AccelKind::Bvh8] {
        assert!(bits(&render_with(&scene, kind, 2)) == brute, "{kind}");
    }
}

#[test]
fn image_does_not_depend_on_thread_count() {
    let scene = Scene::load("default").unwrap();
    assert_eq!(
        render_with(&scene, AccelKind::Bvh, 1),
        render_with(&scene, AccelKind::Bvh, 3)
    );
}

#[test]
fn png_is_written() {
    let scene = Scene::load("spheres:20").unwrap();
    let img = render_with(&scene, AccelKind::Bvh, 2);
    let path = std::env::temp_dir().join(format!("arbor-test-{}.png", std::process::id()));
    img.save_png(&path).unwrap();
    let back = image::open(&path).unwrap().to_rgb8();
    assert_eq!(back.dimensions(), (48, 36));
    std::fs::remove_file(path).unwrap();
}
