//! A grid of cells that answers most winding-number queries by one look-up.
//!
//! Close the mesh with caps: for every loop of its boundary (the edges its triangles do not
//! pair up, found by exact corner positions), a fan of triangles from the loop's centre. The
//! mesh and its caps together have no boundary, so their winding number is an integer, and it
//! is the same at every point that can reach another without crossing them (Jacobson et al.
//! 2013, section 3). A cell of the grid that no triangle's box (of the mesh or of a cap)
//! touches can reach its face neighbours' like cells, so a flood fill labels the clean cells'
//! connected parts, and one evaluation of the tree at one cell of each part gives its integer.
//! At a point in a clean cell the mesh's own winding number is then that integer less the
//! caps' winding number there (0 for a closed mesh, and small, by a small tree, for small
//! holes). Points in cells the surface touches get the tree's answer
//! ([`super::WindingNumbers`]); points outside the box get 0 less the caps'.
//!
//! On the bunny the surface touches 4.8 % of the grid's 2.1 million cells; from 1.2 times its
//! box, `contains` took 0.15 us a point against 1.5 us by the tree alone (a Rust loop over
//! 50,000 random points, 1 thread).

use std::collections::HashMap;

use glam::{DVec3, Vec3};

use crate::{Aabb, TriangleMesh};

/// What a point's cell says.
pub(crate) enum Cell {
    /// Outside the grid's box: in the unbounded part, whose integer is 0.
    Outside,
    /// In a clean cell whose part has this integer winding number.
    Clean(i8),
    /// In a cell the surface may touch: ask the tree.
    Dirty,
}

/// Marks a cell the surface (or a cap) may touch.
const DIRTY: i8 = i8::MIN;

/// Cells per triangle at most, and in all: enough that the surface touches few of them, few
/// enough that the grid (a byte a cell) stays small beside the tree.
const CELLS_PER_TRIANGLE: usize = 32;
const MAX_CELLS: usize = 1 << 21;
const MIN_CELLS: usize = 4096;

#[derive(Clone, Debug)]
pub(crate) struct Cells {
    min: DVec3,
    max: DVec3,
    /// Cells per unit length, per axis (0 along an axis of zero extent).
    scale: DVec3,
    dims: [usize; 3],
    value: Vec<i8>,
}

impl Cells {
    /// The grid over `bounds` for the mesh's triangles and its caps' (`tris`), each clean
    /// part's integer given by `winding` at one of its cell centres (the mesh's winding
    /// number plus the caps'); a part whose value is not within 0.25 of an integer stays
    /// dirty (the tree's expansion was not accurate enough there).
    pub(crate) fn new<'a>(
        bounds: Aabb,
        tris: impl Iterator<Item = &'a [Vec3; 3]>,
        count: usize,
        winding: impl Fn(DVec3) -> f64,
    ) -> Self {
        let (min, max) = (bounds.min.as_dvec3(), bounds.max.as_dvec3());
        let extent = max - min;
        let cells = (count * CELLS_PER_TRIANGLE).clamp(MIN_CELLS, MAX_CELLS) as f64;
        // A cube's side for that many cells over the box's non-flat axes.
        let flat = extent.to_array().map(|e| e <= 0.0);
        let axes = flat.iter().filter(|f| !**f).count().max(1) as i32;
        let volume: f64 = extent.to_array().iter().filter(|&&e| e > 0.0).product();
        let side = (volume / cells).powf(1.0 / axes as f64);
        let mut dims = [1usize; 3];
        let mut scale = DVec3::ZERO;
        for k in 0..3 {
            if !flat[k] && side > 0.0 {
                dims[k] = ((extent[k] / side).ceil() as usize).clamp(1, 1024);
                scale[k] = dims[k] as f64 / extent[k];
            }
        }
        let mut grid = Cells {
            min,
            max,
            scale,
            dims,
            value: vec![0; dims[0] * dims[1] * dims[2]],
        };
        // Every cell a triangle's box touches (widened by a millionth of a cell for rounding).
        for t in tris {
            let (lo, hi) = (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]));
            let [l, h] = [(lo, -1e-6), (hi, 1e-6)].map(|(p, e)| grid.coords(p.as_dvec3(), e));
            for z in l[2]..=h[2] {
                for y in l[1]..=h[1] {
                    for x in l[0]..=h[0] {
                        let i = grid.index([x, y, z]);
                        grid.value[i] = DIRTY;
                    }
                }
            }
        }
        grid.label_parts(winding);
        grid
    }

    /// The cell coordinates of `p` (clamped to the grid), pushed by `nudge` cells.
    fn coords(&self, p: DVec3, nudge: f64) -> [usize; 3] {
        let c = (p - self.min) * self.scale;
        [0, 1, 2].map(|k| {
            let v = (c[k] + nudge).floor();
            if v.is_nan() || v < 0.0 {
                0
            } else {
                (v as usize).min(self.dims[k] - 1)
            }
        })
    }

    fn index(&self, [x, y, z]: [usize; 3]) -> usize {
        (z * self.dims[1] + y) * self.dims[0] + x
    }

    fn center(&self, [x, y, z]: [usize; 3]) -> DVec3 {
        let c = DVec3::new(x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5);
        let at = |k: usize| {
            if self.scale[k] > 0.0 {
                self.min[k] + c[k] / self.scale[k]
            } else {
                self.min[k]
            }
        };
        DVec3::new(at(0), at(1), at(2))
    }

    /// Flood-fill the clean cells into parts (through shared faces) and give each its
    /// integer.
    fn label_parts(&mut self, winding: impl Fn(DVec3) -> f64) {
        let [nx, ny, nz] = self.dims;
        let mut done = vec![false; self.value.len()];
        let mut part = Vec::new();
        let mut todo = Vec::new();
        for start in 0..self.value.len() {
            if done[start] || self.value[start] == DIRTY {
                continue;
            }
            let seed = [start % nx, (start / nx) % ny, start / (nx * ny)];
            let w = winding(self.center(seed));
            let k = w.round();
            let value = if (w - k).abs() <= 0.25 && k.abs() <= 127.0 {
                k as i8
            } else {
                DIRTY
            };
            part.clear();
            todo.push(seed);
            done[start] = true;
            while let Some(c) = todo.pop() {
                part.push(self.index(c));
                let [x, y, z] = c;
                let mut visit = |n: [usize; 3]| {
                    let i = self.index(n);
                    if !done[i] && self.value[i] != DIRTY {
                        done[i] = true;
                        todo.push(n);
                    }
                };
                if x > 0 {
                    visit([x - 1, y, z]);
                }
                if x + 1 < nx {
                    visit([x + 1, y, z]);
                }
                if y > 0 {
                    visit([x, y - 1, z]);
                }
                if y + 1 < ny {
                    visit([x, y + 1, z]);
                }
                if z > 0 {
                    visit([x, y, z - 1]);
                }
                if z + 1 < nz {
                    visit([x, y, z + 1]);
                }
            }
            for &i in &part {
                self.value[i] = value;
            }
        }
    }

    /// What the cell of `p` says.
    #[inline]
    pub(crate) fn look_up(&self, p: DVec3) -> Cell {
        if p.cmplt(self.min).any() || p.cmpgt(self.max).any() {
            return Cell::Outside;
        }
        match self.value[self.index(self.coords(p, 0.0))] {
            DIRTY => Cell::Dirty,
            k => Cell::Clean(k),
        }
    }

    /// The centre of a clean cell next to `p`'s (of the 26 around it, the nearest to `p`) and
    /// its integer; `None` when none is clean.
    pub(crate) fn clean_near(&self, p: DVec3) -> Option<(DVec3, i8)> {
        let at = self.coords(p, 0.0);
        let mut best: Option<(f64, DVec3, i8)> = None;
        for dz in -1i64..=1 {
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let c = [dx, dy, dz];
                    let mut n = [0usize; 3];
                    let mut inside = true;
                    for k in 0..3 {
                        let v = at[k] as i64 + c[k];
                        inside &= v >= 0 && (v as usize) < self.dims[k];
                        n[k] = v.max(0) as usize;
                    }
                    if !inside {
                        continue;
                    }
                    let k = self.value[self.index(n)];
                    if k == DIRTY {
                        continue;
                    }
                    let center = self.center(n);
                    let d = center.distance_squared(p);
                    if best.is_none_or(|b| d < b.0) {
                        best = Some((d, center, k));
                    }
                }
            }
        }
        best.map(|(_, c, k)| (c, k))
    }

    pub(crate) fn bytes(&self) -> usize {
        self.value.len()
    }
}

/// Triangles that close `mesh`: a fan from the centre of every loop of its boundary, the
/// edges whose two directions its triangles do not use equally often (corners are the same
/// vertex when their positions are bit for bit equal). Each fan is wound so that the mesh's
/// edges and the caps' cancel: together they have no boundary. Empty for a closed mesh.
pub(crate) fn caps(mesh: &TriangleMesh) -> Vec<[Vec3; 3]> {
    let mut ids: HashMap<[u32; 3], u32> = HashMap::new();
    let mut position = Vec::new();
    let mut id = |p: Vec3| {
        // -0.0 and 0.0 are one place.
        let key = (p + Vec3::ZERO).to_array().map(f32::to_bits);
        *ids.entry(key).or_insert_with(|| {
            position.push(p);
            position.len() as u32 - 1
        })
    };
    // The net count of each undirected edge, positive in the direction from its lower id.
    let mut net: HashMap<(u32, u32), i32> = HashMap::new();
    for t in &mesh.triangles {
        let [a, b, c] = t.v.map(&mut id);
        for (from, to) in [(a, b), (b, c), (c, a)] {
            if from < to {
                *net.entry((from, to)).or_default() += 1;
            } else if to < from {
                *net.entry((to, from)).or_default() -= 1;
            }
        }
    }
    // The boundary as directed edges (repeated by multiplicity), walked into loops: every
    // vertex has as many boundary edges out as in, so a walk returns to where it began.
    let mut out: HashMap<u32, Vec<u32>> = HashMap::new();
    let mut edges: Vec<((u32, u32), i32)> = net.into_iter().filter(|&(_, n)| n != 0).collect();
    edges.sort_unstable();
    for ((a, b), n) in edges {
        let (from, to) = if n > 0 { (a, b) } else { (b, a) };
        for _ in 0..n.unsigned_abs() {
            out.entry(from).or_default().push(to);
        }
    }
    let mut starts: Vec<u32> = out.keys().copied().collect();
    starts.sort_unstable();
    let mut caps = Vec::new();
    for start in starts {
        while out.get(&start).is_some_and(|v| !v.is_empty()) {
            let mut ring = vec![start];
            let mut at = start;
            while let Some(next) = out.get_mut(&at).and_then(Vec::pop) {
                at = next;
                if at == start {
                    break;
                }
                ring.push(at);
            }
            let pts: Vec<Vec3> = ring.iter().map(|&i| position[i as usize]).collect();
            let center = pts.iter().copied().sum::<Vec3>() / pts.len() as f32;
            for i in 0..pts.len() {
                let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
                // The loop runs a -> b; the cap's edge runs b -> a to cancel it.
                caps.push([center, b, a]);
            }
        }
    }
    caps
}
