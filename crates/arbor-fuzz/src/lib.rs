//! # arbor-fuzz
//!
//! What arbor's fuzz targets check, one function per target, each taking the fuzzer's bytes
//! and panicking only on a bug: a crash inside arbor, an error that does not name its file,
//! a tree that breaks its invariants, or an accelerated query that disagrees with brute
//! force. The cargo-fuzz crate in `fuzz/` calls them under libFuzzer (nightly); the tests of
//! this crate replay the seed corpora and every crash case found (`fuzz/regressions/`), so
//! the normal suite keeps them fixed.
//!
//! - [`obj`]: the bytes as an OBJ file.
//! - [`scene_file`]: the bytes as a TOML scene file, then a tiny render of what loads.
//! - [`builders`]: the bytes as boxes (any floats: NaN, infinities, huge, tiny, inverted,
//!   coincident), through every builder, the optimiser and the wide collapse.
//! - [`query`]: the bytes as a small triangle mesh and rays, every structure against brute
//!   force.

mod bytes;

use std::path::{Path, PathBuf};

use arbor_bvh::{
    optimize, Aabb, Accel, AccelKind, Brute, BuildError, BuildInput, BuildOptions, BuilderKind,
    Bvh, DynamicBvh, Hit, Indexed, Isa, Layout, Permute, PreparedRay, Primitives, Query, Ray,
    SplitMix64, Triangle, TriangleBlocks, TriangleMesh, Vec3, WideBvh, WindingNumbers,
};
use arbor_render::{render, RenderOptions, Scene};

use bytes::Bytes;

/// A target's check: panics on a bug, returns otherwise.
pub type Check = fn(&[u8]);

/// The fuzz targets, by the names of `fuzz/fuzz_targets/` and the corpus folders.
pub const TARGETS: [(&str, Check); 4] = [
    ("obj", obj),
    ("scene_file", scene_file),
    ("builders", builders),
    ("query", query),
];

thread_local! {
    /// This thread's scratch directory, removed when the thread ends (a test's thread ends
    /// with the test).
    static SCRATCH: tempfile::TempDir = tempfile::Builder::new()
        .prefix("arbor-fuzz-")
        .tempdir()
        .expect("a scratch directory");
}

/// A file of this thread's scratch directory.
fn scratch(name: &str) -> PathBuf {
    SCRATCH.with(|dir| dir.path().join(name))
}

/// The bytes as an OBJ file: it loads with every triangle finite and every material index in
/// range, or fails with an error that names the file.
pub fn obj(data: &[u8]) {
    let path = scratch("fuzz.obj");
    std::fs::write(&path, data).expect("the scratch file");
    match arbor_render::scene::load_obj(&path) {
        Ok(mesh) => {
            assert_eq!(mesh.triangles.len(), mesh.material.len());
            assert!(!mesh.triangles.is_empty(), "an empty mesh loaded");
            for (t, &m) in mesh.triangles.iter().zip(&mesh.material) {
                assert!(t.v.iter().all(|v| v.is_finite()), "{t:?}");
                assert!((m as usize) < mesh.materials.len(), "material {m}");
            }
        }
        Err(e) => {
            let message = e.to_string();
            assert!(message.contains("fuzz.obj"), "`{message}` names no file");
        }
    }
}

/// The bytes as a scene file: it loads into a consistent scene, which builds and renders a
/// few pixels, or fails with an error that names the file.
pub fn scene_file(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    // Meshes named relative to it are looked for where there are none.
    let path = Path::new("/nonexistent-arbor-fuzz/scene.toml");
    let scene = match Scene::from_toml(text, path) {
        Ok(scene) => scene,
        Err(e) => {
            let message = e.to_string();
            assert!(message.contains("scene.toml"), "`{message}` names no file");
            return;
        }
    };
    let g = &scene.geometry;
    let n = Primitives::len(g);
    // A material for every loose triangle and sphere, and for every triangle of every
    // instanced mesh.
    assert_eq!(scene.material_of.len(), g.triangles.len() + g.spheres.len());
    let levels = g.instances.bottom_levels();
    assert_eq!(scene.instance_materials.len(), levels.len());
    for (m, level) in scene.instance_materials.iter().zip(levels) {
        assert_eq!(m.len(), level.prims.len());
    }
    assert!(scene
        .material_of
        .iter()
        .chain(scene.instance_materials.iter().flatten())
        .all(|&m| (m as usize) < scene.materials.len()));
    assert!(scene.camera.check().is_ok(), "{:?}", scene.camera);
    // Too large to render in a fuzzer's time: the limits are tested elsewhere.
    if n > 20_000 {
        return;
    }
    let accel = match scene.geometry.build_accel(
        AccelKind::Bvh,
        &BuildOptions::default(),
        Layout::default(),
    ) {
        Ok(a) => a,
        Err(e) => panic!("a loaded scene does not build: {e}"),
    };
    let opt = RenderOptions {
        width: 4,
        height: 3,
        spp: 1,
        // Glass doubles the rays at every level; depth is not what this target explores.
        max_depth: scene.settings.max_depth.min(3),
        ..RenderOptions::for_scene(&scene)
    };
    assert!(opt.check().is_ok());
    let image = render(&scene, &accel, &opt);
    assert_eq!(image.pixels.len(), 12);
}

/// Boxes as the bytes give them: each 24 bytes are a box's min and max corners, as floats.
struct Boxes(Vec<Aabb>);

impl Primitives for Boxes {
    fn len(&self) -> usize {
        self.0.len()
    }

    fn bounds(&self, i: usize) -> Aabb {
        self.0[i]
    }

    fn intersect_as(&self, _: u32, _: u32, _: &PreparedRay, _: &mut Hit) -> bool {
        false
    }
}

impl Permute for Boxes {
    fn permuted(&self, order: &[u32]) -> (Self, Vec<u32>) {
        let boxes = order.iter().map(|&i| self.0[i as usize]).collect();
        (Boxes(boxes), (0..order.len() as u32).collect())
    }

    fn bytes(&self) -> usize {
        std::mem::size_of_val(&self.0[..])
    }
}

/// The bytes as boxes through a builder the first byte picks: the input is refused with the
/// primitive named, or every builder's tree validates (each primitive in one leaf, each
/// parent enclosing its children), and so do the optimised tree, the wide collapses and an
/// insertion tree grown and shrunk box by box.
pub fn builders(data: &[u8]) {
    let mut b = Bytes::new(data);
    let kind = BuilderKind::ALL[b.u8() as usize % BuilderKind::ALL.len()];
    let max_leaf = 1 + b.u8() as usize % 16;
    let mut boxes = Vec::new();
    while !b.is_empty() && boxes.len() < 512 {
        let (p, q) = (b.vec3(), b.vec3());
        boxes.push(Aabb { min: p, max: q });
    }
    let centroids: Vec<Vec3> = boxes.iter().map(|b| b.center()).collect();
    let input = match BuildInput::new(boxes.clone(), centroids) {
        Ok(input) => input,
        Err(e) => {
            assert!(
                matches!(
                    e,
                    BuildError::NonFiniteBox { .. } | BuildError::EmptyBox { .. }
                ),
                "{e}"
            );
            return;
        }
    };
    let options = BuildOptions {
        max_leaf_size: max_leaf,
        ..BuildOptions::new(kind)
    };
    let bvh = Bvh::build(&input, &options);
    if let Err(e) = bvh.validate(&boxes) {
        panic!("{kind} (leaves of {max_leaf}): {e:?}");
    }
    let optimized = optimize(&bvh, options.costs).bvh;
    if let Err(e) = optimized.validate(&boxes) {
        panic!("{kind} optimised: {e:?}");
    }
    let prims = Boxes(boxes.clone());
    for isa in [Isa::Scalar, Isa::best()] {
        let w4: WideBvh<4, Indexed<Boxes>> = WideBvh::new(&bvh, &prims, isa);
        if let Err(e) = w4.validate(&boxes) {
            panic!("{kind} as bvh4: {e:?}");
        }
        let w8: WideBvh<8, Indexed<Boxes>> = WideBvh::new(&bvh, &prims, isa);
        if let Err(e) = w8.validate(&boxes) {
            panic!("{kind} as bvh8: {e:?}");
        }
    }
    let mut dynamic = DynamicBvh::new();
    for (i, &bx) in boxes.iter().enumerate() {
        dynamic.insert(i as u32, bx).expect("a checked box inserts");
    }
    if let Err(e) = dynamic.validate() {
        panic!("insertion tree: {e}");
    }
    for i in (0..boxes.len()).step_by(2) {
        assert!(dynamic.remove(i as u32), "box {i} was inserted");
    }
    assert_eq!(dynamic.len(), boxes.len() / 2);
    if let Err(e) = dynamic.validate() {
        panic!("insertion tree after removals: {e}");
    }
}

/// The bytes as a small triangle mesh (coordinates on a coarse grid, so edges and vertices
/// are shared, or as raw floats) and rays (from the bytes, and through every vertex and edge
/// midpoint): every builder's tree, in both layouts, at every width, on every ISA the machine
/// has, gives brute force's closest hit and any hit, ray by ray.
pub fn query(data: &[u8]) {
    let mut b = Bytes::new(data);
    let kind = BuilderKind::ALL[b.u8() as usize % BuilderKind::ALL.len()];
    let grid = !b.u8().is_multiple_of(4);
    let count = b.u8() as usize % 48;
    let coord = |b: &mut Bytes| if grid { b.grid_vec3() } else { b.vec3() };
    let triangles: Vec<Triangle> = (0..count)
        .map(|_| Triangle::new(coord(&mut b), coord(&mut b), coord(&mut b)))
        .collect();
    let mut rays = Vec::new();
    while !b.is_empty() && rays.len() < 32 {
        let (o, d) = (coord(&mut b), coord(&mut b));
        let tmax = if b.u8().is_multiple_of(2) {
            f32::INFINITY
        } else {
            b.f32().abs()
        };
        rays.push(Ray::segment(o, d, 0.0, tmax));
    }
    // Rays through every vertex and edge midpoint, the places a ray slips through a mesh
    // whose test is not watertight, from a few origins the bytes seed.
    let mut rng = SplitMix64::new(data.iter().fold(0u64, |h, &x| h.rotate_left(5) ^ x as u64));
    for t in &triangles {
        let [a, b2, c] = t.v;
        for target in [a, b2, c, (a + b2) * 0.5, (b2 + c) * 0.5, (c + a) * 0.5] {
            let o = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 8.0 - 4.0;
            rays.push(Ray::new(o, target - o));
        }
    }
    let mesh = TriangleMesh::new(triangles);
    match every_structure(&mesh, &BuildOptions::new(kind)) {
        Ok(structures) => {
            assert_like_brute(&mesh, &structures, &rays);
            let points: Vec<Vec3> = rays.iter().map(|r| r.origin).collect();
            assert_points_like_brute(&mesh, &BuildOptions::new(kind), &points);
        }
        // Only non-finite vertices are refused.
        Err(e) => assert!(
            mesh.triangles
                .iter()
                .any(|t| t.v.iter().any(|v| !v.is_finite())),
            "{e}"
        ),
    }
}

/// Every structure over `mesh` from one build preset, named: the binary tree in both layouts
/// and the 4- and 8-wide trees (leaf-ordered SIMD triangle blocks and indexed leaves) on
/// every ISA this machine has (the binary tree has no SIMD path, so it is built once).
pub fn every_structure(
    mesh: &TriangleMesh,
    options: &BuildOptions,
) -> Result<Vec<(String, Accel<TriangleMesh>)>, BuildError> {
    let mut out = Vec::new();
    for kind in [AccelKind::Bvh2, AccelKind::Bvh4, AccelKind::Bvh8] {
        for layout in [Layout::Indexed, Layout::Ordered] {
            for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
                if kind == AccelKind::Bvh2 && isa != Isa::Scalar {
                    continue;
                }
                let a = mesh.build_accel_on(kind, options, layout, isa)?;
                out.push((format!("{} {kind} {layout} {isa}", options.kind()), a));
            }
        }
    }
    Ok(out)
}

/// Panics where a structure's closest hit or any hit of a ray differs from brute force's,
/// one ray at a time or in packets; returns how many rays hit.
pub fn assert_like_brute(
    mesh: &TriangleMesh,
    structures: &[(String, Accel<TriangleMesh>)],
    rays: &[Ray],
) -> usize {
    let mut hits = 0;
    for ray in rays {
        let want = Brute.closest_hit(mesh, ray);
        // The triangle brute force hit, or else the one the structure hit, for the message.
        let triangle = |h: Option<Hit>| h.map(|h| mesh.triangles[h.prim as usize]);
        for (name, s) in structures {
            let got = s.closest_hit(mesh, ray);
            assert_eq!(
                got,
                want,
                "{name}, {ray:?}, {:?}",
                triangle(want).or(triangle(got))
            );
            assert_eq!(s.any_hit(mesh, ray), want.is_some(), "{name}, {ray:?}");
        }
        hits += usize::from(want.is_some());
    }
    // The same rays in packets (of whatever octants, axes and ranges the bytes give): the
    // same answers.
    let want: Vec<Option<Hit>> = rays.iter().map(|r| Brute.closest_hit(mesh, r)).collect();
    let want_any: Vec<bool> = want.iter().map(Option::is_some).collect();
    for (name, s) in structures {
        for k in arbor_bvh::PACKET_SIZES {
            let mut got = vec![None; rays.len()];
            s.closest_hits_packed_into(mesh, rays, &mut got, k);
            for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                assert_eq!(g, w, "{name}, packets of {k}, {:?}", rays[i]);
            }
            let mut any = vec![false; rays.len()];
            s.any_hits_packed_into(mesh, rays, &mut any, k);
            assert_eq!(any, want_any, "{name}, any-hit packets of {k}");
        }
    }
    hits
}

/// Panics where a closest point (of the binary tree, or the 4- or 8-wide tree of triangle
/// blocks) differs from brute force's, or where the winding number is off the exact sum by
/// more than the tree's expansion explains (0.05), or inside/outside is on the wrong side
/// where the exact sum is clearly on one.
pub fn assert_points_like_brute(mesh: &TriangleMesh, options: &BuildOptions, points: &[Vec3]) {
    let bvh = Bvh::build_primitives(mesh, options).expect("built before");
    let w8 = WideBvh::<8, TriangleBlocks>::over_triangles(&bvh, &mesh.triangles, Isa::best());
    let w4 = WideBvh::<4, TriangleBlocks>::over_triangles(&bvh, &mesh.triangles, Isa::best());
    let winding = WindingNumbers::new(&bvh, mesh);
    let scale = mesh
        .triangles
        .iter()
        .flat_map(|t| t.v)
        .fold(0f32, |m, v| m.max(v.abs().max_element()));
    for &p in points {
        let want = Brute.closest_point(mesh, p, f32::INFINITY);
        assert_eq!(
            bvh.closest_point(mesh, p, f32::INFINITY),
            want,
            "binary at {p:?}"
        );
        assert_eq!(
            w8.closest_point(mesh, p, f32::INFINITY),
            want,
            "8-wide at {p:?}"
        );
        assert_eq!(
            w4.closest_point(mesh, p, f32::INFINITY),
            want,
            "4-wide at {p:?}"
        );
        let exact = Brute.winding_number(mesh, p);
        let got = winding.at(p);
        // The exact sum means something only off the surface by more than double precision
        // resolves beside the mesh's largest coordinates (a point within 1e-41 of a 1e34-unit
        // triangle's plane, from the fuzzer, summed to -0.25 for a closed mesh), and where it
        // is finite (products overflow beyond about 1e30).
        let clear = want.is_some_and(|h| h.distance > 1e-6 * scale.max(p.abs().max_element()));
        if exact.is_finite() && clear {
            assert!(
                (got - exact).abs() < 0.05,
                "winding at {p:?}: {got} vs {exact}"
            );
            if (exact - 0.5).abs() > 0.05 {
                assert_eq!(
                    winding.contains(p),
                    exact > 0.5,
                    "inside at {p:?}: {got} vs {exact}"
                );
            }
        }
    }
}
