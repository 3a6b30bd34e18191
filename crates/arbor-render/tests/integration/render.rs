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

/// Two mirrors facing each other, the camera between them looking at one: every camera ray
/// bounces to the depth limit.
fn hall_of_mirrors() -> Scene {
    // Removed when the scene is loaded.
    let dir = tempfile::Builder::new()
        .prefix("arbor-mirrors-")
        .tempdir()
        .unwrap();
    let path = dir.path().join("mirrors.toml");
    std::fs::write(
        &path,
        r#"[camera]
position = [0, 0, 0.5]
look_at = [0, 0, -1]
[[material]]
name = "mirror"
diffuse = [0, 0, 0]
mirror = [0.99, 0.99, 0.99]
[[quad]]
corner = [-10, -10, -1]
u = [20, 0, 0]
v = [0, 20, 0]
material = "mirror"
[[quad]]
corner = [-10, -10, 1]
u = [0, 20, 0]
v = [20, 0, 0]
material = "mirror"
[[light]]
type = "point"
position = [0, 0, 0]
"#,
    )
    .unwrap();
    Scene::load(path.to_str().unwrap()).unwrap()
}

#[test]
fn the_deepest_recursion_allowed_fits_the_stack() {
    let scene = hall_of_mirrors();
    let accel = Accel::build(AccelKind::Bvh, &scene.geometry, &BuildOptions::default()).unwrap();
    let opt = |max_depth| RenderOptions {
        width: 4,
        height: 4,
        spp: 1,
        max_depth,
        ..RenderOptions::for_scene(&scene)
    };
    let deepest = opt(arbor_render::render::MAX_RENDER_DEPTH);
    assert!(deepest.check().is_ok());
    let deeper = opt(arbor_render::render::MAX_RENDER_DEPTH + 1);
    assert!(deeper.check().unwrap_err().contains("256"));
    // On a pool with rayon's default stack size, as the CLI uses.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let img = pool.install(|| render(&scene, &accel, &deepest));
    assert!(img.pixels.iter().all(|p| p.is_finite()));
    // A library caller who skips `check` gets the limit, not a stack overflow.
    let img = pool.install(|| render(&scene, &accel, &opt(u32::MAX)));
    assert!(img.pixels.iter().all(|p| p.is_finite()));
}

#[test]
fn many_samples_are_traced_in_groups_with_the_same_image() {
    // 1100 samples a pixel: a tile's pixels are traced in groups of 59, and each group's
    // answers still meet the right pixels (brute force gives the same image).
    let scene = Scene::load("default").unwrap();
    let opt = RenderOptions {
        width: 20,
        height: 3,
        spp: 1100,
        ..RenderOptions::for_scene(&scene)
    };
    let image = |kind| {
        let accel = Accel::build(kind, &scene.geometry, &BuildOptions::default()).unwrap();
        render(&scene, &accel, &opt)
    };
    assert!(bits(&image(AccelKind::Bvh)) == bits(&image(AccelKind::Brute)));
}

#[test]
fn an_instanced_scene_renders_as_its_flattened_scene_does() {
    // Copies turned and scaled: rays moved into each copy's space round differently from
    // the flat triangles, so pixels may differ in the last bits, and a ray grazing an edge
    // may find the neighbour; the picture must be the same.
    let scene = Scene::load("instances:16").unwrap();
    let flat = scene.flattened();
    let a = render_with(&scene, AccelKind::Bvh, 2);
    let b = render_with(&flat, AccelKind::Bvh, 2);
    let close = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .filter(|(p, q)| (**p - **q).abs().max_element() < 1e-3)
        .count();
    assert!(
        close as f64 >= 0.99 * a.pixels.len() as f64,
        "{close} of {} pixels agree",
        a.pixels.len()
    );
    let lit = a.pixels.iter().filter(|p| p.max_element() > 0.1).count();
    assert!(
        lit > a.pixels.len() / 8,
        "a dark picture tests nothing: {lit} lit pixels"
    );
}

/// Camera rays in packets of neighbouring pixels and shadow rays in packets give the image
/// single rays give, bit for bit: at one sample a pixel (packets of 4 x 4 pixels) and at
/// four, for triangles in SIMD blocks (an OBJ-like torus scene), mixed primitives (the
/// default scene, with area, point and directional lights) and instances, on every width
/// and ISA this machine has.
#[test]
fn packets_give_the_image_of_single_rays() {
    use arbor_bvh::Isa;
    for name in ["default", "soup:3000", "instances:9"] {
        let scene = Scene::load(name).unwrap();
        for kind in [AccelKind::Bvh4, AccelKind::Bvh8] {
            for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
                let accel = Accel::build_on(
                    kind,
                    &scene.geometry,
                    &scene.geometry.top_level_options(&BuildOptions::default()),
                    Layout::Ordered,
                    isa,
                )
                .unwrap();
                for spp in [1, 4] {
                    let opt = |packet| RenderOptions {
                        width: 37,
                        height: 23,
                        spp,
                        packet,
                        ..RenderOptions::for_scene(&scene)
                    };
                    let single = bits(&render(&scene, &accel, &opt(1)));
                    let distinct: std::collections::HashSet<_> = single.iter().collect();
                    assert!(distinct.len() > 100, "{name}: a lit, varied image");
                    for packet in [8, 16] {
                        assert!(
                            bits(&render(&scene, &accel, &opt(packet))) == single,
                            "{name} {kind} {isa} {spp} spp, packets of {packet}"
                        );
                    }
                }
            }
        }
    }
}
