//! Inside or outside a triangle mesh, by its generalised winding number (Jacobson, Kavan and
//! Sorkine-Hornung 2013, "Robust inside-outside segmentation using generalized winding
//! numbers"), made fast by a tree (Barill, Dickson, Schmidt, Levin and Jacobson 2018, "Fast
//! winding numbers for soups and clouds").
//!
//! The winding number at `q` is the signed solid angle the surface subtends there, over 4π:
//! 1 inside a closed mesh whose triangles face outwards (counter-clockwise seen from outside),
//! 0 outside, 0.5 on the surface. Unlike counting ray crossings it does not depend on a
//! direction, cannot be fooled by a ray through an edge, and degrades gracefully where the mesh
//! has holes: a small hole changes it only near the hole. On an open mesh the number is
//! fractional, and "inside" means more than half wound (> 0.5).
//!
//! A subtree far from `q` (farther than `beta` times its radius) contributes by its
//! second-order multipole expansion: the sum of its triangles' area vectors (a dipole) and
//! their first moment about the subtree's centre. Nearer subtrees are opened, and a leaf's
//! triangles add their exact solid angles (Van Oosterom and Strackee 1983). The error falls
//! as `beta^-3`; at the default `beta = 2` it is far below the 0.5 that separates inside from
//! outside anywhere but right at a hole's rim, and the tests compare with the exact sum.

use glam::{DMat3, DVec3, Vec3};

use super::batch::{run_in_space_order, BatchError, BatchOptions, Batched};
use super::winding_cells::{caps, Cell, Cells};
use super::{closest_points_by, ClosestPointTree, PointHit};
use crate::{Aabb, Brute, BuildOptions, Bvh, PreparedRay, Ray, Triangle, TriangleMesh};

/// The default accuracy: a subtree is expanded when the point is more than this many times
/// its radius from its centre (Barill et al. use 2).
pub const DEFAULT_BETA: f64 = 2.0;

/// What a node of the tree knows of its triangles, for the far field.
#[derive(Clone, Copy, Debug)]
struct Moments {
    /// The area-weighted centre of the node's triangles.
    center: DVec3,
    /// The distance from `center` to the farthest corner of the node's triangles.
    radius: f64,
    /// The sum of the triangles' area vectors (area times unit normal).
    area: DVec3,
    /// The sum of each area vector times its triangle's centroid offset from `center`
    /// (column j holds the offsets' j-th coordinate times the area vector).
    first: DMat3,
    /// A leaf's triangles (`count > 0`, slots `start .. start + count`) or an inner node's
    /// children (`count == 0`: nodes `start` and `start + 1`).
    start: u32,
    count: u32,
}

/// The generalised winding numbers of a triangle mesh, by a tree built over it.
#[derive(Clone, Debug)]
pub struct WindingNumbers {
    nodes: Vec<Moments>,
    /// The triangles in the tree's leaf order, in double precision.
    corners: Vec<[DVec3; 3]>,
    /// The nodes' boxes, for the segments that cross the surface (see
    /// [`WindingNumbers::crossings`]).
    boxes: Vec<Aabb>,
    beta: f64,
    /// The triangles' total area (each counted once, whatever its orientation).
    area: f64,
    /// The grid that answers most points by a look-up (see [`super::winding_cells`]).
    cells: Option<Cells>,
    /// The winding numbers of the caps that close the mesh's holes (none for a closed mesh).
    caps: Option<Box<WindingNumbers>>,
}

/// A triangle's area vector: half the cross product of two edges, pointing out of the side
/// from which its corners run counter-clockwise.
fn area_vector(t: &[DVec3; 3]) -> DVec3 {
    0.5 * (t[1] - t[0]).cross(t[2] - t[0])
}

/// The solid angle a triangle subtends at `q`, signed by its orientation (Van Oosterom and
/// Strackee 1983, "The solid angle of a plane triangle"): positive when `q` is on the side
/// its area vector points away from.
fn solid_angle(t: &[DVec3; 3], q: DVec3) -> f64 {
    let (a, b, c) = (t[0] - q, t[1] - q, t[2] - q);
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let det = a.dot(b.cross(c));
    let div = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    2.0 * det.atan2(div)
}

const FOUR_PI: f64 = 4.0 * std::f64::consts::PI;
const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

impl WindingNumbers {
    /// Winding numbers over `mesh` by `bvh`, a tree built over it, at the default accuracy.
    pub fn new(bvh: &Bvh, mesh: &TriangleMesh) -> Self {
        Self::with_beta(bvh, mesh, DEFAULT_BETA)
    }

    /// As [`WindingNumbers::new`], expanding a subtree only where the point is more than
    /// `beta` (at least 1) times its radius away: larger is slower and more accurate.
    ///
    /// A tree with spatial splits holds some triangles in several leaves, which would count
    /// them more than once: over such a tree the numbers are taken over a `sah` tree instead.
    pub fn with_beta(bvh: &Bvh, mesh: &TriangleMesh, beta: f64) -> Self {
        if bvh.order.len() > mesh.triangles.len() {
            if let Ok(once) = Bvh::build_primitives(mesh, &BuildOptions::default()) {
                return Self::with_beta(&once, mesh, beta);
            }
        }
        let mut w = Self::tree(bvh, mesh, beta);
        if bvh.nodes.is_empty() {
            return w;
        }
        let lids = caps(mesh);
        if !lids.is_empty() {
            let lid_mesh = TriangleMesh::new(
                lids.iter()
                    .map(|&[a, b, c]| Triangle::new(a, b, c))
                    .collect(),
            );
            match Bvh::build_primitives(&lid_mesh, &BuildOptions::default()) {
                Ok(lid_bvh) => w.caps = Some(Box::new(Self::tree(&lid_bvh, &lid_mesh, w.beta))),
                // Caps of finite corners always build; without them no grid is sound.
                Err(_) => return w,
            }
        }
        let bounds = bvh.nodes[0].bounds();
        let tris = mesh.triangles.iter().map(|t| &t.v).chain(lids.iter());
        let cells = Cells::new(bounds, tris, mesh.triangles.len() + lids.len(), |c| {
            w.tree_at(c) + w.caps.as_ref().map_or(0.0, |k| k.tree_at(c))
        });
        w.cells = Some(cells);
        w
    }

    /// The tree alone, without caps or grid.
    fn tree(bvh: &Bvh, mesh: &TriangleMesh, beta: f64) -> Self {
        let beta = if beta.is_nan() {
            DEFAULT_BETA
        } else {
            beta.max(1.0)
        };
        let corners: Vec<[DVec3; 3]> = bvh
            .order
            .iter()
            .map(|&i| mesh.triangles[i as usize].v.map(|c| c.as_dvec3()))
            .collect();
        let blank = Moments {
            center: DVec3::ZERO,
            radius: 0.0,
            area: DVec3::ZERO,
            first: DMat3::ZERO,
            start: 0,
            count: 0,
        };
        let mut nodes = vec![blank; bvh.nodes.len()];
        // Children come after their parent in a depth-first order, so its reverse visits
        // every child before its parent.
        let mut preorder = Vec::with_capacity(bvh.nodes.len());
        let mut stack = Vec::new();
        if !bvh.nodes.is_empty() {
            stack.push(0u32);
        }
        while let Some(i) = stack.pop() {
            preorder.push(i);
            let n = &bvh.nodes[i as usize];
            if !n.is_leaf() {
                stack.extend([n.first, n.first + 1]);
            }
        }
        for &i in preorder.iter().rev() {
            let n = &bvh.nodes[i as usize];
            nodes[i as usize] = if n.is_leaf() {
                leaf_moments(
                    &corners[n.first as usize..(n.first + n.count) as usize],
                    n.first,
                )
            } else {
                let (a, b) = (nodes[n.first as usize], nodes[n.first as usize + 1]);
                let mut m = inner_moments(&a, &b, n.first);
                // The box's farthest corner bounds the triangles too, often more tightly.
                let (lo, hi) = (n.bounds().min.as_dvec3(), n.bounds().max.as_dvec3());
                let reach = (m.center - lo).abs().max((hi - m.center).abs()).length();
                m.radius = m.radius.min(reach);
                m
            };
        }
        let area = corners.iter().map(|t| area_vector(t).length()).sum();
        let boxes = bvh.nodes.iter().map(|n| n.bounds()).collect();
        Self {
            nodes,
            corners,
            boxes,
            beta,
            area,
            cells: None,
            caps: None,
        }
    }

    /// The winding number at `p`: about 1 inside, 0 outside, 0.5 on the surface; NaN for a
    /// point that is not finite, 0 for an empty mesh.
    pub fn at(&self, p: Vec3) -> f64 {
        if !p.is_finite() {
            return f64::NAN;
        }
        let q = p.as_dvec3();
        self.closed_at(p)
            .and_then(|k| Some(k - self.caps_at(q)?))
            .unwrap_or_else(|| self.tree_at(q))
    }

    /// The caps' winding number at `q` (0 without caps), or `None` where `q` lies on a cap,
    /// where it jumps by one and the closed mesh's integer is not what the grid says.
    fn caps_at(&self, q: DVec3) -> Option<f64> {
        self.caps
            .as_ref()
            .map_or(Some(0.0), |c| c.tree_at_off_surface(q))
    }

    /// The winding number at `p` of the mesh and its caps together (an integer), where the
    /// grid and a short segment decide it: 0 outside the box; a clean cell's integer; in a
    /// cell the surface touches, a clean neighbour's integer plus the signed crossings of
    /// the segment from `p` to that neighbour's centre. `None` where no neighbour is clean or
    /// a crossing is too close to call (at an edge, grazing, or at `p` itself).
    fn closed_at(&self, p: Vec3) -> Option<f64> {
        let cells = self.cells.as_ref()?;
        let q = p.as_dvec3();
        match cells.look_up(q) {
            Cell::Outside => Some(0.0),
            Cell::Clean(k) => Some(k as f64),
            Cell::Dirty => {
                let (c, k) = cells.clean_near(q)?;
                let r = PreparedRay::new(&Ray::segment(p, c.as_vec3() - p, 0.0, 1.0))?;
                let mut crossed = self.crossings(&r)?;
                if let Some(caps) = &self.caps {
                    crossed += caps.crossings(&r)?;
                }
                Some((k as i32 + crossed) as f64)
            }
        }
    }

    /// The signed number of times the segment `r` crosses the triangles: +1 where it runs
    /// along a triangle's area vector (leaving a closed mesh wound outwards), -1 against, so
    /// that the winding number at its start is that at its end plus this. `None` where a
    /// crossing is too close to call: within a millionth of an edge (in barycentric terms),
    /// of the segment's start, or of the triangle's plane in direction.
    fn crossings(&self, r: &PreparedRay) -> Option<i32> {
        if self.nodes.is_empty() {
            return Some(0);
        }
        let (tmax, d) = (r.ray.tmax, r.ray.dir.as_dvec3());
        let mut total = 0;
        let mut stack: Vec<u32> = Vec::with_capacity(64);
        stack.push(0);
        while let Some(i) = stack.pop() {
            if self.boxes[i as usize].intersect(r, tmax).is_none() {
                continue;
            }
            let n = &self.nodes[i as usize];
            if n.count == 0 {
                stack.extend([n.start, n.start + 1]);
                continue;
            }
            for t in &self.corners[n.start as usize..(n.start + n.count) as usize] {
                let tri = Triangle::new(t[0].as_vec3(), t[1].as_vec3(), t[2].as_vec3());
                let Some((at, u, v)) = tri.intersect(r, tmax) else {
                    continue;
                };
                let normal = area_vector(t);
                let along = normal.dot(d);
                let edge = u.min(v).min(1.0 - u - v);
                if at <= 1e-6 * tmax
                    || edge <= 1e-6
                    || along.abs() <= 1e-6 * normal.length() * d.length()
                {
                    return None;
                }
                total += if along > 0.0 { 1 } else { -1 };
            }
        }
        Some(total)
    }

    /// The winding number at `q` by the tree alone.
    fn tree_at(&self, q: DVec3) -> f64 {
        self.sum(q, false).unwrap_or(f64::NAN)
    }

    /// [`WindingNumbers::tree_at`], or `None` where `q` lies on a triangle (its solid angle
    /// there is a hemisphere's, to a millionth).
    fn tree_at_off_surface(&self, q: DVec3) -> Option<f64> {
        self.sum(q, true)
    }

    fn sum(&self, q: DVec3, off_surface: bool) -> Option<f64> {
        if self.nodes.is_empty() {
            return Some(0.0);
        }
        let mut total = 0.0;
        let mut stack: Vec<u32> = Vec::with_capacity(64);
        stack.push(0);
        while let Some(i) = stack.pop() {
            let n = &self.nodes[i as usize];
            let r = n.center - q;
            let d2 = r.length_squared();
            if n.count == 0 && d2 > (self.beta * n.radius).powi(2) {
                total += far_field(n, r, d2);
            } else if n.count == 0 {
                stack.extend([n.start, n.start + 1]);
            } else {
                for t in &self.corners[n.start as usize..(n.start + n.count) as usize] {
                    let omega = solid_angle(t, q);
                    if off_surface && omega.abs() > TWO_PI * (1.0 - 1e-6) {
                        return None;
                    }
                    total += omega / FOUR_PI;
                }
            }
        }
        Some(total)
    }

    /// Whether `p` is inside: its winding number is above one half. The same answer as
    /// `at(p) > 0.5`, sooner: where a clean cell's integer is at least 1 or at most 0 and the
    /// caps are too far to subtend the half that could change it, they are not evaluated.
    pub fn contains(&self, p: Vec3) -> bool {
        if !p.is_finite() {
            return false;
        }
        let q = p.as_dvec3();
        let Some(k) = self.closed_at(p) else {
            return self.tree_at(q) > 0.5;
        };
        let Some(caps) = &self.caps else {
            return k > 0.5;
        };
        if caps.at_most(q) < (k - 0.5).abs() {
            return k > 0.5;
        }
        match caps.tree_at_off_surface(q) {
            Some(lids) => k - lids > 0.5,
            None => self.tree_at(q) > 0.5,
        }
    }

    /// A bound on the size of the winding number at `q`: the triangles' total area over 4π
    /// times the squared distance to the nearest point of the root's ball (infinite inside
    /// it).
    fn at_most(&self, q: DVec3) -> f64 {
        let Some(root) = self.nodes.first() else {
            return 0.0;
        };
        let gap = root.center.distance(q) - root.radius;
        if gap > 0.0 {
            self.area / (FOUR_PI * gap * gap)
        } else {
            f64::INFINITY
        }
    }

    /// [`WindingNumbers::at`] of many points, in parallel, in input order.
    pub fn at_points(
        &self,
        points: &[Vec3],
        options: &BatchOptions,
    ) -> Result<Batched<f64>, BatchError> {
        run_in_space_order(points, options, |&p| p, |&p, _: &mut ()| self.at(p))
    }

    /// [`WindingNumbers::contains`] of many points, in parallel, in input order.
    pub fn contain(
        &self,
        points: &[Vec3],
        options: &BatchOptions,
    ) -> Result<Batched<bool>, BatchError> {
        run_in_space_order(points, options, |&p| p, |&p, _: &mut ()| self.contains(p))
    }

    /// The signed distance from each point to `mesh` (which `tree` and these winding numbers
    /// were built over): the distance to the closest point, negative inside (as Open3D and most
    /// work on signed distance fields define it); NaN for a point that is not finite or an
    /// empty mesh. With the closest points, whose `prim` says the nearest triangle.
    pub fn signed_distances<T: ClosestPointTree + ?Sized>(
        &self,
        tree: &T,
        mesh: &TriangleMesh,
        points: &[Vec3],
        options: &BatchOptions,
    ) -> Result<Batched<(f32, Option<PointHit>)>, BatchError> {
        // Two passes, closest points then inside/outside, so that each keeps its own trees
        // and grid in cache rather than evicting the other's between points.
        let near = closest_points_by(tree, mesh, points, f32::INFINITY, options)?;
        let inside = self.contain(points, options)?;
        let answers = near
            .answers
            .into_iter()
            .zip(inside.answers)
            .map(|(h, inside)| match h {
                Some(c) if inside => (-c.distance, h),
                Some(c) => (c.distance, h),
                None => (f32::NAN, None),
            })
            .collect();
        Ok(Batched {
            answers,
            stats: Default::default(),
        })
    }

    /// Bytes of the tree's moments and its copy of the triangles.
    pub fn bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Moments>()
            + self.corners.len() * std::mem::size_of::<[DVec3; 3]>()
            + self.cells.as_ref().map_or(0, Cells::bytes)
            + self.caps.as_ref().map_or(0, |c| c.bytes())
    }
}

/// The far-field contribution of node `n` at a point `r = center - q` from its centre, `d2`
/// its squared length: the dipole term and the first-moment term of the Taylor expansion of
/// `(x - q) / (4π |x - q|^3)` about the centre.
#[inline]
fn far_field(n: &Moments, r: DVec3, d2: f64) -> f64 {
    let d = d2.sqrt();
    let d3 = d2 * d;
    let dipole = n.area.dot(r) / d3;
    // The gradient of r / |r|^3 is (I - 3 r r^T / |r|^2) / |r|^3.
    let m = &n.first;
    let trace = m.x_axis.x + m.y_axis.y + m.z_axis.z;
    let rmr = r.dot(*m * r);
    let moment = (trace - 3.0 * rmr / d2) / d3;
    (dipole + moment) / FOUR_PI
}

fn leaf_moments(tris: &[[DVec3; 3]], start: u32) -> Moments {
    let areas: Vec<DVec3> = tris.iter().map(area_vector).collect();
    let weights: Vec<f64> = areas.iter().map(|a| a.length()).collect();
    let total: f64 = weights.iter().sum();
    let centroid = |t: &[DVec3; 3]| (t[0] + t[1] + t[2]) / 3.0;
    let center = if total > 0.0 {
        tris.iter()
            .zip(&weights)
            .map(|(t, &w)| centroid(t) * w)
            .sum::<DVec3>()
            / total
    } else {
        tris.iter().map(centroid).sum::<DVec3>() / tris.len() as f64
    };
    let mut first = DMat3::ZERO;
    for (t, a) in tris.iter().zip(&areas) {
        first += outer(*a, centroid(t) - center);
    }
    let radius = tris
        .iter()
        .flatten()
        .map(|c| c.distance(center))
        .fold(0.0, f64::max);
    Moments {
        center,
        radius,
        area: areas.iter().sum(),
        first,
        start,
        count: tris.len() as u32,
    }
}

fn inner_moments(a: &Moments, b: &Moments, first_child: u32) -> Moments {
    let (wa, wb) = (a.area.length(), b.area.length());
    // Weighting the centres by the length of the summed area vectors is a choice (any centre
    // is exact with the moments moved to it); the mean of the children's when both vanish.
    let center = if wa + wb > 0.0 {
        (a.center * wa + b.center * wb) / (wa + wb)
    } else {
        (a.center + b.center) * 0.5
    };
    Moments {
        center,
        radius: (a.radius + a.center.distance(center)).max(b.radius + b.center.distance(center)),
        area: a.area + b.area,
        // Moving a moment to a new centre adds the area vector times the shift.
        first: a.first
            + outer(a.area, a.center - center)
            + b.first
            + outer(b.area, b.center - center),
        start: first_child,
        count: 0,
    }
}

/// The matrix `M` with `M r = a (s · r)`: column j is `a * s_j`.
fn outer(a: DVec3, s: DVec3) -> DMat3 {
    DMat3::from_cols(a * s.x, a * s.y, a * s.z)
}

impl Brute {
    /// The exact generalised winding number of `mesh` at `p`: the sum of every triangle's
    /// solid angle over 4π (the reference for [`WindingNumbers::at`]).
    pub fn winding_number(&self, mesh: &TriangleMesh, p: Vec3) -> f64 {
        if !p.is_finite() {
            return f64::NAN;
        }
        let q = p.as_dvec3();
        mesh.triangles
            .iter()
            .map(|t| solid_angle(&t.v.map(|c| c.as_dvec3()), q))
            .sum::<f64>()
            / FOUR_PI
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BuildOptions, BuilderKind, SplitMix64, Triangle};

    /// A closed sphere of `2 * n * (n - 1)` triangles facing outwards, radius 1 about `c`.
    fn sphere(n: usize, c: Vec3) -> TriangleMesh {
        // Shared corners are computed once (the same index, the same point), so the mesh is
        // watertight in floating point: the seam wraps to column 0 and the poles are exact.
        let at = |i: usize, j: usize| {
            let j = j % n;
            if i == 0 || i == n {
                return c + Vec3::new(0.0, 0.0, if i == 0 { 1.0 } else { -1.0 });
            }
            let (th, ph) = (
                std::f32::consts::PI * i as f32 / n as f32,
                std::f32::consts::TAU * j as f32 / n as f32,
            );
            c + Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos())
        };
        let mut tris = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let (a, b, cc, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                if i + 1 < n {
                    tris.push(Triangle::new(a, b, cc));
                }
                if i > 0 {
                    tris.push(Triangle::new(a, cc, d));
                }
            }
        }
        TriangleMesh::new(tris)
    }

    fn random_points(n: usize, seed: u64, lo: f32, hi: f32) -> Vec<Vec3> {
        let mut rng = SplitMix64::new(seed);
        (0..n)
            .map(|_| {
                Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * (hi - lo)
                    + Vec3::splat(lo)
            })
            .collect()
    }

    #[test]
    fn a_triangles_solid_angle_has_its_orientations_sign() {
        // From below the triangle's plane, its corners run counter-clockwise seen from above.
        let t = [DVec3::ZERO, DVec3::X, DVec3::Y];
        let under = solid_angle(&t, DVec3::new(0.2, 0.2, -1.0));
        assert!(under > 0.0);
        let over = solid_angle(&t, DVec3::new(0.2, 0.2, 1.0));
        assert!((under + over).abs() < 1e-12);
        // An eighth of the sphere: the octant triangle seen from the origin.
        let octant = [DVec3::X, DVec3::Y, DVec3::Z];
        assert!((solid_angle(&octant, DVec3::ZERO) - FOUR_PI / 8.0).abs() < 1e-12);
    }

    #[test]
    fn the_tree_agrees_with_the_exact_sum_and_the_sign_is_right() {
        let mesh = sphere(24, Vec3::new(0.5, -0.25, 0.1));
        for &kind in BuilderKind::ALL {
            let bvh = Bvh::build_primitives(&mesh, &BuildOptions::new(kind)).unwrap();
            let w = WindingNumbers::new(&bvh, &mesh);
            // The error falls as beta^-3: measured at most 0.03 at beta 2 and 3e-4 at beta 8.
            let fine = WindingNumbers::with_beta(&bvh, &mesh, 8.0);
            for p in random_points(400, 3, -2.0, 2.5) {
                let exact = Brute.winding_number(&mesh, p);
                let fast = w.at(p);
                let closer = fine.at(p);
                assert!(
                    (closer - exact).abs() < 1e-3,
                    "{kind} at {p}: {closer} vs {exact}"
                );
                assert!(
                    (fast - exact).abs() < 0.05,
                    "{kind} at {p}: {fast} vs {exact}"
                );
                // The polygonal sphere lies inside the unit one; stay clear of its facets.
                let r = (p - Vec3::new(0.5, -0.25, 0.1)).length();
                if r < 0.95 {
                    assert!(w.contains(p) && (exact - 1.0).abs() < 1e-9, "{kind} {p}");
                } else if r > 1.001 {
                    assert!(!w.contains(p) && exact.abs() < 1e-9, "{kind} {p}");
                }
            }
        }
    }

    #[test]
    fn a_small_hole_changes_the_answer_only_near_it() {
        let whole = sphere(24, Vec3::ZERO);
        let mut holed = whole.clone();
        holed.triangles.remove(100);
        let bvh = Bvh::build_primitives(&holed, &BuildOptions::default()).unwrap();
        let w = WindingNumbers::new(&bvh, &holed);
        let hole = holed.triangles[99].centroid();
        for p in random_points(400, 9, -0.9, 0.9) {
            if p.length() < 0.9 && p.distance(hole) > 0.5 {
                assert!(w.contains(p), "{p}: {}", w.at(p));
            }
        }
    }

    #[test]
    fn signed_distance_is_negative_inside() {
        let mesh = sphere(32, Vec3::ZERO);
        let bvh = Bvh::build_primitives(&mesh, &BuildOptions::default()).unwrap();
        let w = WindingNumbers::new(&bvh, &mesh);
        let points = [Vec3::ZERO, Vec3::new(0.0, 0.0, 3.0), Vec3::NAN];
        let d: Vec<f32> = w
            .signed_distances(&bvh, &mesh, &points, &BatchOptions::threads(2))
            .unwrap()
            .answers
            .iter()
            .map(|a| a.0)
            .collect();
        assert!((d[0] + 1.0).abs() < 0.01, "{}", d[0]);
        assert!((d[1] - 2.0).abs() < 1e-6, "{}", d[1]);
        assert!(d[2].is_nan());
        let inside = w.contain(&points, &BatchOptions::threads(1)).unwrap();
        assert_eq!(inside.answers, vec![true, false, false]);
    }

    /// A cube of side `2 h` about `c`, wound outwards, or inwards when `inward`.
    fn cube(c: Vec3, h: f32, inward: bool) -> Vec<Triangle> {
        let corner = |i: usize| {
            c + Vec3::new(
                if i & 1 == 0 { -h } else { h },
                if i & 2 == 0 { -h } else { h },
                if i & 4 == 0 { -h } else { h },
            )
        };
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let mut tris = Vec::new();
        for q in quads {
            let [a, b, cc, d] = q.map(corner);
            if inward {
                tris.extend([Triangle::new(a, cc, b), Triangle::new(a, d, cc)]);
            } else {
                tris.extend([Triangle::new(a, b, cc), Triangle::new(a, cc, d)]);
            }
        }
        tris
    }

    #[test]
    fn the_grid_and_its_segments_agree_with_the_exact_sum() {
        let mut holed = sphere(20, Vec3::ZERO);
        for i in [40, 200, 201, 333] {
            holed.triangles.remove(i);
        }
        let mut cavity = cube(Vec3::ZERO, 1.0, false);
        cavity.extend(cube(Vec3::splat(0.2), 0.3, true));
        let mut rng = SplitMix64::new(17);
        let mut f = || rng.next_f32();
        let soup: Vec<Triangle> = (0..150)
            .map(|_| {
                let c = Vec3::new(f(), f(), f()) * 2.0 - 1.0;
                let mut e = || (Vec3::new(f(), f(), f()) - 0.5) * 0.8;
                Triangle::new(c, c + e(), c + e())
            })
            .collect();
        let meshes = [
            ("sphere", sphere(20, Vec3::ZERO)),
            ("holed sphere", holed),
            ("cube with a cavity", TriangleMesh::new(cavity)),
            ("soup", TriangleMesh::new(soup)),
        ];
        for (name, mesh) in meshes {
            let bvh = Bvh::build_primitives(&mesh, &BuildOptions::default()).unwrap();
            let w = WindingNumbers::new(&bvh, &mesh);
            let mut points = random_points(1500, 5, -1.4, 1.4);
            // Points just off the surface, where the cells are dirty and segments decide.
            let mut rng = SplitMix64::new(23);
            for t in &mesh.triangles {
                let n = t.normal().normalize_or_zero();
                for s in [-1e-3, 1e-3, 0.02] {
                    let jitter =
                        (Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5) * 0.01;
                    points.push(t.centroid() + n * s + jitter);
                }
            }
            let (mut decided, mut checked) = (0, 0);
            for p in points {
                let exact = Brute.winding_number(&mesh, p);
                let got = w.at(p);
                assert!(
                    (got - exact).abs() < 0.05,
                    "{name} at {p}: {got} vs {exact}"
                );
                if (exact - 0.5).abs() > 0.05 {
                    assert_eq!(
                        w.contains(p),
                        exact > 0.5,
                        "{name} at {p}: {got} vs {exact}"
                    );
                    checked += 1;
                }
                decided += w.closed_at(p).is_some() as usize;
            }
            assert!(checked > 1000, "{name}: {checked}");
            // Most points are decided by the grid or a segment, not the tree.
            assert!(decided > checked / 2, "{name}: {decided} of {checked}");
        }
    }

    #[test]
    fn a_point_on_a_cap_gets_the_trees_answer() {
        // A cube without its top (z = 1): the cap is a fan over the hole, and a point in the
        // hole lies on it, where the caps' number jumps. (The case fuzzing found off by one,
        // fuzz/regressions/query/winding-off-by-one.bin, is replayed by arbor-fuzz's tests;
        // this simpler one is right with or without the guard.)
        let mut tris = cube(Vec3::ZERO, 1.0, false);
        tris.retain(|t| t.v.iter().any(|v| v.z < 1.0));
        let mesh = TriangleMesh::new(tris);
        let bvh = Bvh::build_primitives(&mesh, &BuildOptions::default()).unwrap();
        let w = WindingNumbers::new(&bvh, &mesh);
        for p in [
            Vec3::new(0.3, 0.2, 1.0),
            Vec3::new(-0.7, 0.05, 1.0),
            Vec3::new(0.0, 0.0, 1.0),
        ] {
            let exact = Brute.winding_number(&mesh, p);
            assert!(
                (w.at(p) - exact).abs() < 1e-6,
                "{p}: {} vs {exact}",
                w.at(p)
            );
            // In the hole's plane the open box subtends a hemisphere: one half, exactly.
        }
    }

    #[test]
    fn empty_meshes_and_degenerate_triangles_wind_zero() {
        let empty = TriangleMesh::default();
        let bvh = Bvh::build_primitives(&empty, &BuildOptions::default()).unwrap();
        let w = WindingNumbers::new(&bvh, &empty);
        assert_eq!(w.at(Vec3::ONE), 0.0);
        assert!(w.at(Vec3::NAN).is_nan());
        let flat = TriangleMesh::new(vec![Triangle::new(Vec3::ZERO, Vec3::X, Vec3::X * 2.0); 3]);
        let bvh = Bvh::build_primitives(&flat, &BuildOptions::default()).unwrap();
        let w = WindingNumbers::new(&bvh, &flat);
        assert_eq!(w.at(Vec3::Y), 0.0);
        assert_eq!(Brute.winding_number(&flat, Vec3::Y), 0.0);
    }
}
