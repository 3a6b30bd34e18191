//! # arbor-render
//!
//! Scenes and a Whitted-style renderer on top of [`arbor_bvh`].
//!
//! - [`scene`]: [`Scene`] from OBJ files (through tobj), TOML scene files and built-ins
//!   (`default`, `soup:N`, `spheres:N`), with errors that name the file and line.
//! - [`camera`], [`material`], [`light`]: what a scene is made of.
//! - [`integrator`]: the Whitted integrator (shadows, reflection, refraction).
//! - [`render`]: tiles over all cores, anti-aliasing, PNG out.
//! - [`rng`]: the SplitMix64 stream shared with the benchmark's workloads.

pub mod camera;
pub mod integrator;
pub mod light;
pub mod material;
pub mod render;
pub mod rng;
pub mod scene;

pub use camera::Camera;
pub use light::Light;
pub use material::Material;
pub use render::{render, Image, RenderOptions};
pub use scene::{RenderSettings, Scene, SceneError, SceneGeometry};
