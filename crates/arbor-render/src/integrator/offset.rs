use glam::Vec3;

/// Move a surface point off the surface along `n` (the normal on the side a new ray leaves
/// towards), far enough that the new ray cannot hit the surface it starts on, and no further.
///
/// The offset is a fixed number of float steps (ulps) of each coordinate, so it scales with
/// the magnitude of the position; near the origin, where ulps are tiny, a small fixed offset
/// is used instead (Wächter and Binder 2019, "A Fast and Robust Method for Avoiding
/// Self-Intersection", Ray Tracing Gems ch. 6). A fixed epsilon, as in the reference tracer,
/// is below float precision for points far from the origin and gives self-shadowing speckle.
pub fn offset_ray_origin(p: Vec3, n: Vec3) -> Vec3 {
    const ORIGIN: f32 = 1.0 / 32.0;
    const FLOAT_SCALE: f32 = 1.0 / 65536.0;
    const INT_SCALE: f32 = 256.0;
    let step = |p: f32, n: f32| {
        let of = (INT_SCALE * n) as i32;
        let moved = f32::from_bits((p.to_bits() as i32 + if p < 0.0 { -of } else { of }) as u32);
        if p.abs() < ORIGIN {
            p + FLOAT_SCALE * n
        } else {
            moved
        }
    };
    Vec3::new(step(p.x, n.x), step(p.y, n.y), step(p.z, n.z))
}
