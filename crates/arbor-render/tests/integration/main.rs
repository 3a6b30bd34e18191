//! arbor-render's integration tests (rendering, the reference tracer's scene, self-shadowing),
//! one module a file, in one binary: the renderer's instances of the traversal are compiled
//! once for all of them, where a binary a file compiled them once a file.

mod render;
mod seed;
mod self_shadowing;
