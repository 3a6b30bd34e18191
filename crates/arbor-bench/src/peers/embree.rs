//! Intel Embree 3 (3.13, Debian's libembree-dev) through the few C functions we need.
//!
//! The triangles go in unshared (three vertices each, index buffer 0, 1, 2, ...), so
//! Embree's `primID` is the triangle's index in file order, as our answers use.

use std::ffi::{c_void, CString};
use std::sync::atomic::{AtomicIsize, Ordering};

use arbor_bvh::{Ray, Triangle};
use rayon::prelude::*;

use super::Peer;
use crate::trace::Answer;

type RTCDevice = *mut c_void;
type RTCScene = *mut c_void;
type RTCGeometry = *mut c_void;

const RTC_GEOMETRY_TYPE_TRIANGLE: u32 = 0;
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

#[repr(C, align(16))]
#[derive(Clone, Copy)]
struct RTCRayHit {
    ray: RTCRay,
    hit: RTCHit,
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
}

const _: () = assert!(std::mem::size_of::<RTCRay>() == 48);
const _: () = assert!(std::mem::size_of::<RTCRayHit>() == 80);
const _: () = assert!(std::mem::size_of::<RTCRayHit16>() == 20 * 64);

type MemoryMonitor = extern "C" fn(*mut c_void, isize, bool) -> bool;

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
    fn rtcIntersect1(scene: RTCScene, ctx: *mut RTCIntersectContext, rayhit: *mut RTCRayHit);
    fn rtcOccluded1(scene: RTCScene, ctx: *mut RTCIntersectContext, ray: *mut RTCRay);
    fn rtcIntersect16(
        valid: *const i32,
        scene: RTCScene,
        ctx: *mut RTCIntersectContext,
        rayhit: *mut RTCRayHit16,
    );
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

/// The version of the Embree library loaded, as it reports itself.
pub fn version() -> String {
    let config = CString::new("threads=1,verbose=0").expect("no NUL");
    // SAFETY: a device made and released here, asked only for its version properties.
    unsafe {
        let device = rtcNewDevice(config.as_ptr());
        if device.is_null() {
            return "unknown".into();
        }
        let [major, minor, patch] = [
            RTC_DEVICE_PROPERTY_VERSION_MAJOR,
            RTC_DEVICE_PROPERTY_VERSION_MINOR,
            RTC_DEVICE_PROPERTY_VERSION_PATCH,
        ]
        .map(|p| rtcGetDeviceProperty(device, p));
        rtcReleaseDevice(device);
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
    device: RTCDevice,
    scene: RTCScene,
    packets: bool,
    bytes: usize,
}

// Embree scenes are safe to query from many threads once committed.
unsafe impl Send for EmbreeScene {}
unsafe impl Sync for EmbreeScene {}

impl EmbreeScene {
    pub fn build(
        tris: &[Triangle],
        threads: usize,
        quality: Quality,
        packets: bool,
    ) -> Result<Box<dyn Peer>, String> {
        let config = CString::new(format!("threads={threads},verbose=0")).expect("no NUL");
        // SAFETY: plain calls into Embree's C API with buffers it allocated and sized for us.
        unsafe {
            let device = rtcNewDevice(config.as_ptr());
            if device.is_null() {
                return Err("rtcNewDevice failed".into());
            }
            ALLOCATED.store(0, Ordering::Relaxed);
            rtcSetDeviceMemoryMonitorFunction(device, monitor, std::ptr::null_mut());
            let q = match quality {
                Quality::Medium => RTC_BUILD_QUALITY_MEDIUM,
                Quality::High => RTC_BUILD_QUALITY_HIGH,
            };
            let scene = rtcNewScene(device);
            rtcSetSceneBuildQuality(scene, q);
            let geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
            rtcSetGeometryBuildQuality(geom, q);
            let n = tris.len();
            let verts = rtcSetNewGeometryBuffer(
                geom,
                RTC_BUFFER_TYPE_VERTEX,
                0,
                RTC_FORMAT_FLOAT3,
                12,
                3 * n,
            ) as *mut [f32; 3];
            let index =
                rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 12, n)
                    as *mut [u32; 3];
            if verts.is_null() || index.is_null() {
                return Err(format!(
                    "Embree could not allocate buffers (error {})",
                    rtcGetDeviceError(device)
                ));
            }
            for (i, t) in tris.iter().enumerate() {
                for k in 0..3 {
                    *verts.add(3 * i + k) = t.v[k].to_array();
                }
                let b = 3 * i as u32;
                *index.add(i) = [b, b + 1, b + 2];
            }
            let buffers = ALLOCATED.load(Ordering::Relaxed).max(0) as usize;
            rtcCommitGeometry(geom);
            rtcAttachGeometry(scene, geom);
            rtcReleaseGeometry(geom);
            rtcCommitScene(scene);
            let err = rtcGetDeviceError(device);
            if err != 0 {
                return Err(format!("Embree error {err} while building"));
            }
            // What the build allocated beyond the geometry buffers.
            let bytes = (ALLOCATED.load(Ordering::Relaxed).max(0) as usize).saturating_sub(buffers);
            Ok(Box::new(EmbreeScene {
                device,
                scene,
                packets,
                bytes,
            }))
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
        let mut ctx = Self::context(false);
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
        // SAFETY: the scene is committed; the structs match Embree 3's layout (asserted sizes).
        unsafe {
            if shadow {
                let mut ray = ray;
                rtcOccluded1(self.scene, &mut ctx, &mut ray);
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
                };
                rtcIntersect1(self.scene, &mut ctx, &mut rh);
                if rh.hit.geom_id == RTC_INVALID_GEOMETRY_ID {
                    Answer::MISS
                } else {
                    Answer {
                        t: rh.ray.tfar,
                        prim: rh.hit.prim_id,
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
        let mut ctx = Self::context(true);
        // SAFETY: as above; the packet and the mask are 64-byte aligned by their types.
        unsafe { rtcIntersect16(valid.0.as_ptr(), self.scene, &mut ctx, &mut *p) };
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
        rays.par_chunks(1024)
            .flat_map_iter(|c| c.iter().map(|r| self.single(r, shadow)).collect::<Vec<_>>())
            .collect()
    }
}

impl Drop for EmbreeScene {
    fn drop(&mut self) {
        // SAFETY: releasing what `build` created, once.
        unsafe {
            rtcReleaseScene(self.scene);
            rtcReleaseDevice(self.device);
        }
    }
}
