//! Built-in scenes: `default`, `seed` (the reference tracer's scene) and procedural
//! generators for scale.

use std::path::Path;

use arbor_bvh::{Sphere, Triangle, Vec3};

use super::{Scene, SceneError, SceneGeometry};
use crate::Material;
use arbor_bvh::SplitMix64;

const DEFAULT_SCENE: &str = include_str!("default.toml");
/// The reference tracer's own scene (`../shared/seed-scene/` in the project's workspace).
const SEED_SCENE: &str = include_str!("seed.toml");

/// The seed of the procedural scenes: the same `soup:N` everywhere.
const SEED: u64 = 0xA5B0_5EED;

/// The most primitives a procedural scene may ask for unless `ARBOR_MAX_PRIMITIVES` says
/// otherwise: 50 million triangles take about 3.6 GB with their tree, which fits the machines
/// this runs on; far more fails in the allocator with an abort, not an error.
const MAX_BUILTIN_PRIMITIVES: usize = 50_000_000;

/// The most copies `instances:N` may place: 144 bytes an instance and its share of the top
/// level, so 10 million take under 3 GB.
const MAX_INSTANCES: usize = 10_000_000;

fn max_builtin_primitives() -> usize {
    std::env::var("ARBOR_MAX_PRIMITIVES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(MAX_BUILTIN_PRIMITIVES)
}

/// The built-in scene `spec` names, `None` when it names none.
pub(crate) fn load(spec: &str) -> Result<Option<Scene>, SceneError> {
    for (name, text) in [("default", DEFAULT_SCENE), ("seed", SEED_SCENE)] {
        if spec == name {
            let path = format!("<built-in {name}>");
            return super::file::parse(text, Path::new(&path), name).map(Some);
        }
    }
    let Some((kind, n)) = spec.split_once(':') else {
        return Ok(None);
    };
    if kind == "instances" {
        let (count, file) = match n.split_once(':') {
            Some((count, file)) => (count, Some(file)),
            None => (n, None),
        };
        let n: usize = count.parse().map_err(|_| SceneError::BadBuiltin {
            spec: spec.to_string(),
            message: format!("`{count}` is not a count of instances"),
        })?;
        if n == 0 {
            return Err(SceneError::Empty(spec.to_string()));
        }
        if file == Some("") {
            return Err(SceneError::BadBuiltin {
                spec: spec.to_string(),
                message: "give an OBJ file after the second colon (instances:N:FILE.obj), \
                          or none (instances:N, a torus)"
                    .into(),
            });
        }
        if n > MAX_INSTANCES {
            return Err(SceneError::BadBuiltin {
                spec: spec.to_string(),
                message: format!("{n} instances; the most is {MAX_INSTANCES}"),
            });
        }
        return super::instanced::scattered(spec, n, file).map(Some);
    }
    if kind != "soup" && kind != "spheres" {
        return Ok(None);
    }
    let n: usize = n.parse().map_err(|_| SceneError::BadBuiltin {
        spec: spec.to_string(),
        message: format!("`{n}` is not a count"),
    })?;
    if n == 0 {
        return Err(SceneError::Empty(spec.to_string()));
    }
    let limit = max_builtin_primitives();
    if n > limit {
        return Err(SceneError::BadBuiltin {
            spec: spec.to_string(),
            message: format!(
                "{n} primitives would take about {} GB; the limit is {limit} \
                 (set ARBOR_MAX_PRIMITIVES to raise it)",
                (n as u64 * 72) / 1_000_000_000
            ),
        });
    }
    let geometry = if kind == "soup" { soup(n) } else { spheres(n) };
    let material = vec![1; n];
    let materials = vec![
        Material::default(),
        Material::matte("soup", Vec3::new(0.75, 0.6, 0.45)),
    ];
    Ok(Some(Scene::lit_by_default(
        spec.to_string(),
        geometry,
        material,
        materials,
        Vec::new(),
    )))
}

/// `n` random small triangles in the unit cube, each about as large as the spacing between
/// their centres.
pub fn soup(n: usize) -> SceneGeometry {
    let mut r = SplitMix64::new(SEED);
    let size = 1.5 / (n as f32).cbrt();
    let mut v = || Vec3::new(r.next_f32(), r.next_f32(), r.next_f32());
    let triangles = (0..n)
        .map(|_| {
            let c = v();
            let (a, b) = ((v() - 0.5) * size, (v() - 0.5) * size);
            Triangle::new(c, c + a, c + b)
        })
        .collect();
    SceneGeometry::new(triangles, Vec::new())
}

/// `n` random spheres in the unit cube.
pub fn spheres(n: usize) -> SceneGeometry {
    let mut r = SplitMix64::new(SEED);
    let size = 0.5 / (n as f32).cbrt();
    let spheres = (0..n)
        .map(|_| {
            let c = Vec3::new(r.next_f32(), r.next_f32(), r.next_f32());
            Sphere::new(c, size * (0.25 + r.next_f32()))
        })
        .collect();
    SceneGeometry::new(Vec::new(), spheres)
}
