use glam::Vec3;

/// A ray segment: the points `origin + t * dir` for `tmin <= t <= tmax`.
///
/// The direction need not be normalised; `t` is measured in units of `dir`.
///
/// `repr(C)`: eight `f32`s in this order, so that a run of rays can be read as rows of
/// floats (packets transpose them into lanes).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Ray {
    pub origin: Vec3,
    pub dir: Vec3,
    pub tmin: f32,
    pub tmax: f32,
}

const _: () = assert!(std::mem::size_of::<Ray>() == 32 && std::mem::align_of::<Ray>() == 4);

impl Ray {
    /// A ray from `origin` along `dir` for `0 <= t <= +inf`.
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        Self::segment(origin, dir, 0.0, f32::INFINITY)
    }

    /// A ray limited to `tmin <= t <= tmax`.
    pub fn segment(origin: Vec3, dir: Vec3, tmin: f32, tmax: f32) -> Self {
        Self {
            origin,
            dir,
            tmin,
            tmax,
        }
    }

    /// The point at parameter `t`.
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.dir * t
    }

    /// Whether queries with this ray can have an answer: a finite origin, a finite non-zero
    /// direction and a non-empty `[tmin, tmax]` interval. Queries with other rays find nothing.
    pub fn is_valid(&self) -> bool {
        self.origin.is_finite()
            && self.dir.is_finite()
            && self.dir != Vec3::ZERO
            && !self.tmin.is_nan()
            && !self.tmax.is_nan()
            && self.tmin <= self.tmax
    }
}

/// The closest (or any) hit found so far.
///
/// `prim` is the caller's primitive index, `u32::MAX` while nothing is hit; `instance` is the
/// instance whose primitive was hit, [`Hit::NO_INSTANCE`] for a plain mesh; `u` and `v` are
/// the primitive's surface parameters (barycentrics of vertices 1 and 2 for a triangle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub prim: u32,
    pub instance: u32,
    pub u: f32,
    pub v: f32,
}

impl Hit {
    /// The instance id of a hit on geometry that is not instanced.
    pub const NO_INSTANCE: u32 = u32::MAX;

    /// No hit yet, searching up to `tmax`.
    pub fn none(tmax: f32) -> Self {
        Self {
            t: tmax,
            prim: u32::MAX,
            instance: Self::NO_INSTANCE,
            u: 0.0,
            v: 0.0,
        }
    }

    /// Whether a primitive has been hit.
    pub fn is_hit(&self) -> bool {
        self.prim != u32::MAX
    }

    /// Whether a hit at `t` on primitive `prim` of `instance` should replace this one.
    ///
    /// Nearer wins; at exactly the same distance the lower instance id wins, then the lower
    /// primitive index. Because the order of testing does not matter, every accelerator
    /// (brute force included) returns the same primitive for a ray, so images are
    /// bit-identical between them.
    #[inline(always)]
    pub fn accepts(&self, t: f32, instance: u32, prim: u32) -> bool {
        t < self.t || (t == self.t && (instance, prim) < (self.instance, self.prim))
    }

    /// Record a hit that [`Hit::accepts`] accepted.
    #[inline(always)]
    pub fn set(&mut self, t: f32, instance: u32, prim: u32, u: f32, v: f32) {
        *self = Self {
            t,
            prim,
            instance,
            u,
            v,
        };
    }
}

/// A ray with the values every box and triangle test of one query needs, computed once.
#[derive(Clone, Copy, Debug)]
pub struct PreparedRay {
    pub ray: Ray,
    /// `1 / dir`, with `+-inf` for zero components (IEEE division does this).
    pub inv_dir: Vec3,
    /// Watertight triangle test: the axis along which the ray mostly travels, and the other two.
    pub kx: usize,
    pub ky: usize,
    pub kz: usize,
    /// Shear constants that map the ray direction onto +z (Woop, Benthin and Wald 2013).
    pub sx: f32,
    pub sy: f32,
    pub sz: f32,
    /// The instance whose space the ray is in ([`Hit::NO_INSTANCE`] for plain geometry): its
    /// hits carry this id, and ties are settled by it.
    pub instance: u32,
    /// How many units of the given ray's `t` one unit of `ray`'s is: a power of two, 1 but for
    /// rays with extreme directions (below).
    pub t_unit: f32,
}

/// Direction components below this (2^-120) or above [`HIGH`] (2^120) make
/// [`PreparedRay::new`] rescale the ray.
const LOW: f32 = 1.0 / (1u128 << 120) as f32;
const HIGH: f32 = (1u128 << 120) as f32;

impl PreparedRay {
    /// Precompute for `ray`. Returns `None` for a ray that cannot hit anything
    /// (see [`Ray::is_valid`]).
    #[inline(always)]
    pub fn new(ray: &Ray) -> Option<Self> {
        // `Ray::is_valid` and the range check below on the bits of |component|, in a few
        // integer operations (this runs once per query): finite when below the bits of inf.
        let abs_bits = |v: Vec3| [v.x, v.y, v.z].map(|c| c.to_bits() & 0x7fff_ffff);
        let (ob, bits) = (abs_bits(ray.origin), abs_bits(ray.dir));
        let largest = ob[0]
            .max(ob[1])
            .max(ob[2])
            .max(bits[0])
            .max(bits[1])
            .max(bits[2]);
        #[allow(clippy::neg_cmp_op_on_partial_ord)] // false for NaN, as wanted
        let interval = !(ray.tmin <= ray.tmax);
        if largest >= f32::INFINITY.to_bits() || bits[0] | bits[1] | bits[2] == 0 || interval {
            debug_assert!(!ray.is_valid());
            return None;
        }
        debug_assert!(ray.is_valid());
        // The ray needs scaling when a component is non-zero and below LOW (bits - 1 wraps
        // for a zero), or above HIGH.
        let low = bits.map(|b| b.wrapping_sub(1));
        if low[0].min(low[1]).min(low[2]) < LOW.to_bits() - 1
            || bits[0].max(bits[1]).max(bits[2]) > HIGH.to_bits()
        {
            let (scaled, t_unit) = Self::scaled(ray);
            return Some(Self::prepare(&scaled, t_unit));
        }
        Some(Self::prepare(ray, 1.0))
    }

    /// [`PreparedRay::new`] for a valid ray whose direction is in range.
    #[inline(always)]
    fn prepare(ray: &Ray, t_unit: f32) -> Self {
        let d = ray.dir;
        let a = d.abs();
        // The axes by index arithmetic, not branches: which component dominates, and its
        // sign, are coin tosses from one incoherent ray to the next (callgrind's branch model
        // counted a misprediction a ray here).
        let x_dominates = a.x >= a.y && a.x >= a.z;
        let kz = (!x_dominates) as usize * (1 + (a.y < a.z) as usize);
        // The next two axes after kz, cyclically, read from two-bit fields of a constant
        // (`[1, 2, 0][kz]` and `[2, 0, 1][kz]`): tables the compiler wrote to the stack for
        // every ray, with a bounds check on each read.
        let (kx, ky) = ((0b00_10_01 >> (2 * kz)) & 3, (0b01_00_10 >> (2 * kz)) & 3);
        // A fourth entry, so that an index masked to two bits needs no bounds check.
        let d4 = [d.x, d.y, d.z, 0.0];
        let dz = d4[kz & 3];
        // Keep the winding of the projected triangle when the dominant component is negative:
        // swap kx and ky.
        let swap = ((dz < 0.0) as usize).wrapping_neg() & (kx ^ ky);
        let (kx, ky) = (kx ^ swap, ky ^ swap);
        let (dx, dy) = (d4[kx & 3], d4[ky & 3]);
        Self {
            ray: *ray,
            inv_dir: Vec3::ONE / d,
            kx,
            ky,
            kz,
            sx: dx / dz,
            sy: dy / dz,
            sz: 1.0 / dz,
            instance: Hit::NO_INSTANCE,
            t_unit,
        }
    }

    /// The ray with its direction scaled by a power of two when a component is so small that
    /// its reciprocal overflows (below about 3e-39: the slab test would put a box a tiny
    /// distance ahead at infinity) or so large that it underflows, and its `t` range scaled
    /// back; and the scale. Scaling by a power of two is exact, so the ray is the same set of
    /// points; only `t` changes units. A component too small to come into range beside the
    /// largest (2^-200 of it and less, far below single precision) becomes zero.
    #[cold]
    #[inline(never)]
    fn scaled(ray: &Ray) -> (Ray, f32) {
        let a = ray.dir.abs();
        let largest = a.max_element();
        let smallest = [a.x, a.y, a.z]
            .into_iter()
            .filter(|&x| x > 0.0)
            .fold(f32::INFINITY, f32::min);
        // The power of two that lifts the smallest component to LOW, but no further than
        // keeps the largest at or below 2^100; or that brings the largest down to 2^100.
        let k = if largest > HIGH {
            100 - largest.log2().ceil() as i32
        } else {
            let up = (LOW / smallest).log2().ceil() as i32;
            up.min(100 - largest.log2().ceil() as i32)
        };
        let scale = 2f32.powi(k.clamp(-126, 127));
        let dir = (ray.dir * scale)
            .to_array()
            .map(|c| if c.abs() < LOW { 0.0 } else { c });
        let scaled = Ray {
            origin: ray.origin,
            dir: Vec3::from_array(dir),
            tmin: ray.tmin / scale,
            tmax: ray.tmax / scale,
        };
        (scaled, scale)
    }

    /// A hit of this prepared ray in the units of the ray it was made from.
    #[inline]
    pub fn to_ray_units(&self, mut hit: Hit) -> Hit {
        hit.t *= self.t_unit;
        hit
    }

    /// An empty hit for this prepared ray: nothing found up to its `tmax`.
    #[inline]
    pub fn no_hit(&self) -> Hit {
        Hit::none(self.ray.tmax)
    }
}
