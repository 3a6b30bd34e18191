use std::io::Write;
use std::path::PathBuf;

use super::*;

/// A file in a temporary directory of its own, which is removed when the directory is
/// dropped: the tests leave nothing behind.
fn temp_file(name: &str, text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::Builder::new()
        .prefix("arbor-scene-")
        .tempdir()
        .unwrap();
    let path = dir.path().join(name);
    std::fs::File::create(&path)
        .unwrap()
        .write_all(text.as_bytes())
        .unwrap();
    (dir, path)
}

fn err_of(spec: &std::path::Path) -> String {
    Scene::load(spec.to_str().unwrap()).unwrap_err().to_string()
}

#[test]
fn obj_polygons_are_fanned_in_file_order() {
    let (_p_dir, p) = temp_file(
        "fan.obj",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 2 0\nf 1 2 3\nf 1 2 3 4 5\n",
    );
    let m = load_obj(&p).unwrap();
    assert_eq!(m.triangles.len(), 4);
    let v = |x: f32, y: f32| Vec3::new(x, y, 0.0);
    assert_eq!(m.triangles[0].v, [v(0., 0.), v(1., 0.), v(1., 1.)]);
    // The pentagon: v0,v1,v2 / v0,v2,v3 / v0,v3,v4.
    assert_eq!(m.triangles[1].v, [v(0., 0.), v(1., 0.), v(1., 1.)]);
    assert_eq!(m.triangles[2].v, [v(0., 0.), v(1., 1.), v(0., 1.)]);
    assert_eq!(m.triangles[3].v, [v(0., 0.), v(0., 1.), v(0., 2.)]);
}

#[test]
fn obj_groups_and_negative_indices_keep_file_order() {
    let (_p_dir, p) = temp_file(
        "groups.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\ng a\nf 1 2 3\ng b\nv 5 5 5\nf -1 -2 -3\ng a\nf 3 2 1\n",
    );
    let m = load_obj(&p).unwrap();
    assert_eq!(m.triangles.len(), 3);
    assert_eq!(m.triangles[1].v[0], Vec3::splat(5.0));
    assert_eq!(m.triangles[2].v[0], Vec3::new(0.0, 1.0, 0.0));
}

#[test]
fn malformed_obj_names_file_and_line() {
    let (_p_dir, p) = temp_file("bad.obj", "# c\nv 0 0 0\nv 1 0 zero\nv 0 1 0\nf 1 2 3\n");
    let e = err_of(&p);
    assert!(e.contains("bad.obj:3:"), "{e}");
    let (_p_dir, p) = temp_file("badface.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n");
    let e = err_of(&p);
    assert!(e.contains("badface.obj:4:"), "{e}");
}

#[test]
fn truncated_obj_names_the_last_line() {
    // Cut in the middle of a vertex record, no final newline.
    let (_p_dir, p) = temp_file("cut.obj", "v 0 0 0\nv 1 0 0\nv 0 1");
    let e = err_of(&p);
    assert!(e.contains("cut.obj:3:"), "{e}");
}

#[test]
fn out_of_range_index_names_the_face_line() {
    let (_p_dir, p) = temp_file(
        "range.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\nv 2 2 2\n",
    );
    let e = err_of(&p);
    assert!(e.contains("range.obj:5:") && e.contains("vertex 9"), "{e}");
    let (_p_dir, p) = temp_file("zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
    assert!(err_of(&p).contains("zero.obj:4:"));
    let (_p_dir, p) = temp_file("neg.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n");
    assert!(err_of(&p).contains("neg.obj:4:"));
}

#[test]
fn non_finite_coordinates_name_the_line() {
    let (_p_dir, p) = temp_file("nan.obj", "v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n");
    let e = err_of(&p);
    assert!(e.contains("nan.obj:3:") && e.contains("NaN"), "{e}");
    let (_p_dir, p) = temp_file("inf.obj", "v 0 0 0\nv 1e39 0 0\nv 0 1 0\nf 1 2 3\n");
    assert!(err_of(&p).contains("inf.obj:2:"));
}

#[test]
fn missing_empty_and_unknown_scenes_are_errors() {
    let e = Scene::load("/nonexistent/thing.obj")
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/thing.obj"), "{e}");
    let (_p_dir, p) = temp_file("empty.obj", "# nothing here\nv 0 0 0\n");
    assert!(err_of(&p).contains("no faces"));
    assert!(matches!(
        Scene::load("nosuchscene"),
        Err(SceneError::Unknown(_))
    ));
    assert!(matches!(Scene::load("soup:0"), Err(SceneError::Empty(_))));
    assert!(matches!(
        Scene::load("soup:many"),
        Err(SceneError::BadBuiltin { .. })
    ));
    let (_p_dir, p) = temp_file(
        "empty.toml",
        "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n",
    );
    assert!(matches!(
        Scene::load(p.to_str().unwrap()),
        Err(SceneError::Empty(_))
    ));
}

#[test]
fn degenerate_triangles_are_kept_and_counted() {
    let (_p_dir, p) = temp_file(
        "degen.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\nf 1 2 4\n",
    );
    let s = Scene::load(p.to_str().unwrap()).unwrap();
    assert_eq!(s.geometry.triangles.len(), 3);
    assert_eq!(s.geometry.degenerate_triangles(), 2);
}

#[test]
fn scene_file_errors_name_the_line() {
    let (_p_dir, p) = temp_file(
        "syntax.toml",
        "[camera]\nposition = [0, 0, 5]\nfov = = 3\nlook_at = [0, 0, 0]\n",
    );
    assert!(err_of(&p).contains("syntax.toml:3:"), "{}", err_of(&p));
    let (_p_dir, p) = temp_file(
        "mat.toml",
        "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n\n[[sphere]]\ncenter = [1, 0, 0]\nradius = 1\nmaterial = \"nope\"\n",
    );
    let e = err_of(&p);
    assert!(
        e.contains("mat.toml:5:") && e.contains("unknown material `nope`"),
        "{e}"
    );
    let (_p_dir, p) = temp_file(
        "radius.toml",
        "[[sphere]]\ncenter = [0, 0, 0]\nradius = -1\n",
    );
    assert!(err_of(&p).contains("radius.toml:1:"));
    let (_p_dir, p) = temp_file(
        "nanq.toml",
        "[[quad]]\ncorner = [0, nan, 0]\nu = [1, 0, 0]\nv = [0, 1, 0]\n",
    );
    assert!(err_of(&p).contains("NaN"));
    let (_p_dir, p) = temp_file(
        "field.toml",
        "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ncolour = 3\n",
    );
    assert!(err_of(&p).contains("field.toml:4:"), "{}", err_of(&p));
    let (_p_dir, p) = temp_file(
        "cam.toml",
        "[camera]\nposition = [0, 0, 0]\nlook_at = [0, 0, 0]\n[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n",
    );
    assert!(err_of(&p).contains("coincide"));
}

#[test]
fn scene_file_meshes_are_relative_to_the_file() {
    let (_obj_dir, obj) = temp_file("mesh-rel.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    let dir = obj.parent().unwrap();
    let toml = dir.join("with-mesh.toml");
    std::fs::write(
        &toml,
        "[[mesh]]\nfile = \"mesh-rel.obj\"\ntranslate = [0, 0, 2]\nscale = 2\n",
    )
    .unwrap();
    let s = Scene::load(toml.to_str().unwrap()).unwrap();
    assert_eq!(s.geometry.triangles[0].v[1], Vec3::new(2.0, 0.0, 2.0));
    std::fs::write(&toml, "[[mesh]]\nfile = \"missing.obj\"\n").unwrap();
    let e = Scene::load(toml.to_str().unwrap()).unwrap_err().to_string();
    assert!(e.contains("missing.obj"), "{e}");
}

#[test]
fn built_in_scenes_load() {
    let d = Scene::load("default").unwrap();
    assert!(d.geometry.spheres.len() >= 3 && d.geometry.triangles.len() > 100);
    assert_eq!(d.material_of.len(), arbor_bvh::Primitives::len(&d.geometry));
    assert!(d.lights.len() >= 3);
    assert_eq!(
        Scene::load("soup:1000").unwrap().geometry.triangles.len(),
        1000
    );
    assert_eq!(
        Scene::load("spheres:50").unwrap().geometry.spheres.len(),
        50
    );
}

#[test]
fn meshes_keep_their_transform_as_data() {
    let s = Scene::load("default").unwrap();
    let torus = s
        .meshes
        .iter()
        .find(|m| m.source == "shape torus")
        .expect("the default scene's torus");
    assert_ne!(torus.transform, crate::Transform::IDENTITY);
    // The triangles in the scene are the mesh's own moved by its transform.
    let own = crate::scene::torus(1.0, 0.35, 48, 24);
    assert_eq!(torus.triangles.len(), own.len());
    let xf = torus.transform.point_map();
    for (placed, local) in s.geometry.triangles[torus.triangles.clone()]
        .iter()
        .zip(&own)
    {
        assert_eq!(placed.v, local.v.map(&xf));
    }
}

#[test]
fn the_headlight_follows_a_moved_camera() {
    let mut s = Scene::load("soup:100").unwrap();
    let before = s.lights.clone();
    let mut cam = s.camera.clone();
    s.set_camera(cam.clone());
    assert_eq!(s.lights, before, "an unchanged camera moves nothing");
    cam.position = cam.look_at + (cam.position - cam.look_at) * 0.5;
    s.set_camera(cam.clone());
    match (&s.lights[0], &before[0]) {
        (
            Light::Point {
                position,
                intensity,
                ..
            },
            Light::Point { intensity: old, .. },
        ) => {
            assert_eq!(*position, cam.position);
            // Half the viewing distance, a quarter of the power.
            assert!((*intensity * 4.0 - *old).abs().max_element() < 1e-3 * old.max_element());
        }
        other => panic!("not point lights: {other:?}"),
    }
    assert_eq!(s.lights[1..], before[1..], "other lights stay");
    // A scene file's lights are its own: none of them follows the camera.
    assert_eq!(Scene::load("default").unwrap().headlight, None);
}

#[test]
fn phong_materials_and_disk_lights_from_a_scene_file() {
    let (_p_dir, p) = temp_file(
        "phong.toml",
        r#"[render]
encoding = "linear"

[[material]]
name = "shiny"
diffuse = [0.5, 0.5, 0.5]
specular = [0.2, 0.3, 0.4]
shininess = 32
ambient = [1, 0, 0]
shadows = false

[[sphere]]
center = [0, 0, 0]
radius = 1
material = "shiny"

[[light]]
type = "point"
position = [0, 5, 0]
attenuation = [1, 0.5, 0.25]

[[light]]
type = "disk"
centre = [0, 8, 0]
normal = [0, -2, 0]
radius = 1.5
samples = 8

[[light]]
type = "disk"
center = [0, 8, 0]
normal = [0, -1, 0]
radius = 1
attenuation = [1, 0, 0]
"#,
    );
    let s = Scene::load(p.to_str().unwrap()).unwrap();
    assert_eq!(s.settings.encoding, crate::Encoding::Linear);
    let m = &s.materials[1];
    assert_eq!(m.specular, Vec3::new(0.2, 0.3, 0.4));
    assert_eq!(m.shininess, 32.0);
    assert_eq!(m.ambient, Some(Vec3::X));
    assert!(!m.casts_shadows);
    use crate::light::{Attenuation, DiskEmission};
    let a = |constant, linear, quadratic| Attenuation {
        constant,
        linear,
        quadratic,
    };
    assert_eq!(
        s.lights[0],
        Light::Point {
            position: Vec3::new(0.0, 5.0, 0.0),
            intensity: Vec3::ONE,
            attenuation: Some(a(1.0, 0.5, 0.25)),
        }
    );
    assert_eq!(
        s.lights[1],
        Light::Disk {
            center: Vec3::new(0.0, 8.0, 0.0),
            normal: -Vec3::Y,
            radius: 1.5,
            emission: DiskEmission::Radiance(Vec3::ONE),
            samples: 8,
        }
    );
    assert!(matches!(
        s.lights[2],
        Light::Disk {
            emission: DiskEmission::Points { .. },
            samples: 16,
            ..
        }
    ));
    // No primitive casts a shadow: the casters are empty, not the whole scene.
    assert!(s.shadow_casters().unwrap().is_empty());
}

#[test]
fn bad_phong_and_light_values_name_the_line() {
    let sphere = "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n";
    for (body, needle) in [
        ("[[material]]\nname = \"m\"\nshininess = -1\n", "shininess"),
        (
            "[[light]]\ntype = \"point\"\nposition = [0, 1, 0]\nattenuation = [0, 0, 0]\n",
            "constant",
        ),
        (
            "[[light]]\ntype = \"point\"\nposition = [0, 1, 0]\nattenuation = [1, -1, 0]\n",
            "non-negative",
        ),
        (
            "[[light]]\ntype = \"disk\"\ncenter = [0, 1, 0]\nnormal = [0, 0, 0]\nradius = 1\n",
            "zero normal",
        ),
        (
            "[[light]]\ntype = \"disk\"\ncenter = [0, 1, 0]\nnormal = [0, 1, 0]\nradius = 0\n",
            "radius",
        ),
        (
            "[[light]]\ntype = \"disk\"\ncenter = [0, 1, 0]\nnormal = [0, 1, 0]\nradius = 1\nsamples = 0\n",
            "sample",
        ),
        (
            "[[light]]\ntype = \"disk\"\ncenter = [0, 1, 0]\nnormal = [0, 1, 0]\nradius = 1\nsamples = 4000000000\n",
            "65536",
        ),
        (
            "[[light]]\ntype = \"area\"\ncorner = [0, 1, 0]\nu = [1, 0, 0]\nv = [0, 0, 1]\nsamples = 100000\n",
            "256",
        ),
    ] {
        let (_p_dir, p) = temp_file("badphong.toml", &format!("{sphere}\n{body}"));
        let e = err_of(&p);
        assert!(e.contains("badphong.toml:5:") && e.contains(needle), "{e}");
    }
    // The value's own line.
    let (_p_dir, p) = temp_file(
        "badenc.toml",
        &format!("{sphere}\n[render]\nencoding = \"gamma\"\n"),
    );
    let e = err_of(&p);
    assert!(e.contains("badenc.toml:6:") && e.contains("srgb"), "{e}");
}

#[test]
fn mtl_ambient_specular_and_shininess_are_read() {
    let (_mtl_dir, mtl) = temp_file("phong.mtl", "");
    let dir = mtl.parent().unwrap();
    std::fs::write(
        dir.join("phong.mtl"),
        "newmtl glossy\nKa 0.1 0.2 0.3\nKd 0.5 0.5 0.5\nKs 0.9 0.8 0.7\nNs 40\nillum 2\n\
         newmtl flat\nKd 0.5 0.5 0.5\nKs 0.9 0.8 0.7\nNs 40\nillum 1\n\
         newmtl chrome\nKd 0 0 0\nKs 0.9 0.9 0.9\nillum 3\n",
    )
    .unwrap();
    let obj = dir.join("phong.obj");
    std::fs::write(
        &obj,
        "mtllib phong.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl glossy\nf 1 2 3\n\
         usemtl flat\nf 1 2 3\nusemtl chrome\nf 1 2 3\n",
    )
    .unwrap();
    let m = load_obj(&obj).unwrap();
    let by = |name: &str| m.materials.iter().find(|x| x.name == name).unwrap();
    let glossy = by("glossy");
    assert_eq!(glossy.ambient, Some(Vec3::new(0.1, 0.2, 0.3)));
    assert_eq!(glossy.specular, Vec3::new(0.9, 0.8, 0.7));
    assert_eq!(glossy.shininess, 40.0);
    assert_eq!(by("flat").specular, Vec3::ZERO, "illum 1 has no highlight");
    assert_eq!(by("chrome").mirror, Vec3::splat(0.9));
    assert_eq!(by("chrome").specular, Vec3::ZERO);
}

#[test]
fn seed_scene_loads_with_the_reference_numbers() {
    let s = Scene::load("seed").unwrap();
    assert_eq!(s.settings.encoding, crate::Encoding::Linear);
    assert_eq!(s.settings.ambient, Vec3::splat(0.2));
    // s10: 0.6 x diffuse 1, 0.2 x specular 1, ambient (0, 0, 1), mirror min(0.5, 0.2).
    let s10 = s.materials.iter().find(|m| m.name == "s10").unwrap();
    assert_eq!(s10.diffuse, Vec3::splat(0.6));
    assert_eq!(s10.specular, Vec3::splat(0.2));
    assert_eq!(s10.ambient, Some(Vec3::Z));
    assert_eq!(s10.mirror, Vec3::splat(0.2));
    assert_eq!(s10.shininess, 64.0);
}

const INSTANCED: &str = r#"
[[material]]
name = "red"
diffuse = [0.8, 0.1, 0.1]

[[quad]]
corner = [-10, 0, -10]
u = [20, 0, 0]
v = [0, 0, 20]

[[mesh]]
shape = "torus"
name = "ring"
material = "red"
rotate = [90, 0, 0]

[[instance]]
mesh = "ring"
translate = [-3, 1, 0]

[[instance]]
mesh = "ring"
scale = 0.5
rotate = [0, 45, 0]
translate = [0, 1, 0]

[[instance]]
mesh = "ring"
translate = [3, 1, 0]
keyframes = [ { time = 0 }, { time = 2, translate = [3, 5, 0] } ]
"#;

#[test]
fn scene_file_instances_place_a_named_mesh_from_one_tree() {
    use arbor_bvh::{AccelKind, BuildOptions, Layout, Query, Ray};
    let scene = Scene::from_toml(INSTANCED, std::path::Path::new("instanced.toml")).unwrap();
    let g = &scene.geometry;
    // The quad stays loose; the torus is drawn only where the instances place it.
    assert_eq!(g.triangles.len(), 2);
    assert_eq!(g.instances.instances().len(), 3);
    assert_eq!(g.instances.bottom_levels().len(), 1);
    let ring = g.instances.bottom_levels()[0].prims.len();
    assert_eq!(scene.instance_materials[0], vec![1; ring]);
    // The same picture flattened: as many triangles as placed, the ring's material on each.
    let flat = scene.flattened();
    assert_eq!(flat.geometry.triangles.len(), 2 + 3 * ring);
    assert_eq!(flat.material_of.len(), flat.geometry.triangles.len());
    assert_eq!(flat.material_of[2], 1);
    let tree = g
        .build_accel(AccelKind::Bvh, &BuildOptions::default(), Layout::default())
        .unwrap();
    let flat_tree = flat
        .geometry
        .build_accel(AccelKind::Bvh, &BuildOptions::default(), Layout::default())
        .unwrap();
    let index = g.flat_index();
    let mut hits = 0;
    for i in 0..400 {
        let x = -5.0 + 10.0 * (i % 20) as f32 / 19.0;
        let y = 3.0 * (i / 20) as f32 / 19.0;
        let ray = Ray::new(Vec3::new(x, y, 8.0), Vec3::new(0.01, -0.02, -1.0));
        let a = tree.closest_hit(g, &ray);
        let b = flat_tree.closest_hit(&flat.geometry, &ray);
        assert_eq!(a.is_some(), b.is_some(), "{ray:?}");
        if let (Some(a), Some(b)) = (a, b) {
            assert!((a.t - b.t).abs() <= 1e-4 * a.t.max(1.0), "{a:?} {b:?}");
            hits += (a.instance != arbor_bvh::Hit::NO_INSTANCE) as usize;
            if a.t == b.t {
                assert_eq!(index(&a), b.prim);
            }
        }
    }
    assert!(hits > 20, "only {hits} rays hit an instance");
    // The keyed instance rises over two seconds; the others stay.
    let later = scene.at_time(1.0).unwrap();
    let moved: Vec<_> = later
        .geometry
        .instances
        .instances()
        .iter()
        .map(|i| i.transform.translation.y)
        .collect();
    assert_eq!(moved, vec![1.0, 1.0, 3.0]);
}

#[test]
fn bad_instances_in_a_scene_file_name_the_line() {
    let cases = [
        ("[[instance]]\nmesh = \"nope\"\n", 1, "unknown mesh `nope`"),
        (
            "[[mesh]]\nshape = \"torus\"\nname = \"a\"\n\n[[mesh]]\nshape = \"sphere\"\nname = \"a\"\n",
            5,
            "defined twice",
        ),
        (
            "[[mesh]]\nshape = \"torus\"\nname = \"a\"\n\n[[instance]]\nmesh = \"a\"\nscale = 0\n",
            5,
            "scale must not be zero",
        ),
        (
            "[[mesh]]\nshape = \"torus\"\nname = \"a\"\n\n[[instance]]\nmesh = \"a\"\nkeyframes = [{ time = 1 }, { time = 0 }]\n",
            5,
            "must increase",
        ),
        (
            "[[mesh]]\nshape = \"torus\"\nname = \"a\"\n\n[[instance]]\nmesh = \"a\"\ntranslate = [1, nan, 0]\n",
            5,
            "NaN",
        ),
    ];
    for (text, line, what) in cases {
        let e = Scene::from_toml(text, std::path::Path::new("bad.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(&format!("bad.toml:{line}:")), "{e}");
        assert!(e.contains(what), "{e}");
    }
}

/// The builders read a primitive's box and centroid through `bounds_and_centroid`, which the
/// scene overrides to take a triangle's box once: it must give exactly the two on their own,
/// for triangles (degenerate and non-finite ones too) and spheres alike.
#[test]
fn a_primitives_box_and_centroid_together_are_the_two_apart() {
    let t = |a: [f32; 3], b: [f32; 3], c: [f32; 3]| Triangle::new(a.into(), b.into(), c.into());
    let geometry = SceneGeometry::new(
        vec![
            t([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 3.0]),
            t([-1e38, 3e38, 0.5], [3e38, -3e38, 1.0], [0.0, 0.0, 0.0]),
            t([1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]),
            t([f32::NAN, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ],
        vec![Sphere::new(Vec3::new(5.0, -2.0, 1.0), 0.5)],
    );
    let bits = |(b, c): (Aabb, Vec3)| [b.min, b.max, c].map(|v| v.to_array().map(f32::to_bits));
    for i in 0..geometry.len() {
        assert_eq!(
            bits(geometry.bounds_and_centroid(i)),
            bits((geometry.bounds(i), geometry.centroid(i))),
            "primitive {i}"
        );
    }
}
