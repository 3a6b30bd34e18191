//! Peer libraries, traced on the same rays as arbor: Intel Embree 3 through a small FFI of
//! our own, and the Rust crates obvhs and bvh. Compiled in by the cargo feature `peers`.

mod bvh_crate;
mod embree;
mod obvhs_peer;

use arbor_bvh::{Ray, Triangle};

use crate::contender::{Library, PeerId};
use crate::results::PeerVersion;
use crate::trace::Answer;

/// A built peer structure that traces rays.
pub trait Peer: Send + Sync {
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
    pub id: PeerId,
    /// Packet tracers answer only the primary workload (its rays come in 4x4 pixel tiles).
    pub primary_only: bool,
    /// A slow tracer times only every k-th ray of a workload, at most this many, and its rate
    /// is extrapolated (as for brute force), so the bench finishes in reasonable time.
    pub max_rays: Option<usize>,
    /// Build over the triangles with this many threads.
    pub build: BuildFn,
}

/// Why some peers cannot run here (Embree 4 not installed, say), one message each.
pub fn unavailable() -> Vec<String> {
    match embree::embree4() {
        Ok(_) => Vec::new(),
        Err(e) => vec![format!("embree4-* skipped: {e}")],
    }
}

/// Every peer that can run here, in report order.
pub fn all() -> Vec<PeerKind> {
    let embree4 = embree::embree4().is_ok();
    every()
        .into_iter()
        .filter(|k| embree4 || k.id.library() != Library::Embree4)
        .collect()
}

/// Every peer, in report order.
fn every() -> Vec<PeerKind> {
    vec![
        PeerKind {
            id: PeerId::EmbreeMedium,
            primary_only: false,
            max_rays: None,
            build: |t, n| {
                embree::EmbreeScene::build(&embree::EMBREE3, t, n, embree::Quality::Medium, false)
            },
        },
        PeerKind {
            id: PeerId::EmbreeHigh,
            primary_only: false,
            max_rays: None,
            build: |t, n| {
                embree::EmbreeScene::build(&embree::EMBREE3, t, n, embree::Quality::High, false)
            },
        },
        PeerKind {
            id: PeerId::EmbreeMediumPacket16,
            primary_only: true,
            max_rays: None,
            build: |t, n| {
                embree::EmbreeScene::build(&embree::EMBREE3, t, n, embree::Quality::Medium, true)
            },
        },
        PeerKind {
            id: PeerId::Embree4Medium,
            primary_only: false,
            max_rays: None,
            build: |t, n| {
                embree::EmbreeScene::build(embree::embree4()?, t, n, embree::Quality::Medium, false)
            },
        },
        PeerKind {
            id: PeerId::Embree4High,
            primary_only: false,
            max_rays: None,
            build: |t, n| {
                embree::EmbreeScene::build(embree::embree4()?, t, n, embree::Quality::High, false)
            },
        },
        PeerKind {
            id: PeerId::Embree4MediumPacket16,
            primary_only: true,
            max_rays: None,
            build: |t, n| {
                embree::EmbreeScene::build(embree::embree4()?, t, n, embree::Quality::Medium, true)
            },
        },
        PeerKind {
            id: PeerId::ObvhsCwbvh,
            primary_only: false,
            max_rays: None,
            build: |t, _| obvhs_peer::build(t),
        },
        PeerKind {
            id: PeerId::Bvh013,
            primary_only: false,
            max_rays: Some(1 << 16),
            build: |t, _| bvh_crate::build(t),
        },
    ]
}

/// The version of a peer library that runs: Embree's from Embree itself, the crates' from
/// the Cargo.lock they were built from.
pub fn version(library: Library) -> String {
    match library {
        Library::Embree => embree::version(&embree::EMBREE3),
        Library::Embree4 => embree::embree4().map_or_else(|e| e, embree::version),
        Library::Obvhs => env!("ARBOR_OBVHS_VERSION").to_string(),
        Library::BvhCrate => env!("ARBOR_BVH_CRATE_VERSION").to_string(),
    }
}

/// Every peer library with its version, in report order.
pub fn versions() -> Vec<PeerVersion> {
    let mut libraries: Vec<Library> = Vec::new();
    for k in all() {
        let l = k.id.library();
        if !libraries.contains(&l) {
            libraries.push(l);
        }
    }
    libraries
        .into_iter()
        .map(|l| PeerVersion {
            library: l.name(),
            version: version(l),
        })
        .collect()
}

/// Embree 3 (medium quality) over a scene's geometry with Embree's own instances: a scene per
/// instanced mesh and a top level of instances and the loose triangles, answering with the
/// flat scene's triangle numbering ([`arbor_render::SceneGeometry::flat_index`]). A scene
/// without instances is one plain triangle scene.
pub fn embree_instanced(
    g: &arbor_render::SceneGeometry,
    threads: usize,
) -> Result<Box<dyn Peer>, String> {
    if !g.spheres.is_empty() {
        return Err("Embree's peer takes triangles only; this scene has spheres".into());
    }
    if g.instances.instances().is_empty() {
        return embree::EmbreeScene::build(
            &embree::EMBREE3,
            &g.triangles,
            threads,
            embree::Quality::Medium,
            false,
        );
    }
    let meshes: Vec<&[Triangle]> = g
        .instances
        .bottom_levels()
        .iter()
        .map(|b| &b.prims.triangles[..])
        .collect();
    let instances: Vec<(u32, [f32; 12])> = g
        .instances
        .instances()
        .iter()
        .map(|inst| {
            let m = inst.transform.matrix3;
            let t = inst.transform.translation;
            let xfm = [
                m.x_axis.x, m.x_axis.y, m.x_axis.z, m.y_axis.x, m.y_axis.y, m.y_axis.z, m.z_axis.x,
                m.z_axis.y, m.z_axis.z, t.x, t.y, t.z,
            ];
            (inst.object, xfm)
        })
        .collect();
    embree::EmbreeScene::build_instanced(
        &embree::EMBREE3,
        &g.triangles,
        &meshes,
        &instances,
        g.instance_first(),
        threads,
    )
}
