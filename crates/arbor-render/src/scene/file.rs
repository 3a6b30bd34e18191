//! The TOML scene file. Every section is optional except some geometry:
//!
//! ```toml
//! [camera]                       # default: framed like the benchmark's primary workload
//! position = [0, 1, 4]
//! look_at = [0, 1, 0]
//! up = [0, 1, 0]                 # default +y
//! fov = 45                       # vertical, degrees
//!
//! [render]                       # defaults for `arbor render`; the command line overrides
//! width = 640
//! height = 480
//! spp = 16
//! max_depth = 6
//! background = [0.05, 0.05, 0.08]
//! ambient = [0.05, 0.05, 0.05]
//! encoding = "srgb"              # or "linear": 8-bit output writes clamped radiance as is
//!
//! [[material]]
//! name = "red"
//! diffuse = [0.7, 0.1, 0.1]      # also: mirror = [r, g, b], ior = 1.5 (glass),
//!                                #       transmission = [r, g, b], emission = [r, g, b],
//!                                #       specular = [r, g, b], shininess = 64 (Phong),
//!                                #       ambient = [r, g, b] (default: the diffuse colour),
//!                                #       shadows = false (shadow rays pass through it)
//! [[sphere]]
//! center = [0, 1, 0]
//! radius = 0.5
//! material = "red"               # default: the built-in grey "default"
//!
//! [[quad]]                       # the parallelogram corner + s u + t v, two triangles
//! corner = [-1, 0, -1]
//! u = [2, 0, 0]
//! v = [0, 0, 2]
//!
//! [[mesh]]
//! file = "bunny.obj"             # relative to this file; or shape = "torus" | "sphere"
//! material = "red"               # default: the OBJ's own materials
//! scale = 1.0                    # or [x, y, z]
//! rotate = [0, 90, 0]            # degrees about x, then y, then z
//! translate = [0, 0, 0]
//! name = "bunny"                 # optional: a mesh that [[instance]]s name is drawn only
//!                                #   where they place it, from one tree of its own
//!
//! [[instance]]                   # a copy of a named mesh (after the mesh's own transform)
//! mesh = "bunny"
//! scale = 0.5                    # or [x, y, z]; then rotate, then translate, as for a mesh
//! rotate = [0, 45, 0]
//! translate = [2, 0, 0]
//! keyframes = [                  # optional: where it is at times (seconds), linearly
//!   { time = 0, translate = [2, 0, 0] },          #   between them (for render --frames);
//!   { time = 2, translate = [2, 1, 0], rotate = [0, 90, 0] },  # a key's own scale, rotate
//! ]                              #   and translate default to the instance's
//!
//! [[light]]
//! type = "point"                 # position; attenuation = [constant, linear, quadratic]
//!                                #   (default: 1 / d^2)
//! # type = "directional"         # direction
//! # type = "area"                # corner, u, v, samples (per side, default 4)
//! # type = "disk"                # center (or centre), normal, radius, samples (in all,
//!                                #   default 16); with attenuation, its samples are point
//!                                #   lights sharing the intensity (the reference tracer's
//!                                #   disk), without, it is a lamp of that radiance
//! position = [0, 3, 0]
//! color = [1, 1, 1]
//! intensity = 10
//! ```

use std::collections::HashMap;
use std::path::Path;

use arbor_bvh::{Sphere, Triangle, Vec3};

use serde::Deserialize;
use toml::Spanned;

use super::error::line_of;
use super::{Mesh, Scene, SceneError, SceneGeometry, Transform};
use crate::light::{Attenuation, DiskEmission};
use crate::{Camera, Light, Material, RenderSettings};

type V3 = [f32; 3];

/// The most samples a side of an area light's grid may have: 256 x 256 = 65536 shadow rays
/// a shading point, as many as a disk light may have; more would stall every pixel.
const MAX_AREA_SAMPLES: u32 = 256;
const MAX_DISK_SAMPLES: u32 = MAX_AREA_SAMPLES * MAX_AREA_SAMPLES;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    camera: Option<Spanned<CameraDef>>,
    render: Option<RenderDef>,
    #[serde(default)]
    material: Vec<Spanned<MaterialDef>>,
    #[serde(default)]
    sphere: Vec<Spanned<SphereDef>>,
    #[serde(default)]
    quad: Vec<Spanned<QuadDef>>,
    #[serde(default)]
    mesh: Vec<Spanned<MeshDef>>,
    #[serde(default)]
    light: Vec<Spanned<LightDef>>,
    #[serde(default)]
    instance: Vec<Spanned<InstanceDef>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct InstanceDef {
    mesh: String,
    scale: Option<Scale>,
    rotate: Option<V3>,
    translate: Option<V3>,
    keyframes: Option<Vec<KeyDef>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct KeyDef {
    time: f32,
    scale: Option<Scale>,
    rotate: Option<V3>,
    translate: Option<V3>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraDef {
    position: V3,
    look_at: V3,
    up: Option<V3>,
    fov: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RenderDef {
    width: Option<u32>,
    height: Option<u32>,
    spp: Option<u32>,
    max_depth: Option<u32>,
    background: Option<V3>,
    ambient: Option<V3>,
    encoding: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MaterialDef {
    name: String,
    diffuse: Option<V3>,
    mirror: Option<V3>,
    ior: Option<f32>,
    transmission: Option<V3>,
    emission: Option<V3>,
    specular: Option<V3>,
    shininess: Option<f32>,
    ambient: Option<V3>,
    shadows: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SphereDef {
    center: V3,
    radius: f32,
    material: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct QuadDef {
    corner: V3,
    u: V3,
    v: V3,
    material: Option<String>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(untagged)]
enum Scale {
    Uniform(f32),
    Axes(V3),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MeshDef {
    name: Option<String>,
    file: Option<String>,
    shape: Option<String>,
    material: Option<String>,
    scale: Option<Scale>,
    rotate: Option<V3>,
    translate: Option<V3>,
}

#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
enum LightDef {
    Point {
        position: V3,
        color: Option<V3>,
        intensity: Option<f32>,
        attenuation: Option<V3>,
    },
    Directional {
        direction: V3,
        color: Option<V3>,
        intensity: Option<f32>,
    },
    Area {
        corner: V3,
        u: V3,
        v: V3,
        color: Option<V3>,
        intensity: Option<f32>,
        samples: Option<u32>,
    },
    Disk {
        #[serde(alias = "centre")]
        center: V3,
        normal: V3,
        radius: f32,
        color: Option<V3>,
        intensity: Option<f32>,
        samples: Option<u32>,
        attenuation: Option<V3>,
    },
}

/// Load a scene file from disk.
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    let mut text = String::new();
    std::io::Read::read_to_string(&mut super::error::open_regular(path)?, &mut text).map_err(
        |error| SceneError::Io {
            path: path.to_path_buf(),
            error,
        },
    )?;
    parse_as_file(&text, path)
}

/// Parse scene-file text as the file at `path`, named by its stem.
pub(crate) fn parse_as_file(text: &str, path: &Path) -> Result<Scene, SceneError> {
    let name = path
        .file_stem()
        .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned());
    parse(text, path, &name)
}

/// Parse scene-file text; `path` names it in errors and anchors relative mesh paths.
pub(crate) fn parse(text: &str, path: &Path, name: &str) -> Result<Scene, SceneError> {
    let file: SceneFile = toml::from_str(text).map_err(|e| {
        let line = e.span().map_or(1, |s| line_of(text, s.start));
        SceneError::syntax(path, line, e.message().to_string())
    })?;
    Builder {
        text,
        path,
        materials: vec![Material::default()],
        by_name: HashMap::from([("default".to_string(), 0)]),
        geometry: SceneGeometry::default(),
        tri_material: Vec::new(),
        sphere_material: Vec::new(),
        meshes: Vec::new(),
        warnings: Vec::new(),
        instanced: Vec::new(),
        mesh_names: HashMap::new(),
    }
    .build(file, name)
}

struct Builder<'a> {
    text: &'a str,
    path: &'a Path,
    materials: Vec<Material>,
    by_name: HashMap<String, u32>,
    geometry: SceneGeometry,
    tri_material: Vec<u32>,
    sphere_material: Vec<u32>,
    meshes: Vec<Mesh>,
    warnings: Vec<String>,
    /// The meshes that instances place, in their own space.
    instanced: Vec<super::InstancedMesh>,
    /// Every named mesh: its index in `instanced` when instances place it, else `None`.
    mesh_names: HashMap<String, Option<u32>>,
}

impl Builder<'_> {
    fn err<T>(
        &self,
        span: std::ops::Range<usize>,
        message: impl Into<String>,
    ) -> Result<T, SceneError> {
        Err(SceneError::syntax(
            self.path,
            line_of(self.text, span.start),
            message,
        ))
    }

    /// A vector that must be finite.
    fn v3(&self, span: &std::ops::Range<usize>, what: &str, v: V3) -> Result<Vec3, SceneError> {
        let v = Vec3::from_array(v);
        if v.is_finite() {
            Ok(v)
        } else {
            self.err(
                span.clone(),
                format!("{what} has a NaN or infinite component"),
            )
        }
    }

    fn material(
        &self,
        span: &std::ops::Range<usize>,
        name: &Option<String>,
    ) -> Result<u32, SceneError> {
        match name {
            None => Ok(0),
            Some(n) => match self.by_name.get(n) {
                Some(&i) => Ok(i),
                None => self.err(span.clone(), format!("unknown material `{n}`")),
            },
        }
    }

    fn build(mut self, file: SceneFile, name: &str) -> Result<Scene, SceneError> {
        for m in &file.material {
            let (span, d) = (m.span(), m.get_ref());
            if self.by_name.contains_key(&d.name) {
                return self.err(span, format!("material `{}` is defined twice", d.name));
            }
            let opt = |v: Option<V3>, what: &str, default: Vec3| {
                v.map_or(Ok(default), |v| self.v3(&span, what, v))
            };
            let mut mat = Material::matte(&d.name, opt(d.diffuse, "diffuse", Vec3::splat(0.7))?);
            mat.mirror = opt(d.mirror, "mirror", Vec3::ZERO)?;
            mat.transmission = opt(d.transmission, "transmission", Vec3::ONE)?;
            mat.emission = opt(d.emission, "emission", Vec3::ZERO)?;
            mat.specular = opt(d.specular, "specular", Vec3::ZERO)?;
            mat.ambient = d
                .ambient
                .map(|a| self.v3(&span, "ambient", a))
                .transpose()?;
            mat.casts_shadows = d.shadows.unwrap_or(true);
            if let Some(n) = d.shininess {
                if !(n.is_finite() && n >= 0.0) {
                    return self.err(span, format!("shininess {n} must be a non-negative number"));
                }
                mat.shininess = n;
            }
            if let Some(ior) = d.ior {
                if !(ior.is_finite() && ior > 0.0) {
                    return self.err(span, format!("ior {ior} must be a positive number"));
                }
                mat.ior = Some(ior);
                if d.diffuse.is_none() {
                    mat.diffuse = Vec3::ZERO;
                }
            }
            self.by_name
                .insert(d.name.clone(), self.materials.len() as u32);
            self.materials.push(mat);
        }
        for s in &file.sphere {
            let (span, d) = (s.span(), s.get_ref());
            let center = self.v3(&span, "center", d.center)?;
            if !(d.radius.is_finite() && d.radius > 0.0) {
                return self.err(
                    span,
                    format!("sphere radius {} must be a positive number", d.radius),
                );
            }
            let m = self.material(&span, &d.material)?;
            self.geometry.spheres.push(Sphere::new(center, d.radius));
            self.sphere_material.push(m);
        }
        for q in &file.quad {
            let (span, d) = (q.span(), q.get_ref());
            let c = self.v3(&span, "corner", d.corner)?;
            let u = self.v3(&span, "u", d.u)?;
            let v = self.v3(&span, "v", d.v)?;
            if u.cross(v) == Vec3::ZERO {
                return self.err(
                    span,
                    "quad edges u and v are parallel or zero: it has no area",
                );
            }
            let m = self.material(&span, &d.material)?;
            self.push_triangles(quad(c, u, v).to_vec(), m);
        }
        let placed: std::collections::HashSet<&str> = file
            .instance
            .iter()
            .map(|i| i.get_ref().mesh.as_str())
            .collect();
        for mesh in &file.mesh {
            self.mesh(mesh.span(), mesh.get_ref(), &placed)?;
        }
        let animation = self.instances(&file.instance)?;
        let mut lights = Vec::new();
        for l in &file.light {
            lights.push(self.light(l.span(), l.get_ref())?);
        }
        let mut settings = RenderSettings::default();
        if let Some(r) = &file.render {
            let s = &mut settings;
            s.width = r.width.unwrap_or(s.width);
            s.height = r.height.unwrap_or(s.height);
            s.spp = r.spp.unwrap_or(s.spp);
            s.max_depth = r.max_depth.unwrap_or(s.max_depth);
            let whole = 0..0;
            if let Some(b) = r.background {
                s.background = self.v3(&whole, "render.background", b)?;
            }
            if let Some(a) = r.ambient {
                s.ambient = self.v3(&whole, "render.ambient", a)?;
            }
            if let Some(e) = &r.encoding {
                s.encoding = match e.get_ref().parse() {
                    Ok(e) => e,
                    Err(message) => return self.err(e.span(), message),
                };
            }
        }
        let camera = match &file.camera {
            Some(c) => {
                let (span, d) = (c.span(), c.get_ref());
                let cam = Camera {
                    position: self.v3(&span, "camera position", d.position)?,
                    look_at: self.v3(&span, "camera look_at", d.look_at)?,
                    up: self.v3(&span, "camera up", d.up.unwrap_or([0.0, 1.0, 0.0]))?,
                    fov: d.fov.unwrap_or(45.0),
                };
                if let Err(e) = cam.check() {
                    return Err(SceneError::syntax(
                        self.path,
                        line_of(self.text, span.start),
                        e,
                    ));
                }
                cam
            }
            None => Camera::framing(&self.geometry.scene_bounds()),
        };
        let mut material_of = self.tri_material;
        material_of.extend(self.sphere_material);
        let instance_materials = self.instanced.into_iter().map(|m| m.materials).collect();
        Ok(Scene {
            name: name.to_string(),
            geometry: self.geometry,
            meshes: self.meshes,
            material_of,
            instance_materials,
            materials: self.materials,
            lights,
            headlight: None,
            camera,
            settings,
            warnings: self.warnings,
            animation,
        })
    }

    fn push_triangles(&mut self, tris: Vec<Triangle>, material: u32) {
        self.tri_material
            .extend(std::iter::repeat_n(material, tris.len()));
        self.geometry.triangles.extend(tris);
    }

    /// Scale, rotation and translation as given, checked finite.
    fn transform(
        &self,
        span: &std::ops::Range<usize>,
        scale: Option<Scale>,
        rotate: Option<V3>,
        translate: Option<V3>,
        default: Transform,
    ) -> Result<Transform, SceneError> {
        let scale = match scale {
            None => default.scale,
            Some(Scale::Uniform(s)) => Vec3::splat(s),
            Some(Scale::Axes(a)) => Vec3::from_array(a),
        };
        Ok(Transform {
            scale: self.v3(span, "scale", scale.to_array())?,
            rotate: rotate.map_or(Ok(default.rotate), |r| self.v3(span, "rotate", r))?,
            translate: translate
                .map_or(Ok(default.translate), |t| self.v3(span, "translate", t))?,
        })
    }

    /// The `[[instance]]`s: each placed mesh gets its tree, each instance its transform and
    /// any track; returns the animation when some instance has keyframes.
    fn instances(
        &mut self,
        defs: &[Spanned<InstanceDef>],
    ) -> Result<Option<super::Animation>, SceneError> {
        if defs.is_empty() {
            return Ok(None);
        }
        let mut placements = Vec::with_capacity(defs.len());
        let mut tracks = Vec::with_capacity(defs.len());
        for def in defs {
            let (span, d) = (def.span(), def.get_ref());
            let Some(&Some(mesh)) = self.mesh_names.get(&d.mesh) else {
                return self.err(
                    span,
                    format!(
                        "unknown mesh `{}`: an instance names a [[mesh]] by its `name`",
                        d.mesh
                    ),
                );
            };
            let t = self.transform(&span, d.scale, d.rotate, d.translate, Transform::IDENTITY)?;
            if t.scale.x * t.scale.y * t.scale.z == 0.0 {
                return self.err(span, "an instance's scale must not be zero");
            }
            placements.push((mesh, t));
            tracks.push(match &d.keyframes {
                None => None,
                Some(keys) => {
                    let keys = keys
                        .iter()
                        .map(|k| {
                            let kt = self.transform(&span, k.scale, k.rotate, k.translate, t)?;
                            Ok((k.time, kt))
                        })
                        .collect::<Result<Vec<_>, SceneError>>()?;
                    match super::Track::new(keys) {
                        Ok(track) => Some(track),
                        Err(e) => return self.err(span, e),
                    }
                }
            });
        }
        self.geometry.instances = super::instances_of(
            &self.instanced,
            &placements,
            arbor_bvh::AccelKind::Bvh,
            &arbor_bvh::BuildOptions::default(),
        )
        .map_err(|e| SceneError::invalid(self.path, format!("cannot place the instances: {e}")))?;
        Ok(tracks
            .iter()
            .any(Option::is_some)
            .then(|| super::Animation {
                tracks,
                ..Default::default()
            }))
    }

    fn mesh(
        &mut self,
        span: std::ops::Range<usize>,
        d: &MeshDef,
        placed: &std::collections::HashSet<&str>,
    ) -> Result<(), SceneError> {
        let override_material = match &d.material {
            Some(_) => Some(self.material(&span, &d.material)?),
            None => None,
        };
        let (tris, mats): (Vec<Triangle>, Vec<u32>) = match (&d.file, &d.shape) {
            (Some(f), None) => {
                let full = self.path.parent().unwrap_or(Path::new(".")).join(f);
                let obj = super::load_obj(&full)?;
                self.warnings.extend(obj.warnings);
                // The OBJ's own materials follow ours; its index 0 is our default.
                let offset = self.materials.len() as u32 - 1;
                self.materials.extend(obj.materials.into_iter().skip(1));
                let mats = obj
                    .material
                    .iter()
                    .map(|&m| if m == 0 { 0 } else { m + offset })
                    .collect();
                (obj.triangles, mats)
            }
            (None, Some(s)) => {
                let tris = match s.as_str() {
                    "torus" => super::torus(1.0, 0.35, 48, 24),
                    "sphere" => super::uv_sphere(1.0, 24, 48),
                    other => {
                        return self.err(
                            span,
                            format!("unknown shape `{other}`; known: torus, sphere"),
                        )
                    }
                };
                let n = tris.len();
                (tris, vec![0; n])
            }
            _ => return self.err(span, "a mesh needs exactly one of `file` and `shape`"),
        };
        let transform =
            self.transform(&span, d.scale, d.rotate, d.translate, Transform::IDENTITY)?;
        let xf = transform.point_map();
        let tris: Vec<Triangle> = tris
            .iter()
            .map(|tri| Triangle { v: tri.v.map(&xf) })
            .collect();
        let mats = match override_material {
            Some(m) => vec![m; tris.len()],
            None => mats,
        };
        if let Some(name) = &d.name {
            if self.mesh_names.contains_key(name) {
                return self.err(span, format!("mesh `{name}` is defined twice"));
            }
            if placed.contains(name.as_str()) {
                self.mesh_names
                    .insert(name.clone(), Some(self.instanced.len() as u32));
                self.instanced.push(super::InstancedMesh {
                    source: d.file.clone().unwrap_or_else(|| format!("shape {name}")),
                    mesh: arbor_bvh::TriangleMesh::new(tris),
                    materials: mats,
                });
                return Ok(());
            }
            self.mesh_names.insert(name.clone(), None);
        }
        let first = self.geometry.triangles.len();
        self.meshes.push(Mesh {
            source: d
                .file
                .clone()
                .or_else(|| d.shape.as_ref().map(|s| format!("shape {s}")))
                .unwrap_or_default(),
            transform,
            triangles: first..first + tris.len(),
        });
        self.tri_material.extend(mats);
        self.geometry.triangles.extend(tris);
        Ok(())
    }

    fn light(&self, span: std::ops::Range<usize>, d: &LightDef) -> Result<Light, SceneError> {
        let power = |color: Option<V3>, intensity: Option<f32>| -> Result<Vec3, SceneError> {
            let c = self.v3(&span, "color", color.unwrap_or([1.0; 3]))?;
            let i = intensity.unwrap_or(1.0);
            if !(i.is_finite() && i >= 0.0) {
                return self.err(
                    span.clone(),
                    format!("light intensity {i} must be a non-negative number"),
                );
            }
            Ok(c * i)
        };
        Ok(match d {
            LightDef::Point {
                position,
                color,
                intensity,
                attenuation,
            } => Light::Point {
                position: self.v3(&span, "position", *position)?,
                intensity: power(*color, *intensity)?,
                attenuation: attenuation
                    .map(|a| self.attenuation(&span, a))
                    .transpose()?,
            },
            LightDef::Directional {
                direction,
                color,
                intensity,
            } => {
                let dir = self.v3(&span, "direction", *direction)?;
                if dir == Vec3::ZERO {
                    return self.err(span, "directional light has a zero direction");
                }
                Light::Directional {
                    direction: dir.normalize(),
                    radiance: power(*color, *intensity)?,
                }
            }
            LightDef::Area {
                corner,
                u,
                v,
                color,
                intensity,
                samples,
            } => {
                let (u, v) = (self.v3(&span, "u", *u)?, self.v3(&span, "v", *v)?);
                if u.cross(v) == Vec3::ZERO {
                    return self.err(span, "area light edges u and v are parallel or zero");
                }
                let samples = samples.unwrap_or(4);
                if samples == 0 || samples > MAX_AREA_SAMPLES {
                    return self.err(
                        span,
                        format!(
                            "area light samples {samples} must be from 1 to {MAX_AREA_SAMPLES} \
                             (a side of the grid: {MAX_AREA_SAMPLES} gives {} shadow rays a point)",
                            MAX_AREA_SAMPLES * MAX_AREA_SAMPLES
                        ),
                    );
                }
                Light::Area {
                    corner: self.v3(&span, "corner", *corner)?,
                    u,
                    v,
                    radiance: power(*color, *intensity)?,
                    samples,
                }
            }
            LightDef::Disk {
                center,
                normal,
                radius,
                color,
                intensity,
                samples,
                attenuation,
            } => {
                let normal = self.v3(&span, "normal", *normal)?;
                if normal == Vec3::ZERO {
                    return self.err(span, "disk light has a zero normal");
                }
                if !(radius.is_finite() && *radius > 0.0) {
                    return self.err(
                        span,
                        format!("disk light radius {radius} must be a positive number"),
                    );
                }
                let samples = samples.unwrap_or(16);
                if samples == 0 || samples > MAX_DISK_SAMPLES {
                    return self.err(
                        span,
                        format!(
                            "disk light samples {samples} must be from 1 to {MAX_DISK_SAMPLES}"
                        ),
                    );
                }
                let power = power(*color, *intensity)?;
                Light::Disk {
                    center: self.v3(&span, "center", *center)?,
                    normal: normal.normalize(),
                    radius: *radius,
                    emission: match attenuation {
                        None => DiskEmission::Radiance(power),
                        Some(a) => DiskEmission::Points {
                            intensity: power,
                            attenuation: self.attenuation(&span, *a)?,
                        },
                    },
                    samples,
                }
            }
        })
    }

    fn attenuation(
        &self,
        span: &std::ops::Range<usize>,
        [constant, linear, quadratic]: V3,
    ) -> Result<Attenuation, SceneError> {
        let a = Attenuation {
            constant,
            linear,
            quadratic,
        };
        match a.check() {
            Ok(()) => Ok(a),
            Err(message) => self.err(span.clone(), message),
        }
    }
}

/// The two triangles of the parallelogram `c + s u + t v`.
pub(crate) fn quad(c: Vec3, u: Vec3, v: Vec3) -> [Triangle; 2] {
    [
        Triangle::new(c, c + u, c + u + v),
        Triangle::new(c, c + u + v, c + v),
    ]
}
