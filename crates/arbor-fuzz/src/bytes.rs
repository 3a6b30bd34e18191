/// Reads values off the fuzzer's bytes; past the end every value is zero, so any input
/// decodes.
pub struct Bytes<'a> {
    data: &'a [u8],
}

impl<'a> Bytes<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        Self { data }
    }

    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    pub fn u8(&mut self) -> u8 {
        match self.data.split_first() {
            Some((&x, rest)) => {
                self.data = rest;
                x
            }
            None => 0,
        }
    }

    /// Any float, NaN and infinities included.
    pub fn f32(&mut self) -> f32 {
        f32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }

    /// Any three floats.
    pub fn vec3(&mut self) -> glam::Vec3 {
        glam::Vec3::new(self.f32(), self.f32(), self.f32())
    }

    /// A point on a grid of eighths from -16 to 16: coarse enough that triangles share
    /// vertices and edges and rays run along faces and axes.
    pub fn grid_vec3(&mut self) -> glam::Vec3 {
        let mut c = || self.u8() as i8 as f32 / 8.0;
        glam::Vec3::new(c(), c(), c())
    }
}
