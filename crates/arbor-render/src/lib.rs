//! # arbor-render
//!
//! Scenes and a Whitted-style renderer on top of [`arbor_bvh`].
//!
//! - [`scene`]: [`Scene`] from OBJ files (through tobj), TOML scene files and built-ins
//!   (`default`, `soup:N`, `spheres:N`), with errors that name the file and line.
//! - [`camera`], [`material`] (Phong), [`light`] (point, directional, area, disk): what a
//!   scene is made of.
//! - [`integrator`]: the [`Integrator`] interface and its first implementation, Whitted's
//!   (shadows, reflection, refraction); lights sample themselves ([`Light::samples`]).
//! - [`render`]: tiles over all cores, anti-aliasing; [`output`]: PNG, JPEG, BMP or HDR out.

pub mod camera;
pub mod integrator;
pub mod light;
pub mod material;
pub mod output;
pub mod render;
pub mod scene;

pub use camera::Camera;
pub use integrator::{Integrator, Whitted};
pub use light::Light;
pub use material::Material;
pub use output::{save_gif, Encoding, Format, Image};
pub use render::{render, render_with, RenderOptions};
pub use scene::{
    Animation, Mesh, RenderSettings, Scene, SceneError, SceneGeometry, Track, Transform, Wave,
};
