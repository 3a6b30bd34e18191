use glam::Vec3;

/// A ray segment: the points `origin + t * dir` for `tmin <= t <= tmax`.
///
/// The direction need not be normalised; `t` is measured in units of `dir`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: Vec3,
    pub dir: Vec3,
    pub tmin: f32,
    pub tmax: f32,
}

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
    /// `1 / dir`, with `+-inf` for zero components (IEEE division does this): what the slab
    /// test multiplies the distances to a box's far planes by.
    pub inv_dir: Vec3,
    /// `inv_dir` with the components of non-zero directions clamped to the largest finite
    /// float, for the near planes. A direction component below about 3e-39 has a reciprocal
    /// beyond single precision; with it, a box a tiny distance ahead along that axis (in a
    /// scene near 1e-38) would be entered at `+inf` and culled. Clamping makes the near
    /// distance smaller, never larger, while `+inf` makes the far one larger: the test stays
    /// conservative, and for every other ray the two are the same.
    pub inv_dir_near: Vec3,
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
}

impl PreparedRay {
    /// Precompute for `ray`. Returns `None` for a ray that cannot hit anything
    /// (see [`Ray::is_valid`]).
    pub fn new(ray: &Ray) -> Option<Self> {
        if !ray.is_valid() {
            return None;
        }
        let d = ray.dir;
        let a = d.abs();
        // The axes as constants per case, so the components below are read without a
        // bounds check or a match on the index (this function runs once per query).
        let (kx, ky, kz, dx, dy, dz) = if a.x >= a.y && a.x >= a.z {
            (1, 2, 0, d.y, d.z, d.x)
        } else if a.y >= a.z {
            (2, 0, 1, d.z, d.x, d.y)
        } else {
            (0, 1, 2, d.x, d.y, d.z)
        };
        // Keep the winding of the projected triangle when the dominant component is negative.
        let (kx, ky, dx, dy) = if dz < 0.0 {
            (ky, kx, dy, dx)
        } else {
            (kx, ky, dx, dy)
        };
        Some(Self {
            ray: *ray,
            inv_dir: Vec3::ONE / d,
            inv_dir_near: {
                let inv = Vec3::ONE / d;
                // An exact zero keeps its infinite reciprocal: the ray never moves along that
                // axis, and the slab test rejects the boxes beside it.
                let clamp = |i: f32, d: f32| {
                    if d != 0.0 && i.is_infinite() {
                        f32::MAX.copysign(i)
                    } else {
                        i
                    }
                };
                Vec3::new(clamp(inv.x, d.x), clamp(inv.y, d.y), clamp(inv.z, d.z))
            },
            kx,
            ky,
            kz,
            sx: dx / dz,
            sy: dy / dz,
            sz: 1.0 / dz,
            instance: Hit::NO_INSTANCE,
        })
    }
}
