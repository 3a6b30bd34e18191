use std::io::Write;
use std::path::PathBuf;

use super::*;

/// A file in a fresh temporary directory, removed at the end of the test run's process.
fn temp_file(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("arbor-scene-{}-{}", std::process::id(), name));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::File::create(&p)
        .unwrap()
        .write_all(text.as_bytes())
        .unwrap();
    p
}

fn err_of(spec: &std::path::Path) -> String {
    Scene::load(spec.to_str().unwrap()).unwrap_err().to_string()
}

#[test]
fn obj_polygons_are_fanned_in_file_order() {
    let p = temp_file(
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
    let p = temp_file(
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
    let p = temp_file("bad.obj", "# c\nv 0 0 0\nv 1 0 zero\nv 0 1 0\nf 1 2 3\n");
    let e = err_of(&p);
    assert!(e.contains("bad.obj:3:"), "{e}");
    let p = temp_file("badface.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n");
    let e = err_of(&p);
    assert!(e.contains("badface.obj:4:"), "{e}");
}

#[test]
fn truncated_obj_names_the_last_line() {
    // Cut in the middle of a vertex record, no final newline.
    let p = temp_file("cut.obj", "v 0 0 0\nv 1 0 0\nv 0 1");
    let e = err_of(&p);
    assert!(e.contains("cut.obj:3:"), "{e}");
}

#[test]
fn out_of_range_index_names_the_face_line() {
    let p = temp_file(
        "range.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\nv 2 2 2\n",
    );
    let e = err_of(&p);
    assert!(e.contains("range.obj:5:") && e.contains("vertex 9"), "{e}");
    let p = temp_file("zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
    assert!(err_of(&p).contains("zero.obj:4:"));
    let p = temp_file("neg.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n");
    assert!(err_of(&p).contains("neg.obj:4:"));
}

#[test]
fn non_finite_coordinates_name_the_line() {
    let p = temp_file("nan.obj", "v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n");
    let e = err_of(&p);
    assert!(e.contains("nan.obj:3:") && e.contains("NaN"), "{e}");
    let p = temp_file("inf.obj", "v 0 0 0\nv 1e39 0 0\nv 0 1 0\nf 1 2 3\n");
    assert!(err_of(&p).contains("inf.obj:2:"));
}

#[test]
fn missing_empty_and_unknown_scenes_are_errors() {
    let e = Scene::load("/nonexistent/thing.obj")
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/thing.obj"), "{e}");
    let p = temp_file("empty.obj", "# nothing here\nv 0 0 0\n");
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
    let p = temp_file(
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
    let p = temp_file(
        "degen.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\nf 1 2 4\n",
    );
    let s = Scene::load(p.to_str().unwrap()).unwrap();
    assert_eq!(s.geometry.triangles.len(), 3);
    assert_eq!(s.geometry.degenerate_triangles(), 2);
}

#[test]
fn scene_file_errors_name_the_line() {
    let p = temp_file(
        "syntax.toml",
        "[camera]\nposition = [0, 0, 5]\nfov = = 3\nlook_at = [0, 0, 0]\n",
    );
    assert!(err_of(&p).contains("syntax.toml:3:"), "{}", err_of(&p));
    let p = temp_file(
        "mat.toml",
        "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n\n[[sphere]]\ncenter = [1, 0, 0]\nradius = 1\nmaterial = \"nope\"\n",
    );
    let e = err_of(&p);
    assert!(
        e.contains("mat.toml:5:") && e.contains("unknown material `nope`"),
        "{e}"
    );
    let p = temp_file(
        "radius.toml",
        "[[sphere]]\ncenter = [0, 0, 0]\nradius = -1\n",
    );
    assert!(err_of(&p).contains("radius.toml:1:"));
    let p = temp_file(
        "nanq.toml",
        "[[quad]]\ncorner = [0, nan, 0]\nu = [1, 0, 0]\nv = [0, 1, 0]\n",
    );
    assert!(err_of(&p).contains("NaN"));
    let p = temp_file(
        "field.toml",
        "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\ncolour = 3\n",
    );
    assert!(err_of(&p).contains("field.toml:4:"), "{}", err_of(&p));
    let p = temp_file(
        "cam.toml",
        "[camera]\nposition = [0, 0, 0]\nlook_at = [0, 0, 0]\n[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n",
    );
    assert!(err_of(&p).contains("coincide"));
}

#[test]
fn scene_file_meshes_are_relative_to_the_file() {
    let obj = temp_file("mesh-rel.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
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
