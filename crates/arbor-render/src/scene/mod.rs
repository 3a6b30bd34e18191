//! Scenes: what there is to render or trace, from OBJ files, TOML scene files or built-ins.

mod builtin;
mod error;
mod file;
mod instanced;
mod motion;
mod obj;
mod shapes;

use std::path::Path;

use arbor_bvh::{
    Aabb, Bvh, Hit, Instances, OrderedBvh, Permute, PreparedRay, Primitives, Sphere, Structure,
    Triangle, TriangleMesh, Vec3,
};
use glam::{Mat3, Quat};

pub use error::SceneError;
pub use instanced::{instances_of, InstancedMesh};
pub use motion::{Animation, Track, Wave};
pub use obj::{load_obj, ObjMesh};
pub use shapes::{torus, uv_sphere};

use crate::{Camera, Light, Material};

/// Render settings a scene may suggest; the command line overrides them.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub max_depth: u32,
    pub background: Vec3,
    /// Light every surface receives regardless of shadows, a stand-in for indirect light.
    pub ambient: Vec3,
    /// How radiance becomes 8-bit output.
    pub encoding: crate::Encoding,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            spp: 16,
            max_depth: 6,
            background: Vec3::new(0.05, 0.05, 0.08),
            ambient: Vec3::splat(0.05),
            encoding: crate::Encoding::Srgb,
        }
    }
}

/// Everything to render: geometry (triangles, then spheres, then instances, in one index
/// space), a material per triangle and sphere and per triangle of each instanced mesh, lights
/// and a camera.
#[derive(Clone, Debug)]
pub struct Scene {
    pub name: String,
    pub geometry: SceneGeometry,
    /// The meshes the triangles came from, each with its transform.
    pub meshes: Vec<Mesh>,
    /// The index into [`Scene::materials`] of each primitive (triangles first, then spheres).
    pub material_of: Vec<u32>,
    /// The index into [`Scene::materials`] of each triangle of each instanced mesh (by the
    /// index of its bottom level in [`SceneGeometry::instances`]).
    pub instance_materials: Vec<Vec<u32>>,
    /// The materials, by index; index 0 is the default.
    pub materials: Vec<Material>,
    pub lights: Vec<Light>,
    /// The light that travels with the camera, if the scene has one: the point light beside
    /// the camera that lights an OBJ or a built-in soup.
    pub headlight: Option<usize>,
    pub camera: Camera,
    pub settings: RenderSettings,
    /// Things the user should know that did not stop loading (a missing MTL file, say).
    pub warnings: Vec<String>,
    /// How the scene moves, if it does ([`Scene::at_time`] poses it).
    pub animation: Option<Animation>,
}

/// A mesh as the scene placed it: where its triangles lie in [`SceneGeometry::triangles`]
/// (already moved into the scene by `transform`), and the transform itself, as data.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    /// The file or shape it came from.
    pub source: String,
    pub transform: Transform,
    /// Its triangles' indices in [`SceneGeometry::triangles`].
    pub triangles: std::ops::Range<usize>,
}

/// Scale, then rotate (degrees about x, then y, then z), then translate: the transform of a
/// scene file's `[[mesh]]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    pub scale: Vec3,
    /// Degrees about x, then y, then z.
    pub rotate: Vec3,
    pub translate: Vec3,
}

impl Transform {
    pub const IDENTITY: Transform = Transform {
        scale: Vec3::ONE,
        rotate: Vec3::ZERO,
        translate: Vec3::ZERO,
    };

    /// The rotation as a quaternion.
    pub fn quat(&self) -> Quat {
        let r = self.rotate;
        Quat::from_rotation_z(r.z.to_radians())
            * Quat::from_rotation_y(r.y.to_radians())
            * Quat::from_rotation_x(r.x.to_radians())
    }

    /// The rotation as a matrix.
    pub fn rotation(&self) -> Mat3 {
        Mat3::from_quat(self.quat())
    }

    /// A function that moves points of the mesh into the scene.
    pub fn point_map(&self) -> impl Fn(Vec3) -> Vec3 {
        let (rot, scale, t) = (self.rotation(), self.scale, self.translate);
        move |p| rot * (p * scale) + t
    }
}

/// The primitives of a scene: triangles first (in file order for an OBJ), then spheres, then
/// instances of meshes with trees of their own (a hit on one reports the instance and the
/// mesh's triangle).
#[derive(Clone, Debug, Default)]
pub struct SceneGeometry {
    pub triangles: Vec<Triangle>,
    pub spheres: Vec<Sphere>,
    pub instances: Instances<TriangleMesh>,
}

impl SceneGeometry {
    /// [`arbor_bvh::Accel::build_with_layout`] over this scene's primitives, compiled once
    /// here rather than in every crate that builds one (as
    /// [`TriangleMesh::build_accel`], which says why).
    #[inline(never)]
    pub fn build_accel(
        &self,
        kind: arbor_bvh::AccelKind,
        options: &arbor_bvh::BuildOptions,
        layout: arbor_bvh::Layout,
    ) -> Result<arbor_bvh::Accel<Self>, arbor_bvh::BuildError> {
        arbor_bvh::Accel::build_with_layout(kind, self, options, layout)
    }

    /// [`arbor_bvh::Accel::build_on`] over this scene's primitives, compiled once here.
    #[inline(never)]
    pub fn build_accel_on(
        &self,
        kind: arbor_bvh::AccelKind,
        options: &arbor_bvh::BuildOptions,
        layout: arbor_bvh::Layout,
        isa: arbor_bvh::Isa,
    ) -> Result<arbor_bvh::Accel<Self>, arbor_bvh::BuildError> {
        arbor_bvh::Accel::build_on(kind, self, options, layout, isa)
    }

    /// Loose triangles and spheres, no instances.
    pub fn new(triangles: Vec<Triangle>, spheres: Vec<Sphere>) -> Self {
        Self {
            triangles,
            spheres,
            instances: Instances::default(),
        }
    }

    /// The box around every primitive.
    pub fn scene_bounds(&self) -> Aabb {
        let t = self
            .triangles
            .iter()
            .fold(Aabb::EMPTY, |b, t| b.union(t.bounds()));
        let s = self.spheres.iter().fold(t, |b, s| b.union(s.bounds()));
        (0..self.instances.len()).fold(s, |b, i| b.union(self.instances.bounds(i)))
    }

    /// Index of the first instance among the primitives.
    fn first_instance(&self) -> usize {
        self.triangles.len() + self.spheres.len()
    }

    /// Number of zero-area triangles (kept as given, never hit).
    pub fn degenerate_triangles(&self) -> usize {
        self.triangles.iter().filter(|t| t.is_degenerate()).count()
    }
}

impl Primitives for SceneGeometry {
    fn len(&self) -> usize {
        self.first_instance() + self.instances.len()
    }

    #[inline]
    fn bounds(&self, i: usize) -> Aabb {
        match self.triangles.get(i) {
            Some(t) => arbor_bvh::triangle_bounds(t),
            None if i < self.first_instance() => self.spheres[i - self.triangles.len()].bounds(),
            None => self.instances.bounds(i - self.first_instance()),
        }
    }

    fn split_bounds(&self, i: usize, axis: usize, pos: f32, within: &Aabb) -> Option<(Aabb, Aabb)> {
        // Triangles are clipped (but for degenerate ones); spheres and instances stay whole.
        self.triangles
            .get(i)
            .and_then(|t| t.split_bounds(axis, pos, within))
    }

    #[inline]
    fn centroid(&self, i: usize) -> Vec3 {
        match self.triangles.get(i) {
            Some(t) => arbor_bvh::triangle_bounds(t).center(),
            None if i < self.first_instance() => self.spheres[i - self.triangles.len()].center,
            None => self.instances.centroid(i - self.first_instance()),
        }
    }

    #[inline]
    fn bounds_and_centroid(&self, i: usize) -> (Aabb, Vec3) {
        match self.triangles.get(i) {
            Some(t) => {
                let b = arbor_bvh::triangle_bounds(t);
                (b, b.center())
            }
            _ => (self.bounds(i), self.centroid(i)),
        }
    }

    #[inline(always)]
    fn intersect_as(&self, i: u32, id: u32, ray: &PreparedRay, hit: &mut Hit) -> bool {
        let i = i as usize;
        match self.triangles.get(i) {
            Some(t) => t.intersect_hit(ray, id, hit),
            None if i < self.first_instance() => {
                self.spheres[i - self.triangles.len()].intersect_hit(ray, id, hit)
            }
            None => {
                let k = (i - self.first_instance()) as u32;
                self.instances.intersect_as(k, k, ray, hit)
            }
        }
    }

    #[inline(always)]
    fn occlude_as(&self, i: u32, id: u32, ray: &PreparedRay, hit: &mut Hit) -> bool {
        match (i as usize).checked_sub(self.first_instance()) {
            Some(k) => self.instances.occlude_as(k as u32, k as u32, ray, hit),
            None => self.intersect_as(i, id, ray, hit),
        }
    }

    #[inline(always)]
    fn occlude_as_listed(&self, i: u32, ids: &[u32], ray: &PreparedRay, hit: &mut Hit) -> bool {
        self.occlude_as(i, ids[i as usize], ray, hit)
    }
}

impl Permute for SceneGeometry {
    /// Triangles stay before spheres, and spheres before instances: each kind is copied in
    /// the order given.
    fn permuted(&self, order: &[u32]) -> (Self, Vec<u32>) {
        let n = self.triangles.len() as u32;
        let first_instance = self.first_instance() as u32;
        let mut out = SceneGeometry {
            triangles: Vec::with_capacity(self.triangles.len()),
            spheres: Vec::with_capacity(self.spheres.len()),
            instances: Instances::default(),
        };
        let tris = order.iter().filter(|&&i| i < n).count() as u32;
        let flat = order.iter().filter(|&&i| i < first_instance).count() as u32;
        let mut instance_order = Vec::with_capacity(self.instances.len());
        let position = order
            .iter()
            .map(|&i| match self.triangles.get(i as usize) {
                Some(t) => {
                    out.triangles.push(*t);
                    out.triangles.len() as u32 - 1
                }
                None if i < first_instance => {
                    out.spheres.push(self.spheres[(i - n) as usize]);
                    tris + out.spheres.len() as u32 - 1
                }
                None => {
                    instance_order.push(i - first_instance);
                    flat + instance_order.len() as u32 - 1
                }
            })
            .collect();
        out.instances = self.instances.permuted(&instance_order).0;
        (out, position)
    }

    fn bytes(&self) -> usize {
        std::mem::size_of_val(&self.triangles[..])
            + std::mem::size_of_val(&self.spheres[..])
            + self.instances.bytes()
    }

    fn as_triangles(&self) -> Option<&[Triangle]> {
        (self.spheres.is_empty() && self.instances.is_empty()).then_some(&self.triangles[..])
    }

    /// A scene of triangles only copies them as a plain [`TriangleMesh`], whose test does not
    /// first ask whether each primitive is a triangle or a sphere.
    fn leaf_ordered(&self, bvh: Bvh) -> Box<dyn Structure<Self>> {
        if !self.spheres.is_empty() || !self.instances.is_empty() {
            return Box::new(OrderedBvh::new(bvh, self));
        }
        let mesh = TriangleMesh {
            triangles: bvh
                .order
                .iter()
                .map(|&i| self.triangles[i as usize])
                .collect(),
        };
        let position = (0..bvh.order.len() as u32).collect();
        Box::new(OrderedBvh::from_copy(bvh, mesh, position))
    }
}

impl Scene {
    /// The primitives that block shadow rays, when some do not (their material has
    /// `casts_shadows: false`); `None` when every primitive does.
    pub fn shadow_casters(&self) -> Option<SceneGeometry> {
        let casts = |i: usize| self.materials[self.material_of[i] as usize].casts_shadows;
        let n = self.geometry.triangles.len();
        if (0..self.material_of.len()).all(casts) {
            return None;
        }
        Some(SceneGeometry {
            triangles: (0..n)
                .filter(|&i| casts(i))
                .map(|i| self.geometry.triangles[i])
                .collect(),
            spheres: (0..self.geometry.spheres.len())
                .filter(|&i| casts(n + i))
                .map(|i| self.geometry.spheres[i])
                .collect(),
            // Instanced meshes always cast shadows (their bottom levels are shared whole).
            instances: self.geometry.instances.clone(),
        })
    }

    /// Look from somewhere else. A headlight moves to the new camera, so a scene lit by it
    /// stays lit from the viewer's side wherever the camera goes (inside an interior its
    /// usual place above the framing camera would be outside the roof), and its power scales
    /// with the square of the viewing distance, so what the camera looks at is lit as
    /// brightly as before.
    pub fn set_camera(&mut self, camera: Camera) {
        if camera.position != self.camera.position || camera.look_at != self.camera.look_at {
            let reach = |c: &Camera| (c.look_at - c.position).length_squared();
            let scale = reach(&camera) / reach(&self.camera);
            if let Some(Light::Point {
                position,
                intensity,
                ..
            }) = self.headlight.and_then(|i| self.lights.get_mut(i))
            {
                *position = camera.position;
                *intensity *= scale;
            }
        }
        self.camera = camera;
    }

    /// Load a scene by name: an `.obj` file, a `.toml` scene file, or a built-in (`default`,
    /// `seed`, `soup:N`, `spheres:N`).
    pub fn load(spec: &str) -> Result<Scene, SceneError> {
        let scene = if let Some(s) = builtin::load(spec)? {
            s
        } else {
            let path = Path::new(spec);
            match path
                .extension()
                .and_then(|e| e.to_str())
                .map(str::to_ascii_lowercase)
            {
                Some(e) if e == "obj" => Self::from_obj(path)?,
                Some(e) if e == "toml" => file::load(path)?,
                _ if !path.exists() => return Err(SceneError::Unknown(spec.to_string())),
                _ => {
                    return Err(SceneError::invalid(
                        path,
                        "unknown file type: expected .obj or .toml",
                    ))
                }
            }
        };
        if scene.geometry.is_empty() {
            return Err(SceneError::Empty(spec.to_string()));
        }
        Ok(scene)
    }

    /// Scene-file text, as if read from `path`, which names it in errors and anchors
    /// relative mesh paths.
    pub fn from_toml(text: &str, path: &Path) -> Result<Scene, SceneError> {
        let scene = file::parse_as_file(text, path)?;
        if scene.geometry.is_empty() {
            return Err(SceneError::Empty(path.display().to_string()));
        }
        Ok(scene)
    }

    /// An OBJ file with the benchmark's framing, a light at the camera and a sun.
    pub fn from_obj(path: &Path) -> Result<Scene, SceneError> {
        let mesh = load_obj(path)?;
        let meshes = vec![Mesh {
            source: path.display().to_string(),
            transform: Transform::IDENTITY,
            triangles: 0..mesh.triangles.len(),
        }];
        let geometry = SceneGeometry::new(mesh.triangles, Vec::new());
        let name = path
            .file_stem()
            .map_or_else(|| "obj".to_string(), |s| s.to_string_lossy().into_owned());
        let mut scene =
            Self::lit_by_default(name, geometry, mesh.material, mesh.materials, mesh.warnings);
        scene.meshes = meshes;
        Ok(scene)
    }

    /// A scene of loose geometry, framed like the benchmark's primary workload, lit by a
    /// point light beside the camera and a directional light.
    pub(crate) fn lit_by_default(
        name: String,
        geometry: SceneGeometry,
        material_of: Vec<u32>,
        materials: Vec<Material>,
        warnings: Vec<String>,
    ) -> Scene {
        let bounds = geometry.scene_bounds();
        let camera = Camera::framing(&bounds);
        let d = bounds.extent().length();
        let lights = vec![
            Light::Point {
                position: camera.position + Vec3::Y * (0.3 * d),
                intensity: Vec3::splat(0.6 * d * d),
                attenuation: None,
            },
            Light::Directional {
                direction: Vec3::new(-0.4, -1.0, -0.3).normalize(),
                radiance: Vec3::splat(0.5),
            },
        ];
        Scene {
            name,
            geometry,
            meshes: Vec::new(),
            material_of,
            instance_materials: Vec::new(),
            materials,
            lights,
            headlight: Some(0),
            camera,
            settings: RenderSettings::default(),
            warnings,
            animation: None,
        }
    }
}

#[cfg(test)]
mod tests;
