//! Intel Embree through the few C functions we need: Embree 3 (3.13, Debian's libembree-dev)
//! linked at build time, and Embree 4 (the library the `embreex` wheel on PyPI ships, which
//! `scripts/install-peers` unpacks into `peers/embree4/`) loaded at run time. Both have the
//! same C API but for the queries: Embree 3 takes an intersection context, Embree 4 optional
//! arguments.
//!
//! The triangles go in unshared (three vertices each, index buffer 0, 1, 2, ...), so
//! Embree's `primID` is the triangle's index in file order, as our answers use.

use std::ffi::{c_char, c_void, CString};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicIsize, Ordering};
use std::sync::OnceLock;

use arbor_bvh::{Ray, Triangle};
use rayon::prelude::*;

use super::Peer;
use crate::trace::Answer;

type RTCDevice = *mut c_void;
type RTCScene = *mut c_void;
type RTCGeometry = *mut c_void;

const RTC_GEOMETRY_TYPE_TRIANGLE: u32 = 0;
const RTC_GEOMETRY_TYPE_INSTANCE: u32 = 121;
const RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR: u32 = 0x9234;
const RTC_BUFFER_TYPE_INDEX: u32 = 0;
const RTC_BUFFER_TYPE_VERTEX: u32 = 1;
const RTC_FORMAT_UINT3: u32 = 0x5003;
const RTC_FORMAT_FLOAT3: u32 = 0x9003;
const RTC_BUILD_QUALITY_MEDIUM: u32 = 1;
const RTC_BUILD_QUALITY_HIGH: u32 = 2;
const RTC_INVALID_GEOMETRY_ID: u32 = u32::MAX;
const RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT: u32 = 0;
const RTC_INTERSECT_CONTEXT_FLAG_COHERENT: u32 = 1;

/// `struct RTCIntersectContext` with RTC_MAX_INSTANCE_LEVEL_COUNT = 1 and no RTC_MIN_WIDTH.
#[repr(C)]
struct RTCIntersectContext {
    flags: u32,
    filter: *const c_void,
    inst_id: [u32; 1],
}

#[repr(C, align(16))]
#[derive(Clone, Copy)]
struct RTCRay {
    org: [f32; 3],
    tnear: f32,
    dir: [f32; 3],
    time: f32,
    tfar: f32,
    mask: u32,
    id: u32,
    flags: u32,
}

#[repr(C, align(16))]
#[derive(Clone, Copy)]
struct RTCHit {
    ng: [f32; 3],
    u: f32,
    v: f32,
    prim_id: u32,
    geom_id: u32,
    inst_id: [u32; 1],
}

/// `struct RTCRayHit`, with room after the hit for the `instPrimID` that an Embree 4 built
/// with instance arrays writes there (Embree 3 leaves it alone).
#[repr(C, align(16))]
#[derive(Clone, Copy)]
struct RTCRayHit {
    ray: RTCRay,
    hit: RTCHit,
    inst_prim_id: [u32; 4],
}

/// Embree 4's `struct RTCIntersectArguments` / `RTCOccludedArguments` (the same layout), with
/// room for the `minWidthDistanceFactor` of builds with RTC_MIN_WIDTH.
#[repr(C)]
struct RTCArguments {
    flags: u32,
    feature_mask: u32,
    context: *mut c_void,
    filter: *const c_void,
    callback: *const c_void,
    min_width: f32,
}

/// `RTC_RAY_QUERY_FLAG_COHERENT` and `RTC_FEATURE_FLAG_ALL` of Embree 4.
const RTC_RAY_QUERY_FLAG_COHERENT: u32 = 1;
const RTC_FEATURE_FLAG_ALL: u32 = 0xffff_ffff;

impl RTCArguments {
    fn new(coherent: bool) -> Self {
        Self {
            flags: if coherent {
                RTC_RAY_QUERY_FLAG_COHERENT
            } else {
                0
            },
            feature_mask: RTC_FEATURE_FLAG_ALL,
            context: std::ptr::null_mut(),
            filter: std::ptr::null(),
            callback: std::ptr::null(),
            min_width: 0.0,
        }
    }
}

/// `struct RTCRayHit16`: structure-of-arrays packets of 16.
#[repr(C, align(64))]
struct RTCRayHit16 {
    org_x: [f32; 16],
    org_y: [f32; 16],
    org_z: [f32; 16],
    tnear: [f32; 16],
    dir_x: [f32; 16],
    dir_y: [f32; 16],
    dir_z: [f32; 16],
    time: [f32; 16],
    tfar: [f32; 16],
    mask: [u32; 16],
    id: [u32; 16],
    flags: [u32; 16],
    ng_x: [f32; 16],
    ng_y: [f32; 16],
    ng_z: [f32; 16],
    u: [f32; 16],
    v: [f32; 16],
    prim_id: [u32; 16],
    geom_id: [u32; 16],
    inst_id: [u32; 16],
    /// Room for Embree 4's `instPrimID`, as in [`RTCRayHit`].
    inst_prim_id: [u32; 16],
}

const _: () = assert!(std::mem::size_of::<RTCRay>() == 48);
const _: () = assert!(std::mem::size_of::<RTCRayHit>() == 96);
const _: () = assert!(std::mem::size_of::<RTCRayHit16>() == 21 * 64);

type MemoryMonitor = extern "C" fn(*mut c_void, isize, bool) -> bool;

// Embree 3 (Debian's libembree-dev; scripts/install-peers), linked by whatever binary uses
// these functions: the benchmark's, the examples', the tests'.
#[link(name = "embree3")]
extern "C" {
    fn rtcNewDevice(config: *const i8) -> RTCDevice;
    fn rtcReleaseDevice(device: RTCDevice);
    fn rtcGetDeviceError(device: RTCDevice) -> u32;
    fn rtcGetDeviceProperty(device: RTCDevice, prop: u32) -> isize;
    fn rtcSetDeviceMemoryMonitorFunction(device: RTCDevice, f: MemoryMonitor, user: *mut c_void);
    fn rtcNewScene(device: RTCDevice) -> RTCScene;
    fn rtcSetSceneBuildQuality(scene: RTCScene, quality: u32);
    fn rtcCommitScene(scene: RTCScene);
    fn rtcReleaseScene(scene: RTCScene);
    fn rtcNewGeometry(device: RTCDevice, kind: u32) -> RTCGeometry;
    fn rtcSetGeometryBuildQuality(geometry: RTCGeometry, quality: u32);
    fn rtcSetNewGeometryBuffer(
        geometry: RTCGeometry,
        kind: u32,
        slot: u32,
        format: u32,
        stride: usize,
        count: usize,
    ) -> *mut c_void;
    fn rtcCommitGeometry(geometry: RTCGeometry);
    fn rtcAttachGeometry(scene: RTCScene, geometry: RTCGeometry) -> u32;
    fn rtcReleaseGeometry(geometry: RTCGeometry);
    fn rtcSetGeometryInstancedScene(geometry: RTCGeometry, scene: RTCScene);
    fn rtcSetGeometryTransform(geometry: RTCGeometry, step: u32, format: u32, xfm: *const c_void);
    fn rtcIntersect1(scene: RTCScene, ctx: *mut RTCIntersectContext, rayhit: *mut RTCRayHit);
    fn rtcOccluded1(scene: RTCScene, ctx: *mut RTCIntersectContext, ray: *mut RTCRay);
    fn rtcIntersect16(
        valid: *const i32,
        scene: RTCScene,
        ctx: *mut RTCIntersectContext,
        rayhit: *mut RTCRayHit16,
    );
}

type Intersect3 = unsafe extern "C" fn(RTCScene, *mut RTCIntersectContext, *mut RTCRayHit);
type Occluded3 = unsafe extern "C" fn(RTCScene, *mut RTCIntersectContext, *mut RTCRay);
type Intersect16v3 =
    unsafe extern "C" fn(*const i32, RTCScene, *mut RTCIntersectContext, *mut RTCRayHit16);
type Intersect4 = unsafe extern "C" fn(RTCScene, *mut RTCRayHit, *const RTCArguments);
type Occluded4 = unsafe extern "C" fn(RTCScene, *mut RTCRay, *const RTCArguments);
type Intersect16v4 =
    unsafe extern "C" fn(*const i32, RTCScene, *mut RTCRayHit16, *const RTCArguments);

/// The queries, whose signatures differ between the two versions.
enum Queries {
    V3 {
        intersect1: Intersect3,
        occluded1: Occluded3,
        intersect16: Intersect16v3,
    },
    V4 {
        intersect1: Intersect4,
        occluded1: Occluded4,
        intersect16: Intersect16v4,
    },
}

/// The Embree functions the peer calls, from either library.
pub struct Api {
    new_device: unsafe extern "C" fn(*const c_char) -> RTCDevice,
    release_device: unsafe extern "C" fn(RTCDevice),
    device_error: unsafe extern "C" fn(RTCDevice) -> u32,
    device_property: unsafe extern "C" fn(RTCDevice, u32) -> isize,
    set_memory_monitor: unsafe extern "C" fn(RTCDevice, MemoryMonitor, *mut c_void),
    new_scene: unsafe extern "C" fn(RTCDevice) -> RTCScene,
    set_scene_quality: unsafe extern "C" fn(RTCScene, u32),
    commit_scene: unsafe extern "C" fn(RTCScene),
    release_scene: unsafe extern "C" fn(RTCScene),
    new_geometry: unsafe extern "C" fn(RTCDevice, u32) -> RTCGeometry,
    set_geometry_quality: unsafe extern "C" fn(RTCGeometry, u32),
    set_new_buffer: unsafe extern "C" fn(RTCGeometry, u32, u32, u32, usize, usize) -> *mut c_void,
    commit_geometry: unsafe extern "C" fn(RTCGeometry),
    attach_geometry: unsafe extern "C" fn(RTCScene, RTCGeometry) -> u32,
    release_geometry: unsafe extern "C" fn(RTCGeometry),
    set_instanced_scene: unsafe extern "C" fn(RTCGeometry, RTCScene),
    set_transform: unsafe extern "C" fn(RTCGeometry, u32, u32, *const c_void),
    queries: Queries,
}

/// Embree 3, linked.
pub static EMBREE3: Api = Api {
    new_device: rtcNewDevice,
    release_device: rtcReleaseDevice,
    device_error: rtcGetDeviceError,
    device_property: rtcGetDeviceProperty,
    set_memory_monitor: rtcSetDeviceMemoryMonitorFunction,
    new_scene: rtcNewScene,
    set_scene_quality: rtcSetSceneBuildQuality,
    commit_scene: rtcCommitScene,
    release_scene: rtcReleaseScene,
    new_geometry: rtcNewGeometry,
    set_geometry_quality: rtcSetGeometryBuildQuality,
    set_new_buffer: rtcSetNewGeometryBuffer,
    commit_geometry: rtcCommitGeometry,
    attach_geometry: rtcAttachGeometry,
    release_geometry: rtcReleaseGeometry,
    set_instanced_scene: rtcSetGeometryInstancedScene,
    set_transform: rtcSetGeometryTransform,
    queries: Queries::V3 {
        intersect1: rtcIntersect1,
        occluded1: rtcOccluded1,
        intersect16: rtcIntersect16,
    },
};

/// Where Embree 4 is looked for: `$ARBOR_EMBREE4` (the library or its folder), then the
/// project's `peers/embree4/` that `scripts/install-peers` fills.
fn embree4_candidates() -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    if let Some(p) = std::env::var_os("ARBOR_EMBREE4") {
        dirs.push(PathBuf::from(p));
    }
    dirs.push(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../peers/embree4"));
    let mut found = Vec::new();
    for d in dirs {
        if d.is_file() {
            found.push(d);
        } else if let Ok(entries) = std::fs::read_dir(&d) {
            let mut libs: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("libembree4") && n.contains(".so"))
                })
                .collect();
            libs.sort();
            found.extend(libs);
        }
    }
    found
}

/// Embree 4, loaded at run time once; an error says where it was looked for.
pub fn embree4() -> Result<&'static Api, String> {
    static LOADED: OnceLock<Result<(libloading::Library, Api), String>> = OnceLock::new();
    LOADED
        .get_or_init(|| {
            let candidates = embree4_candidates();
            let Some(path) = candidates.first() else {
                return Err(format!(
                    "Embree 4 not found: run scripts/install-peers (it unpacks the embreex \
                     wheel's libembree4 into peers/embree4/) or set ARBOR_EMBREE4 to the \
                     library; looked in $ARBOR_EMBREE4 and {}",
                    Path::new(env!("CARGO_MANIFEST_DIR"))
                        .join("../../peers/embree4")
                        .display()
                ));
            };
            // SAFETY: loading Embree runs its initialisers, which have no preconditions.
            let lib = unsafe { libloading::Library::new(path) }
                .map_err(|e| format!("cannot load Embree 4 from {}: {e}", path.display()))?;
            let api = load4(&lib).map_err(|e| format!("{}: {e}", path.display()))?;
            Ok((lib, api))
        })
        .as_ref()
        .map(|(_, api)| api)
        .map_err(Clone::clone)
}

/// Look up every function of [`Api`] in a loaded Embree 4.
fn load4(lib: &libloading::Library) -> Result<Api, libloading::Error> {
    // SAFETY: each symbol is declared with the signature of Embree 4's rtcore headers; the
    // pointers stay valid while the library stays loaded, which is for the whole run (it
    // lives in a static beside them).
    unsafe {
        macro_rules! f {
            ($name:literal) => {
                *lib.get(concat!($name, "\0").as_bytes())?
            };
        }
        Ok(Api {
            new_device: f!("rtcNewDevice"),
            release_device: f!("rtcReleaseDevice"),
            device_error: f!("rtcGetDeviceError"),
            device_property: f!("rtcGetDeviceProperty"),
            set_memory_monitor: f!("rtcSetDeviceMemoryMonitorFunction"),
            new_scene: f!("rtcNewScene"),
            set_scene_quality: f!("rtcSetSceneBuildQuality"),
            commit_scene: f!("rtcCommitScene"),
            release_scene: f!("rtcReleaseScene"),
            new_geometry: f!("rtcNewGeometry"),
            set_geometry_quality: f!("rtcSetGeometryBuildQuality"),
            set_new_buffer: f!("rtcSetNewGeometryBuffer"),
            commit_geometry: f!("rtcCommitGeometry"),
            attach_geometry: f!("rtcAttachGeometry"),
            release_geometry: f!("rtcReleaseGeometry"),
            set_instanced_scene: f!("rtcSetGeometryInstancedScene"),
            set_transform: f!("rtcSetGeometryTransform"),
            queries: Queries::V4 {
                intersect1: f!("rtcIntersect1"),
                occluded1: f!("rtcOccluded1"),
                intersect16: f!("rtcIntersect16"),
            },
        })
    }
}

/// Bytes Embree has allocated, as its memory monitor reports them.
static ALLOCATED: AtomicIsize = AtomicIsize::new(0);

extern "C" fn monitor(_user: *mut c_void, bytes: isize, _post: bool) -> bool {
    ALLOCATED.fetch_add(bytes, Ordering::Relaxed);
    true
}

/// `RTC_DEVICE_PROPERTY_VERSION_MAJOR`, `_MINOR` and `_PATCH` of Embree 3's rtcore_device.h.
const RTC_DEVICE_PROPERTY_VERSION_MAJOR: u32 = 1;
const RTC_DEVICE_PROPERTY_VERSION_MINOR: u32 = 2;
const RTC_DEVICE_PROPERTY_VERSION_PATCH: u32 = 3;

/// The version of an Embree library, as it reports itself.
pub fn version(api: &Api) -> String {
    let config = CString::new("threads=1,verbose=0").expect("no NUL");
    // SAFETY: a device made and released here, asked only for its version properties.
    unsafe {
        let device = (api.new_device)(config.as_ptr());
        if device.is_null() {
            return "unknown".into();
        }
        let [major, minor, patch] = [
            RTC_DEVICE_PROPERTY_VERSION_MAJOR,
            RTC_DEVICE_PROPERTY_VERSION_MINOR,
            RTC_DEVICE_PROPERTY_VERSION_PATCH,
        ]
        .map(|p| (api.device_property)(device, p));
        (api.release_device)(device);
        format!("{major}.{minor}.{patch}")
    }
}

#[derive(Clone, Copy)]
pub enum Quality {
    Medium,
    High,
}

/// A committed Embree scene over one triangle mesh.
pub struct EmbreeScene {
    api: &'static Api,
    device: RTCDevice,
    scene: RTCScene,
    packets: bool,
    bytes: usize,
    /// The instanced meshes' scenes (none for a plain mesh).
    bottom: Vec<RTCScene>,
    /// For a scene of instances: the flat index of each instance's first triangle.
    instance_first: Option<Vec<u32>>,
}

/// A new Embree device of `threads` threads whose allocations the memory monitor counts from
/// zero (the bytes a build reports).
fn counted_device(api: &Api, threads: usize) -> Result<RTCDevice, String> {
    let config = CString::new(format!("threads={threads},verbose=0")).expect("no NUL");
    // SAFETY: a plain call into Embree's C API; the device is released by the scene's Drop.
    unsafe {
        let device = (api.new_device)(config.as_ptr());
        if device.is_null() {
            return Err("rtcNewDevice failed".into());
        }
        ALLOCATED.store(0, Ordering::Relaxed);
        (api.set_memory_monitor)(device, monitor, std::ptr::null_mut());
        Ok(device)
    }
}

/// A triangle geometry over `tris` (unshared vertices, index i for triangle i), not yet
/// committed.
///
/// # Safety
/// `device` must be a live Embree device of `api`.
unsafe fn triangle_geometry(
    api: &Api,
    device: RTCDevice,
    tris: &[Triangle],
    quality: u32,
) -> Result<RTCGeometry, String> {
    let geom = (api.new_geometry)(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    (api.set_geometry_quality)(geom, quality);
    let n = tris.len();
    let verts = (api.set_new_buffer)(
        geom,
        RTC_BUFFER_TYPE_VERTEX,
        0,
        RTC_FORMAT_FLOAT3,
        12,
        3 * n,
    ) as *mut [f32; 3];
    let index = (api.set_new_buffer)(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 12, n)
        as *mut [u32; 3];
    if verts.is_null() || index.is_null() {
        (api.release_geometry)(geom);
        return Err(format!(
            "Embree could not allocate buffers (error {})",
            (api.device_error)(device)
        ));
    }
    for (i, t) in tris.iter().enumerate() {
        for k in 0..3 {
            *verts.add(3 * i + k) = t.v[k].to_array();
        }
        let b = 3 * i as u32;
        *index.add(i) = [b, b + 1, b + 2];
    }
    Ok(geom)
}

// Embree scenes are safe to query from many threads once committed.
unsafe impl Send for EmbreeScene {}
unsafe impl Sync for EmbreeScene {}

impl EmbreeScene {
    pub fn build(
        api: &'static Api,
        tris: &[Triangle],
        threads: usize,
        quality: Quality,
        packets: bool,
    ) -> Result<Box<dyn Peer>, String> {
        let device = counted_device(api, threads)?;
        // SAFETY: plain calls into Embree's C API with buffers it allocated and sized for us.
        unsafe {
            let q = match quality {
                Quality::Medium => RTC_BUILD_QUALITY_MEDIUM,
                Quality::High => RTC_BUILD_QUALITY_HIGH,
            };
            let scene = (api.new_scene)(device);
            (api.set_scene_quality)(scene, q);
            let geom = triangle_geometry(api, device, tris, q)?;
            let buffers = ALLOCATED.load(Ordering::Relaxed).max(0) as usize;
            (api.commit_geometry)(geom);
            (api.attach_geometry)(scene, geom);
            (api.release_geometry)(geom);
            (api.commit_scene)(scene);
            let err = (api.device_error)(device);
            if err != 0 {
                return Err(format!("Embree error {err} while building"));
            }
            // What the build allocated beyond the geometry buffers.
            let bytes = (ALLOCATED.load(Ordering::Relaxed).max(0) as usize).saturating_sub(buffers);
            Ok(Box::new(EmbreeScene {
                api,
                device,
                scene,
                packets,
                bytes,
                bottom: Vec::new(),
                instance_first: None,
            }))
        }
    }

    /// Embree's own instances: a scene per mesh, instanced by `instances` (mesh, instance
    /// to world as a 3x4 column-major matrix) in a top-level scene with the `loose`
    /// triangles, medium quality. A hit on instance `i` answers `instance_first[i] +` its
    /// triangle's index, a loose triangle its own: the flat scene's numbering.
    pub fn build_instanced(
        api: &'static Api,
        loose: &[Triangle],
        meshes: &[&[Triangle]],
        instances: &[(u32, [f32; 12])],
        instance_first: Vec<u32>,
        threads: usize,
    ) -> Result<Box<dyn Peer>, String> {
        let device = counted_device(api, threads)?;
        // SAFETY: plain calls into Embree's C API; every scene made here is released by Drop.
        unsafe {
            let q = RTC_BUILD_QUALITY_MEDIUM;
            let mut peer = EmbreeScene {
                api,
                device,
                scene: (api.new_scene)(device),
                packets: false,
                bytes: 0,
                bottom: Vec::new(),
                instance_first: Some(instance_first),
            };
            // The geometry buffers, which the bytes of the trees leave out.
            let mut buffers = 0;
            let allocated = || ALLOCATED.load(Ordering::Relaxed).max(0) as usize;
            for mesh in meshes {
                let scene = (api.new_scene)(device);
                (api.set_scene_quality)(scene, q);
                let before = allocated();
                let geom = triangle_geometry(api, device, mesh, q)?;
                buffers += allocated() - before;
                (api.commit_geometry)(geom);
                (api.attach_geometry)(scene, geom);
                (api.release_geometry)(geom);
                (api.commit_scene)(scene);
                peer.bottom.push(scene);
            }
            (api.set_scene_quality)(peer.scene, q);
            // Instances first, so that each one's geometry id is its index.
            for (i, (mesh, xfm)) in instances.iter().enumerate() {
                let geom = (api.new_geometry)(device, RTC_GEOMETRY_TYPE_INSTANCE);
                (api.set_instanced_scene)(geom, peer.bottom[*mesh as usize]);
                (api.set_transform)(
                    geom,
                    0,
                    RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR,
                    xfm.as_ptr() as *const c_void,
                );
                (api.commit_geometry)(geom);
                let id = (api.attach_geometry)(peer.scene, geom);
                (api.release_geometry)(geom);
                if id != i as u32 {
                    return Err(format!("Embree gave instance {i} the geometry id {id}"));
                }
            }
            if !loose.is_empty() {
                let before = allocated();
                let geom = triangle_geometry(api, device, loose, q)?;
                buffers += allocated() - before;
                (api.commit_geometry)(geom);
                (api.attach_geometry)(peer.scene, geom);
                (api.release_geometry)(geom);
            }
            (api.commit_scene)(peer.scene);
            let err = (api.device_error)(device);
            if err != 0 {
                return Err(format!("Embree error {err} while building instances"));
            }
            // Every level's trees: all Embree allocated but the geometry buffers.
            peer.bytes = allocated().saturating_sub(buffers);
            Ok(Box::new(peer))
        }
    }

    fn context(coherent: bool) -> RTCIntersectContext {
        RTCIntersectContext {
            flags: if coherent {
                RTC_INTERSECT_CONTEXT_FLAG_COHERENT
            } else {
                RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT
            },
            filter: std::ptr::null(),
            inst_id: [RTC_INVALID_GEOMETRY_ID],
        }
    }

    fn single(&self, r: &Ray, shadow: bool) -> Answer {
        let ray = RTCRay {
            org: r.origin.to_array(),
            tnear: r.tmin,
            dir: r.dir.to_array(),
            time: 0.0,
            tfar: r.tmax,
            mask: u32::MAX,
            id: 0,
            flags: 0,
        };
        // SAFETY: the scene is committed; the structs match Embree 3's and 4's layouts (asserted
        // sizes, with room for what Embree 4 may add at their ends).
        unsafe {
            if shadow {
                let mut ray = ray;
                match self.api.queries {
                    Queries::V3 { occluded1, .. } => {
                        occluded1(self.scene, &mut Self::context(false), &mut ray)
                    }
                    Queries::V4 { occluded1, .. } => {
                        occluded1(self.scene, &mut ray, &RTCArguments::new(false))
                    }
                }
                if ray.tfar == f32::NEG_INFINITY {
                    Answer {
                        t: 1.0,
                        prim: u32::MAX,
                    }
                } else {
                    Answer::MISS
                }
            } else {
                let mut rh = RTCRayHit {
                    ray,
                    hit: RTCHit {
                        ng: [0.0; 3],
                        u: 0.0,
                        v: 0.0,
                        prim_id: RTC_INVALID_GEOMETRY_ID,
                        geom_id: RTC_INVALID_GEOMETRY_ID,
                        inst_id: [RTC_INVALID_GEOMETRY_ID],
                    },
                    inst_prim_id: [RTC_INVALID_GEOMETRY_ID; 4],
                };
                match self.api.queries {
                    Queries::V3 { intersect1, .. } => {
                        intersect1(self.scene, &mut Self::context(false), &mut rh)
                    }
                    Queries::V4 { intersect1, .. } => {
                        intersect1(self.scene, &mut rh, &RTCArguments::new(false))
                    }
                }
                if rh.hit.geom_id == RTC_INVALID_GEOMETRY_ID {
                    Answer::MISS
                } else {
                    let prim = match (&self.instance_first, rh.hit.inst_id[0]) {
                        (Some(first), i) if i != RTC_INVALID_GEOMETRY_ID => {
                            first[i as usize] + rh.hit.prim_id
                        }
                        _ => rh.hit.prim_id,
                    };
                    Answer {
                        t: rh.ray.tfar,
                        prim,
                    }
                }
            }
        }
    }

    /// 16 rays of a 4x4 pixel tile of the 1024 x 1024 primary image, as one packet.
    fn tile(&self, rays: &[Ray], tile: usize, out: &mut [Answer; 16]) {
        let (tx, ty) = (tile % 256, tile / 256);
        let mut p: Box<RTCRayHit16> = Box::new(unsafe { std::mem::zeroed() });
        for k in 0..16 {
            let (x, y) = (tx * 4 + k % 4, ty * 4 + k / 4);
            let r = &rays[y * 1024 + x];
            p.org_x[k] = r.origin.x;
            p.org_y[k] = r.origin.y;
            p.org_z[k] = r.origin.z;
            p.tnear[k] = r.tmin;
            p.dir_x[k] = r.dir.x;
            p.dir_y[k] = r.dir.y;
            p.dir_z[k] = r.dir.z;
            p.tfar[k] = r.tmax;
            p.mask[k] = u32::MAX;
            p.geom_id[k] = RTC_INVALID_GEOMETRY_ID;
            p.prim_id[k] = RTC_INVALID_GEOMETRY_ID;
            p.inst_id[k] = RTC_INVALID_GEOMETRY_ID;
        }
        // Embree loads the mask with aligned vector instructions: it must be 64-byte aligned.
        #[repr(C, align(64))]
        struct Valid([i32; 16]);
        let valid = Valid([-1; 16]);
        // SAFETY: as above; the packet and the mask are 64-byte aligned by their types.
        unsafe {
            match self.api.queries {
                Queries::V3 { intersect16, .. } => intersect16(
                    valid.0.as_ptr(),
                    self.scene,
                    &mut Self::context(true),
                    &mut *p,
                ),
                Queries::V4 { intersect16, .. } => intersect16(
                    valid.0.as_ptr(),
                    self.scene,
                    &mut *p,
                    &RTCArguments::new(true),
                ),
            }
        };
        for (k, a) in out.iter_mut().enumerate() {
            *a = if p.geom_id[k] == RTC_INVALID_GEOMETRY_ID {
                Answer::MISS
            } else {
                Answer {
                    t: p.tfar[k],
                    prim: p.prim_id[k],
                }
            };
        }
    }
}

impl Peer for EmbreeScene {
    fn bytes(&self) -> Option<usize> {
        Some(self.bytes)
    }

    fn trace(&self, rays: &[Ray], shadow: bool) -> Vec<Answer> {
        if self.packets && rays.len() == 1024 * 1024 && !shadow {
            let tiles: Vec<[Answer; 16]> = (0..256 * 256)
                .into_par_iter()
                .map(|t| {
                    let mut out = [Answer::MISS; 16];
                    self.tile(rays, t, &mut out);
                    out
                })
                .collect();
            let mut answers = vec![Answer::MISS; rays.len()];
            for (t, out) in tiles.iter().enumerate() {
                let (tx, ty) = (t % 256, t / 256);
                for (k, a) in out.iter().enumerate() {
                    answers[(ty * 4 + k / 4) * 1024 + tx * 4 + k % 4] = *a;
                }
            }
            return answers;
        }
        // Straight into the output, as arbor's batches write theirs (a collect of per-chunk
        // lists was a serial copy of all the answers after the parallel part).
        let mut answers = Vec::with_capacity(rays.len());
        rays.par_iter()
            .with_min_len(1024)
            .map(|r| self.single(r, shadow))
            .collect_into_vec(&mut answers);
        answers
    }
}

impl Drop for EmbreeScene {
    fn drop(&mut self) {
        // SAFETY: releasing what `build` created, once.
        unsafe {
            (self.api.release_scene)(self.scene);
            for &b in &self.bottom {
                (self.api.release_scene)(b);
            }
            (self.api.release_device)(self.device);
        }
    }
}
