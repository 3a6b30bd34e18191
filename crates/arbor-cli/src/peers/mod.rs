//! Peer libraries, traced on the same rays as arbor: Intel Embree 3 through a small FFI of
//! our own, and the Rust crates obvhs and bvh. Compiled in by the cargo feature `peers`.

mod bvh_crate;
mod embree;
mod obvhs_peer;

use arbor_bvh::{Ray, Triangle};

use crate::trace::Answer;

/// A built peer structure that traces rays.
pub trait Peer: Send + Sync {
    /// Contender name in reports, e.g. `embree-medium`.
    fn name(&self) -> String;
    /// Bytes of the acceleration structure, where the library tells.
    fn bytes(&self) -> Option<usize>;
    /// Closest hits (or occlusion when `shadow`) of `rays`, in parallel on the current rayon
    /// pool, as answers in the WORKLOADS.md convention.
    fn trace(&self, rays: &[Ray], shadow: bool) -> Vec<Answer>;
}

/// Builds a peer over triangles with a number of threads.
pub type BuildFn = fn(&[Triangle], usize) -> Result<Box<dyn Peer>, String>;

/// One way to build a peer. The Rust crates build on the current rayon pool; Embree on its
/// own threads, as many as asked.
pub struct PeerKind {
    pub name: &'static str,
    /// Packet tracers answer only the primary workload (its rays come in 4x4 pixel tiles).
    pub primary_only: bool,
    /// A slow tracer times only every k-th ray of a workload, at most this many, and its rate
    /// is extrapolated (as for brute force), so the bench finishes in reasonable time.
    pub max_rays: Option<usize>,
    /// Build over the triangles with this many threads.
    pub build: BuildFn,
}

/// Every peer, in report order.
pub fn all() -> Vec<PeerKind> {
    vec![
        PeerKind {
            name: "embree-medium",
            primary_only: false,
            max_rays: None,
            build: |t, n| embree::EmbreeScene::build(t, n, embree::Quality::Medium, false),
        },
        PeerKind {
            name: "embree-high",
            primary_only: false,
            max_rays: None,
            build: |t, n| embree::EmbreeScene::build(t, n, embree::Quality::High, false),
        },
        PeerKind {
            name: "embree-medium-packet16",
            primary_only: true,
            max_rays: None,
            build: |t, n| embree::EmbreeScene::build(t, n, embree::Quality::Medium, true),
        },
        PeerKind {
            name: "obvhs-cwbvh",
            primary_only: false,
            max_rays: None,
            build: |t, _| obvhs_peer::build(t),
        },
        PeerKind {
            name: "bvh-0.13",
            primary_only: false,
            max_rays: Some(1 << 16),
            build: |t, _| bvh_crate::build(t),
        },
    ]
}
