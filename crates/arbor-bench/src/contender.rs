//! Who takes part in a benchmark, by typed id: brute force, an arbor builder (with or without
//! the optimiser), or a peer library. Reports and results name them by [`ContenderId::name`].

use std::fmt;

use arbor_bvh::{BuilderKind, Isa};
use serde::{Serialize, Serializer};

/// A peer library's contender.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PeerId {
    /// Embree 3, medium build quality, single rays (`rtcIntersect1` / `rtcOccluded1`).
    EmbreeMedium,
    /// Embree 3, high build quality (spatial splits), single rays.
    EmbreeHigh,
    /// Embree 3, medium quality, 16-ray packets over 4x4 pixel tiles (primary rays only).
    EmbreeMediumPacket16,
    /// Embree 4 (the embreex wheel's library), medium build quality, single rays.
    Embree4Medium,
    /// Embree 4, high build quality, single rays.
    Embree4High,
    /// Embree 4, medium quality, 16-ray packets over 4x4 pixel tiles (primary rays only).
    Embree4MediumPacket16,
    /// obvhs's compressed wide BVH.
    ObvhsCwbvh,
    /// The bvh crate, version 0.13.
    Bvh013,
}

impl PeerId {
    pub const ALL: [PeerId; 8] = [
        PeerId::EmbreeMedium,
        PeerId::EmbreeHigh,
        PeerId::EmbreeMediumPacket16,
        PeerId::Embree4Medium,
        PeerId::Embree4High,
        PeerId::Embree4MediumPacket16,
        PeerId::ObvhsCwbvh,
        PeerId::Bvh013,
    ];

    pub fn name(self) -> &'static str {
        match self {
            PeerId::EmbreeMedium => "embree-medium",
            PeerId::EmbreeHigh => "embree-high",
            PeerId::EmbreeMediumPacket16 => "embree-medium-packet16",
            PeerId::Embree4Medium => "embree4-medium",
            PeerId::Embree4High => "embree4-high",
            PeerId::Embree4MediumPacket16 => "embree4-medium-packet16",
            PeerId::ObvhsCwbvh => "obvhs-cwbvh",
            PeerId::Bvh013 => "bvh-0.13",
        }
    }

    /// The library it runs.
    pub fn library(self) -> Library {
        match self {
            PeerId::EmbreeMedium | PeerId::EmbreeHigh | PeerId::EmbreeMediumPacket16 => {
                Library::Embree
            }
            PeerId::Embree4Medium | PeerId::Embree4High | PeerId::Embree4MediumPacket16 => {
                Library::Embree4
            }
            PeerId::ObvhsCwbvh => Library::Obvhs,
            PeerId::Bvh013 => Library::BvhCrate,
        }
    }
}

/// A peer library, whose version the report states.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum Library {
    Embree,
    Embree4,
    Obvhs,
    BvhCrate,
}

impl Library {
    pub fn name(self) -> &'static str {
        match self {
            Library::Embree => "Embree",
            Library::Embree4 => "Embree 4",
            Library::Obvhs => "obvhs",
            Library::BvhCrate => "bvh",
        }
    }
}

/// One contender of the benchmark.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ContenderId {
    /// Every primitive against every ray.
    Brute,
    /// An arbor tree from a builder, with or without `--optimize`, of a width (2, 4 or 8),
    /// its node tests on an ISA (`None`: the best the machine has for the width).
    /// `packet` rays traced together (1: single rays; 8 or 16: packets, primary rays in
    /// tiles of 4 x 2 or 4 x 4 pixels).
    Arbor {
        builder: BuilderKind,
        optimize: bool,
        width: usize,
        isa: Option<Isa>,
        packet: usize,
    },
    Peer(PeerId),
}

impl ContenderId {
    /// The name in reports, results and charts: `brute`, `arbor-sah`, `arbor-sah+opt`,
    /// `embree-medium`, ...
    pub fn name(&self) -> String {
        match self {
            ContenderId::Brute => "brute".into(),
            ContenderId::Arbor {
                builder,
                optimize,
                width,
                isa,
                packet,
            } => {
                // The binary tree keeps the name it always had.
                let mut n = format!("arbor-{builder}{}", if *optimize { "+opt" } else { "" });
                if *width != 2 {
                    n.push_str(&format!("-bvh{width}"));
                }
                if let Some(isa) = isa {
                    n.push_str(&format!("-{isa}"));
                }
                if *packet > 1 {
                    n.push_str(&format!("-packet{packet}"));
                }
                n
            }
            ContenderId::Peer(p) => p.name().into(),
        }
    }

    /// The name without the `arbor-` prefix, for arbor's own rows in tables and charts.
    pub fn short_name(&self) -> String {
        let n = self.name();
        n.strip_prefix("arbor-").map_or(n.clone(), str::to_string)
    }

    pub fn is_arbor(&self) -> bool {
        matches!(self, ContenderId::Arbor { .. })
    }

    /// An arbor contender that traces packets (its rows compare with Embree's packets).
    pub fn is_arbor_packet(&self) -> bool {
        matches!(self, ContenderId::Arbor { packet, .. } if *packet > 1)
    }

    /// A peer that traces packets.
    pub fn is_peer_packet(&self) -> bool {
        matches!(
            self,
            ContenderId::Peer(PeerId::EmbreeMediumPacket16 | PeerId::Embree4MediumPacket16)
        )
    }

    pub fn is_brute(&self) -> bool {
        matches!(self, ContenderId::Brute)
    }

    /// `brute`, `arbor` or `peer`: what `results.json` labels each contender as.
    pub fn family(&self) -> &'static str {
        match self {
            ContenderId::Brute => "brute",
            ContenderId::Arbor { .. } => "arbor",
            ContenderId::Peer(_) => "peer",
        }
    }
}

impl fmt::Display for ContenderId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

/// Serialised by name, as `results.json` has always named contenders.
impl Serialize for ContenderId {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.name())
    }
}

/// The contenders the "÷ Embree" columns divide by: the faster of the two Embrees' medium
/// quality single rays, per scene, workload and thread count.
pub const REFERENCE_PEERS: [ContenderId; 2] = [
    ContenderId::Peer(PeerId::EmbreeMedium),
    ContenderId::Peer(PeerId::Embree4Medium),
];
