//! arbor-bvh's integration tests, one module a file, in one binary: the traversal's
//! instances (every width, ISA and leaf kind) are compiled once for all of them, where a
//! binary a file compiled them once a file.

mod common;
mod dynamic;
mod packets;
mod queries;
mod spatial_splits;
mod watertight;
