//! The reference tracer's scene (`arbor render seed`): its Phong highlights and the soft
//! shadows of its disk light are there.

use arbor_bvh::{Accel, AccelKind, BuildOptions, Query, SplitMix64, Vec3};
use arbor_render::light::DiskEmission;
use arbor_render::{render, Image, Light, RenderOptions, Scene};

fn render_small(scene: &Scene) -> Image {
    let accel = Accel::build(AccelKind::Bvh, &scene.geometry, &BuildOptions::default()).unwrap();
    let opt = RenderOptions {
        width: 144,
        height: 72,
        spp: 1,
        ..RenderOptions::for_scene(scene)
    };
    render(scene, &accel, &opt)
}

#[test]
fn seed_has_the_reference_defaults() {
    let s = Scene::load("seed").unwrap();
    assert_eq!((s.settings.width, s.settings.height), (720, 360));
    assert_eq!((s.settings.spp, s.settings.max_depth), (4, 5));
    assert_eq!(s.geometry.spheres.len(), 12);
    assert_eq!(s.geometry.triangles.len(), 12, "six walls of two triangles");
    assert_eq!(s.camera.position, Vec3::new(0.0, 4.0, 12.0));
    assert_eq!(s.lights.len(), 4);
    assert!(matches!(s.lights[3], Light::Disk { samples: 8, .. }));
    // The walls cast no shadows, the spheres do.
    let casters = s.shadow_casters().unwrap();
    assert_eq!((casters.triangles.len(), casters.spheres.len()), (0, 12));
}

#[test]
fn specular_highlights_brighten_the_seed_scene() {
    let scene = Scene::load("seed").unwrap();
    let on = render_small(&scene);
    let mut matte = scene.clone();
    for m in &mut matte.materials {
        m.specular = Vec3::ZERO;
    }
    let off = render_small(&matte);
    // The highlight only adds light: the same random samples, one more non-negative term.
    let (mut brighter, mut most) = (0, 0.0f32);
    for (a, b) in on.pixels.iter().zip(&off.pixels) {
        assert!(a.cmpge(*b - Vec3::splat(1e-6)).all(), "{a} < {b}");
        let gain = a.element_sum() - b.element_sum();
        most = most.max(gain);
        if gain > 0.05 {
            brighter += 1;
        }
    }
    // Highlights on twelve spheres (and their reflections): some dozens of pixels of 10k, a
    // bright spot at the centre of each, and not every pixel (the walls have none).
    assert!(most > 0.25, "the brightest highlight adds only {most}");
    assert!(brighter >= 20, "only {brighter} pixels have a highlight");
    assert!(
        brighter < on.pixels.len() / 10,
        "{brighter} pixels brighter"
    );
}

/// The fraction of a disk light's samples that reach floor points `(x, 0, 0)` past a ball of
/// radius 1 at height 2, for x from 0 to 3.
fn visibility_profile(radius: f32) -> Vec<f32> {
    let ball = Scene::load("spheres:1").unwrap().geometry;
    let mut g = ball.clone();
    g.spheres[0] = arbor_bvh::Sphere::new(Vec3::new(0.0, 2.0, 0.0), 1.0);
    let accel = Accel::build(AccelKind::Bvh, &g, &BuildOptions::default()).unwrap();
    let samples = 256;
    let light = Light::Disk {
        center: Vec3::new(0.0, 6.0, 0.0),
        normal: -Vec3::Y,
        radius,
        emission: DiskEmission::Points {
            intensity: Vec3::ONE,
            attenuation: arbor_render::light::Attenuation {
                constant: 1.0,
                linear: 0.0,
                quadratic: 0.0,
            },
        },
        samples,
    };
    let mut rng = SplitMix64::new(3);
    (0..=60)
        .map(|i| {
            let p = Vec3::new(i as f32 * 0.05, 0.0, 0.0);
            let mut seen = 0;
            light.samples(
                p,
                Vec3::Y,
                &mut rng,
                |dir, tmax| !accel.any_hit(&g, &arbor_bvh::Ray::segment(p, dir, 0.0, tmax)),
                |_, _| seen += 1,
            );
            seen as f32 / samples as f32
        })
        .collect()
}

#[test]
fn the_disk_lights_penumbra_widens_with_its_radius() {
    let penumbra = |profile: &[f32]| profile.iter().filter(|&&v| v > 0.02 && v < 0.98).count();
    let (small, large) = (visibility_profile(0.25), visibility_profile(1.5));
    // Both are soft, the larger disk much more so, and both are fully lit far out.
    let (ps, pl) = (penumbra(&small), penumbra(&large));
    assert!(
        ps >= 2,
        "a disk of radius 0.25 gives a penumbra of {ps} points"
    );
    assert!(
        pl >= 2 * ps,
        "penumbra {pl} (radius 1.5) vs {ps} (radius 0.25)"
    );
    assert_eq!(*small.last().unwrap(), 1.0);
    assert_eq!(*large.last().unwrap(), 1.0);
    // Right below the ball the small disk is hidden entirely.
    assert_eq!(small[0], 0.0);
    // Visibility only grows away from the ball (give or take one sample's noise).
    for w in large.windows(2) {
        assert!(w[1] >= w[0] - 0.05, "{large:?}");
    }
}
