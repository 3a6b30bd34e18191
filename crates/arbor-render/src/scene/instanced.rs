//! Instanced meshes in a scene: each mesh gets a tree of its own once (a bottom level), and
//! instances place it by a [`Transform`] as often as the scene asks, at the cost of the
//! instance (its transforms and a top-level box), not of its triangles.

use arbor_bvh::{
    AccelKind, BottomLevel, BuildError, BuildOptions, Hit, Instance, Instances, Layout, Primitives,
    SplitMix64, TriangleMesh, Vec3,
};
use glam::Affine3A;
use rayon::prelude::*;

use super::{Scene, SceneError, SceneGeometry, Transform};
use crate::Material;

impl Transform {
    /// The transform as an affine map (scale, then rotate, then translate).
    pub fn affine(&self) -> Affine3A {
        Affine3A::from_scale_rotation_translation(self.scale, self.quat(), self.translate)
    }
}

/// A mesh to instance: its triangles in its own space and the material of each.
#[derive(Clone, Debug)]
pub struct InstancedMesh {
    pub source: String,
    pub mesh: TriangleMesh,
    pub materials: Vec<u32>,
}

/// The bottom levels of `meshes` (each its own tree of `kind`, built in parallel) placed by
/// `placements` (mesh index and transform).
pub fn instances_of(
    meshes: &[InstancedMesh],
    placements: &[(u32, Transform)],
    kind: AccelKind,
    options: &BuildOptions,
) -> Result<Instances<TriangleMesh>, BuildError> {
    let bottom: Vec<BottomLevel<TriangleMesh>> = meshes
        .par_iter()
        .map(|m| {
            let accel = m.mesh.build_accel(kind, options, Layout::default())?;
            Ok(BottomLevel::new(m.mesh.clone(), accel))
        })
        .collect::<Result<_, BuildError>>()?;
    let list = placements
        .iter()
        .map(|&(mesh, t)| Instance::new(mesh, t.affine()))
        .collect();
    Ok(Instances::new(bottom, list)?)
}

impl SceneGeometry {
    /// The same scene with its instanced meshes' trees rebuilt as `kind` by `options` (so
    /// that `--accel` and `--builder` apply to both levels); the placements are kept.
    pub fn rebuild_bottom_levels(
        &mut self,
        kind: AccelKind,
        options: &BuildOptions,
    ) -> Result<(), BuildError> {
        if self.instances.is_empty() {
            return Ok(());
        }
        let bottom: Vec<BottomLevel<TriangleMesh>> = self
            .instances
            .bottom_levels()
            .par_iter()
            .map(|b| {
                Ok(BottomLevel::new(
                    b.prims.clone(),
                    b.prims.build_accel(kind, options, Layout::default())?,
                ))
            })
            .collect::<Result<_, BuildError>>()?;
        self.instances = Instances::new(bottom, self.instances.instances().to_vec())?;
        Ok(())
    }

    /// The options of the tree over this geometry, given those asked for: with instances,
    /// leaves of one primitive, since testing an instance traverses a whole tree and costs
    /// far more than the SAH's one unit. Measured on instances:100 of the bunny (1 thread,
    /// bvh8 over bvh8): primary 8.3 -> 9.4 Mrays/s, incoherent 2.9 -> 4.0, shadow 5.2 -> 5.3.
    pub fn top_level_options(&self, options: &BuildOptions) -> BuildOptions {
        if self.instances.is_empty() {
            return options.clone();
        }
        BuildOptions {
            max_leaf_size: 1,
            ..options.clone()
        }
    }

    /// For each instance, the index its first triangle has in [`SceneGeometry::flattened`].
    pub fn instance_first(&self) -> Vec<u32> {
        let mut seen = self.triangles.len() as u32;
        self.instances
            .instances()
            .iter()
            .map(|inst| {
                let first = seen;
                seen += self.instances.bottom_levels()[inst.object as usize]
                    .prims
                    .len() as u32;
                first
            })
            .collect()
    }

    /// The index a hit's triangle has in [`SceneGeometry::flattened`]: the same as the hit's
    /// for loose triangles, after them for instances' triangles (instance by instance), and
    /// spheres after all triangles.
    pub fn flat_index(&self) -> impl Fn(&Hit) -> u32 + Sync + '_ {
        let offsets = self.instance_first();
        let instanced = self.instances.primitives_seen() as u32;
        let loose = self.triangles.len() as u32;
        move |h: &Hit| match offsets.get(h.instance as usize) {
            Some(&first) => first + h.prim,
            None if h.prim < loose => h.prim,
            None => h.prim + instanced,
        }
    }

    /// The scene with every instance written out as triangles (after the loose triangles,
    /// before the spheres' place in the index space moves up by their count): what the
    /// instanced scene is tested and timed against.
    pub fn flattened(&self) -> SceneGeometry {
        let (flat, _) = self.instances.flattened();
        let mut triangles = self.triangles.clone();
        triangles.extend(flat.triangles);
        SceneGeometry::new(triangles, self.spheres.clone())
    }
}

impl Scene {
    /// The scene with its instances written out as triangles, with their materials: the same
    /// picture from one flat tree.
    pub fn flattened(&self) -> Scene {
        let n = self.geometry.triangles.len();
        let mut material_of = self.material_of[..n].to_vec();
        for inst in self.geometry.instances.instances() {
            material_of.extend(&self.instance_materials[inst.object as usize]);
        }
        material_of.extend(&self.material_of[n..]);
        Scene {
            geometry: self.geometry.flattened(),
            material_of,
            instance_materials: Vec::new(),
            // A pose: the tracks of instances that are now triangles no longer apply.
            animation: None,
            ..self.clone()
        }
    }
}

/// The built-in `instances:N[:FILE.obj]`: `N` copies of a mesh (a torus unless an OBJ file is
/// named) scattered over a ground plane on a jittered grid, each turned about the vertical
/// and scaled a little, all from one tree of the mesh.
pub(crate) fn scattered(spec: &str, n: usize, file: Option<&str>) -> Result<Scene, SceneError> {
    let (mesh, obj_materials, source, warnings) = match file {
        Some(f) => {
            let obj = super::load_obj(std::path::Path::new(f))?;
            (
                obj.triangles,
                Some((obj.material, obj.materials)),
                f.to_string(),
                obj.warnings,
            )
        }
        None => (
            super::torus(1.0, 0.35, 48, 24),
            None,
            "shape torus".to_string(),
            Vec::new(),
        ),
    };
    let bounds = mesh
        .iter()
        .fold(arbor_bvh::Aabb::EMPTY, |b, t| b.union(t.bounds()));
    if !bounds.is_finite() {
        return Err(SceneError::BadBuiltin {
            spec: spec.to_string(),
            message: format!("{source} has a NaN or infinite coordinate"),
        });
    }
    let size = bounds.extent().max_element().max(f32::MIN_POSITIVE);
    let spacing = 1.6 * size;
    let side = (n as f32).sqrt().ceil() as usize;
    let mut rng = SplitMix64::new(0x1257_A9CE);
    // Each copy stands on the plane y = 0, its footprint centred on its grid point.
    let lift = Vec3::new(
        -(bounds.min.x + bounds.max.x) / 2.0,
        -bounds.min.y,
        -(bounds.min.z + bounds.max.z) / 2.0,
    );
    let placements: Vec<(u32, Transform)> = (0..n)
        .map(|i| {
            let (gx, gz) = ((i % side) as f32, (i / side) as f32);
            let jitter = Vec3::new(rng.next_f32() - 0.5, 0.0, rng.next_f32() - 0.5) * 0.3 * size;
            let scale = 0.8 + 0.4 * rng.next_f32();
            let turn = 360.0 * rng.next_f32();
            let at = Vec3::new(gx * spacing, 0.0, gz * spacing) + jitter;
            // Scale, turn and then move: the lift is applied by the mesh itself below.
            let t = Transform {
                scale: Vec3::splat(scale),
                rotate: Vec3::new(0.0, turn, 0.0),
                translate: at,
            };
            (0, t)
        })
        .collect();
    let lifted = TriangleMesh::new(
        mesh.iter()
            .map(|t| arbor_bvh::Triangle::new(t.v[0] + lift, t.v[1] + lift, t.v[2] + lift))
            .collect(),
    );
    let (material_of_mesh, mut materials) = match obj_materials {
        Some((of, mats)) => (of, mats),
        None => (
            vec![1; lifted.triangles.len()],
            vec![
                Material::default(),
                Material::matte("copies", Vec3::new(0.75, 0.6, 0.45)),
            ],
        ),
    };
    let ground_material = materials.len() as u32;
    materials.push(Material::matte("ground", Vec3::splat(0.55)));
    let meshes = [InstancedMesh {
        source: source.clone(),
        mesh: lifted,
        materials: material_of_mesh,
    }];
    let instances = instances_of(
        &meshes,
        &placements,
        AccelKind::Bvh,
        &BuildOptions::default(),
    )
    .map_err(|e| SceneError::BadBuiltin {
        spec: spec.to_string(),
        message: e.to_string(),
    })?;
    // The ground: a square a copy's spacing wider than the grid on every side.
    let extent = side as f32 * spacing;
    let ground = super::file::quad(
        Vec3::new(-spacing, 0.0, -spacing),
        Vec3::new(extent + spacing, 0.0, 0.0),
        Vec3::new(0.0, 0.0, extent + spacing),
    );
    let geometry = SceneGeometry {
        triangles: ground.to_vec(),
        spheres: Vec::new(),
        instances,
    };
    let mut scene = Scene::lit_by_default(
        spec.to_string(),
        geometry,
        vec![ground_material; 2],
        materials,
        warnings,
    );
    scene.instance_materials = meshes.into_iter().map(|m| m.materials).collect();
    // Every copy drifts across the plane at its own speed and turns as it goes: over four
    // seconds up to about two spacings and up to a half turn.
    let tracks = placements
        .iter()
        .map(|&(_, start)| {
            let v = Vec3::new(rng.next_f32() - 0.5, 0.0, rng.next_f32() - 0.5) * spacing;
            let end = super::Transform {
                translate: start.translate + v * 4.0,
                rotate: start.rotate + Vec3::new(0.0, 180.0 * (rng.next_f32() - 0.5), 0.0),
                ..start
            };
            super::Track::new(vec![(0.0, start), (4.0, end)]).map(Some)
        })
        .collect::<Result<Vec<_>, String>>()
        .map_err(|message| SceneError::BadBuiltin {
            spec: spec.to_string(),
            message,
        })?;
    scene.animation = Some(super::Animation {
        tracks,
        ..Default::default()
    });
    Ok(scene)
}
