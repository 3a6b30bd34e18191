//! Surface materials of the Whitted integrator.
//!
//! A surface reflects the light of each light sample (direction `l`, irradiance `e` facing it)
//! by the Phong model (Phong 1975, "Illumination for Computer Generated Pictures"), in
//! radiance: `e / pi * (diffuse * max(n.l, 0) + specular * max(r.v, 0)^shininess)`, where `r`
//! is `l` mirrored about the normal `n` and `v` points to the viewer; lights behind the
//! surface (`n.l <= 0`) give nothing, so no highlight lights a surface's far side. The
//! scene's ambient light adds `ambient * RenderSettings::ambient`.

use glam::Vec3;

/// How a surface scatters light. A material may mix a diffuse part with a mirror part; a
/// glass material (`ior` set) reflects and refracts by the Fresnel equations instead.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    /// Diffuse (Lambertian) reflectance.
    pub diffuse: Vec3,
    /// Colour of the Phong highlight (zero: none).
    pub specular: Vec3,
    /// Phong exponent: the larger, the smaller and sharper the highlight.
    pub shininess: f32,
    /// Colour the scene's ambient light is reflected with; `None`: the diffuse colour.
    pub ambient: Option<Vec3>,
    /// Mirror reflectance, added on top of the diffuse part.
    pub mirror: Vec3,
    /// Index of refraction of a dielectric (glass); `None` for an opaque surface.
    pub ior: Option<f32>,
    /// Tint of light passing through a dielectric.
    pub transmission: Vec3,
    /// Light the surface gives off itself (seen directly and in reflections).
    pub emission: Vec3,
    /// Whether the surface blocks shadow rays. `false` makes it invisible to them, as the
    /// reference tracer's walls are (its shadow test looks at spheres only).
    pub casts_shadows: bool,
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
            specular: Vec3::ZERO,
            shininess: 1.0,
            ambient: None,
            mirror: Vec3::ZERO,
            ior: None,
            transmission: Vec3::ONE,
            emission: Vec3::ZERO,
            casts_shadows: true,
        }
    }

    /// A material from an MTL record: `Kd` is the diffuse colour, `Ka` the ambient one, `Ke`
    /// the emission; `Ks` with `Ns` is the highlight (unless the illumination model is 0 or 1,
    /// which have none); a dissolve below 1 with an optical density (`Ni`) makes glass;
    /// illumination model 3 (a ray-traced reflection) makes `Ks` a mirror instead.
    pub fn from_mtl(m: &tobj::Material) -> Self {
        let v = |a: Option<[f32; 3]>| a.map(Vec3::from_array);
        let mut out = Material::matte(&m.name, v(m.diffuse).unwrap_or(Vec3::splat(0.7)));
        out.emission = v(m.emissive).unwrap_or(Vec3::ZERO);
        out.ambient = v(m.ambient);
        match m.illumination_model {
            Some(3) => out.mirror = v(m.specular).unwrap_or(Vec3::ZERO),
            Some(0 | 1) => {}
            _ => {
                out.specular = v(m.specular).unwrap_or(Vec3::ZERO);
                out.shininess = m.shininess.unwrap_or(1.0);
            }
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
