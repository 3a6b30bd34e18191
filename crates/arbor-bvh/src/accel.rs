//! One query interface over a tree or brute force.

use std::fmt;
use std::str::FromStr;

use crate::{brute, BuildError, BuildOptions, Bvh, Hit, Primitives, Ray, TraversalStats};

/// Which acceleration to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AccelKind {
    Bvh,
    Brute,
}

impl AccelKind {
    pub fn name(self) -> &'static str {
        match self {
            AccelKind::Bvh => "bvh",
            AccelKind::Brute => "brute",
        }
    }
}

impl fmt::Display for AccelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for AccelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "bvh" => Ok(AccelKind::Bvh),
            "brute" => Ok(AccelKind::Brute),
            _ => Err(format!("unknown accelerator `{s}`; known: bvh, brute")),
        }
    }
}

/// An acceleration structure, or none.
#[derive(Clone, Debug)]
pub enum Accel {
    Bvh(Bvh),
    Brute,
}

impl Accel {
    /// Build the chosen acceleration over `prims`.
    pub fn build<P: Primitives + ?Sized>(
        kind: AccelKind,
        prims: &P,
        options: &BuildOptions,
    ) -> Result<Self, BuildError> {
        Ok(match kind {
            AccelKind::Bvh => Accel::Bvh(Bvh::build_primitives(prims, options)?),
            AccelKind::Brute => {
                // Refuse the same input a tree would, so both accelerators agree on what is valid.
                crate::BuildInput::from_primitives(prims)?;
                Accel::Brute
            }
        })
    }

    pub fn kind(&self) -> AccelKind {
        match self {
            Accel::Bvh(_) => AccelKind::Bvh,
            Accel::Brute => AccelKind::Brute,
        }
    }

    pub fn bvh(&self) -> Option<&Bvh> {
        match self {
            Accel::Bvh(b) => Some(b),
            Accel::Brute => None,
        }
    }

    pub fn closest_hit<P: Primitives + ?Sized>(&self, prims: &P, ray: &Ray) -> Option<Hit> {
        match self {
            Accel::Bvh(b) => b.closest_hit(prims, ray),
            Accel::Brute => brute::closest_hit(prims, ray, None),
        }
    }

    pub fn any_hit<P: Primitives + ?Sized>(&self, prims: &P, ray: &Ray) -> bool {
        match self {
            Accel::Bvh(b) => b.any_hit(prims, ray),
            Accel::Brute => brute::any_hit(prims, ray, None),
        }
    }

    pub fn closest_hit_counted<P: Primitives + ?Sized>(
        &self,
        prims: &P,
        ray: &Ray,
        stats: &mut TraversalStats,
    ) -> Option<Hit> {
        match self {
            Accel::Bvh(b) => b.closest_hit_counted(prims, ray, stats),
            Accel::Brute => brute::closest_hit(prims, ray, Some(stats)),
        }
    }

    pub fn any_hit_counted<P: Primitives + ?Sized>(
        &self,
        prims: &P,
        ray: &Ray,
        stats: &mut TraversalStats,
    ) -> bool {
        match self {
            Accel::Bvh(b) => b.any_hit_counted(prims, ray, stats),
            Accel::Brute => brute::any_hit(prims, ray, Some(stats)),
        }
    }

    /// Bytes of the structure (0 for brute force).
    pub fn bytes(&self) -> usize {
        self.bvh().map_or(0, Bvh::bytes)
    }
}
