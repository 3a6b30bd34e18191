//! arbor-bench's integration tests (the shared scenes, adversarial rays, instances, point
//! queries), one module a file, in one binary: the traversal's instances are compiled once
//! for all of them, where a binary a file compiled them once a file.

mod adversarial;
mod common;
mod instances;
mod point_queries;
mod shared_scenes;
