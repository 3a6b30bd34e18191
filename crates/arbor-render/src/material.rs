//! Surface materials of the Whitted integrator.

use glam::Vec3;

/// How a surface scatters light. A material may mix a diffuse part with a mirror part; a
/// glass material (`ior` set) reflects and refracts by the Fresnel equations instead.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    /// Diffuse (Lambertian) reflectance.
    pub diffuse: Vec3,
    /// Mirror reflectance, added on top of the diffuse part.
    pub mirror: Vec3,
    /// Index of refraction of a dielectric (glass); `None` for an opaque surface.
    pub ior: Option<f32>,
    /// Tint of light passing through a dielectric.
    pub transmission: Vec3,
    /// Light the surface gives off itself (seen directly and in reflections).
    pub emission: Vec3,
}

impl Default for Material {
    fn default() -> Self {
        Self::matte("default", Vec3::splat(0.7))
    }
}

impl Material {
    pub fn matte(name: &str, color: Vec3) -> Self {
        Self {
            name: name.to_string(),
            diffuse: color,
            mirror: Vec3::ZERO,
            ior: None,
            transmission: Vec3::ONE,
            emission: Vec3::ZERO,
        }
    }

    /// A material from an MTL record: `Kd` is the diffuse colour, `Ke` the emission; a
    /// dissolve below 1 with an optical density (`Ni`) makes glass; illumination model 3 (a
    /// ray-traced reflection) makes `Ks` a mirror.
    pub fn from_mtl(m: &tobj::Material) -> Self {
        let v = |a: Option<[f32; 3]>| a.map(Vec3::from_array);
        let mut out = Material::matte(&m.name, v(m.diffuse).unwrap_or(Vec3::splat(0.7)));
        out.emission = v(m.emissive).unwrap_or(Vec3::ZERO);
        if m.illumination_model == Some(3) {
            out.mirror = v(m.specular).unwrap_or(Vec3::ZERO);
        }
        if let (Some(d), Some(ni)) = (m.dissolve, m.optical_density) {
            if d < 1.0 && ni > 0.0 {
                out.ior = Some(ni);
                out.diffuse = Vec3::ZERO;
            }
        }
        out
    }
}
