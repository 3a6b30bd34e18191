//! A pinhole camera.

use arbor_bvh::Ray;
use glam::Vec3;

/// Where the camera is and what it sees.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    pub look_at: Vec3,
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub fov: f32,
}

impl Camera {
    /// The framing the benchmark's primary workload uses: from `c + d * normalize(0.35, 0.25,
    /// 1)` towards the centre `c` of `bounds`, 45 degrees.
    pub fn framing(bounds: &arbor_bvh::Aabb) -> Self {
        let c = bounds.center();
        let d = bounds.extent().length();
        Self {
            position: c + Vec3::new(0.35, 0.25, 1.0).normalize() * d,
            look_at: c,
            up: Vec3::Y,
            fov: 45.0,
        }
    }

    /// Whether the camera has a usable orientation.
    pub fn check(&self) -> Result<(), String> {
        let f = self.look_at - self.position;
        if !self.position.is_finite() || !self.look_at.is_finite() || !self.up.is_finite() {
            return Err("camera position, look_at and up must be finite".into());
        }
        if f.length_squared() == 0.0 {
            return Err("camera position and look_at coincide".into());
        }
        if f.cross(self.up).length_squared() == 0.0 {
            return Err("camera up is parallel to the viewing direction".into());
        }
        if !(self.fov > 0.0 && self.fov < 180.0) {
            return Err(format!(
                "camera fov {} is not between 0 and 180 degrees",
                self.fov
            ));
        }
        Ok(())
    }

    /// A projector for an image of `width x height` pixels.
    pub fn projector(&self, width: u32, height: u32) -> Projector {
        let f = (self.look_at - self.position).normalize();
        let r = f.cross(self.up).normalize();
        let u = r.cross(f);
        let k = (self.fov.to_radians() * 0.5).tan();
        let aspect = width as f32 / height as f32;
        Projector {
            origin: self.position,
            forward: f,
            right: r * k * aspect,
            up: u * k,
            width: width as f32,
            height: height as f32,
        }
    }
}

/// Maps image positions to rays.
#[derive(Clone, Copy, Debug)]
pub struct Projector {
    origin: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    width: f32,
    height: f32,
}

impl Projector {
    /// The ray through image position `(x, y)` in pixels from the top-left corner.
    pub fn ray(&self, x: f32, y: f32) -> Ray {
        let px = 2.0 * x / self.width - 1.0;
        let py = 1.0 - 2.0 * y / self.height;
        Ray::new(
            self.origin,
            (self.forward + self.right * px + self.up * py).normalize(),
        )
    }
}
