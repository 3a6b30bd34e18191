//! `arbor._arbor`: the compiled half of the Python package. The Python half
//! (`python/arbor/__init__.py`) turns whatever arrays the caller passes into contiguous
//! `(n, 3)` float32 arrays and back into the caller's leading shape; this half checks the
//! mesh, builds the trees and answers queries with the GIL released, on all cores or on
//! `threads`.
//!
//! A mesh keeps two trees over its triangles, built from one binary tree: the 8-wide tree
//! with triangles in SIMD blocks for rays and closest points (the fastest arbor has), and the
//! binary tree itself for all hits along a ray and, built on first use, the winding-number
//! tree and grid for inside/outside and signed distance.

use arbor_bvh::{
    BatchError, BatchOptions, Batched, BuildOptions, BuilderKind, Bvh, Isa, PointHit, Query, Ray,
    Triangle, TriangleBlocks, TriangleMesh, Vec3, WideBvh, WindingNumbers,
};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use rayon::prelude::*;
use std::borrow::Cow;
use std::sync::OnceLock;

/// A triangle mesh with its trees, ready for queries.
#[pyclass(module = "arbor._arbor", frozen)]
struct Mesh {
    mesh: TriangleMesh,
    bvh: Bvh,
    wide: WideBvh<8, TriangleBlocks>,
    /// Built on the first inside/outside or signed-distance query.
    winding: OnceLock<WindingNumbers>,
    builder: BuilderKind,
}

/// Rows of an `(n, 3)` array as points (read straight from memory when it is contiguous).
fn points(a: &PyReadonlyArray2<'_, f32>, what: &str) -> PyResult<Vec<Vec3>> {
    let v = a.as_array();
    if v.ncols() != 3 {
        return Err(PyValueError::new_err(format!(
            "{what} must have shape (n, 3), not {:?}",
            v.shape()
        )));
    }
    if let Some(flat) = v.as_slice() {
        return Ok(flat
            .chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect());
    }
    Ok(v.rows()
        .into_iter()
        .map(|r| Vec3::new(r[0], r[1], r[2]))
        .collect())
}

/// Rows of `(n, 3)` floats, flat.
type Flat<'a> = Cow<'a, [f32]>;

/// The rows of `origins` and `directions` as flat `[x, y, z, ...]` floats (borrowed when the
/// arrays are contiguous, as the Python wrapper makes them), checked to pair up.
fn ray_arrays<'a>(
    origins: &'a PyReadonlyArray2<'_, f32>,
    directions: &'a PyReadonlyArray2<'_, f32>,
    tmin: f32,
    tmax: f32,
) -> PyResult<(Flat<'a>, Flat<'a>)> {
    let flat = |a: &'a PyReadonlyArray2<'_, f32>, what: &str| -> PyResult<Flat<'a>> {
        match a.as_slice() {
            Ok(s) if a.as_array().ncols() == 3 => Ok(Cow::Borrowed(s)),
            _ => Ok(Cow::Owned(
                points(a, what)?.iter().flat_map(|p| p.to_array()).collect(),
            )),
        }
    };
    let (o, d) = (flat(origins, "origins")?, flat(directions, "directions")?);
    if o.len() != d.len() {
        return Err(PyValueError::new_err(format!(
            "{} origins but {} directions",
            o.len() / 3,
            d.len() / 3
        )));
    }
    if tmin.is_nan() || tmax.is_nan() {
        return Err(PyValueError::new_err("tmin and tmax must not be NaN"));
    }
    Ok((o, d))
}

/// Rays a task traces at once: the batch queries' run (`MAX_CHUNK` in arbor-bvh), small
/// enough that its rays and answers stay in the L1 and L2 caches.
const RUN: usize = 1024;

/// Flat origins and directions in runs of [`RUN`] rays, in parallel. Each run's rays are
/// made, traced and unpacked by one task, straight into the output arrays, so a query holds
/// no array of all its rays or all its answers: for a million rays that was 56 MB of fresh
/// memory, whose page faults did not scale across threads.
fn runs<'a>(
    o: &'a [f32],
    d: &'a [f32],
) -> impl IndexedParallelIterator<Item = (&'a [f32], &'a [f32])> {
    o.par_chunks(3 * RUN).zip(d.par_chunks(3 * RUN))
}

/// The rays of flat origins and directions (one run's, or all of them).
fn rays_of((o, d): (&[f32], &[f32]), tmin: f32, tmax: f32) -> Vec<Ray> {
    o.chunks_exact(3)
        .zip(d.chunks_exact(3))
        .map(|(o, d)| Ray::segment(Vec3::from_slice(o), Vec3::from_slice(d), tmin, tmax))
        .collect()
}

/// [`ray_arrays`] as rays, for the queries that are not timed against peers.
fn rays(
    origins: &PyReadonlyArray2<'_, f32>,
    directions: &PyReadonlyArray2<'_, f32>,
    tmin: f32,
    tmax: f32,
) -> PyResult<Vec<Ray>> {
    let (o, d) = ray_arrays(origins, directions, tmin, tmax)?;
    Ok(rays_of((&o, &d), tmin, tmax))
}

/// Run `work` with the GIL released, on the pool `opts` asks for, so that making the rays,
/// tracing them and unpacking the answers all run on the threads the caller asked for.
fn on_pool<T: Send>(
    py: Python<'_>,
    opts: &BatchOptions,
    work: impl Send + FnOnce() -> T,
) -> PyResult<T> {
    py.allow_threads(|| opts.install(work))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

fn options(threads: Option<usize>) -> PyResult<BatchOptions> {
    match threads {
        None => Ok(BatchOptions::default()),
        Some(0) => Err(PyValueError::new_err("threads must be at least 1")),
        Some(n) => Ok(BatchOptions::threads(n)),
    }
}

/// Run a batch query with the GIL released; its answers, or its error as a `RuntimeError`.
fn released<T: Send>(
    py: Python<'_>,
    query: impl Send + FnOnce() -> Result<Batched<T>, BatchError>,
) -> PyResult<Vec<T>> {
    py.allow_threads(query)
        .map(|b| b.answers)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// `(n, k)` floats as a numpy array.
fn matrix<'py, T: numpy::Element>(py: Python<'py>, k: usize, v: Vec<T>) -> Bound<'py, PyArray2<T>> {
    let n = v.len() / k;
    Array2::from_shape_vec((n, k), v)
        .expect("k values a row")
        .into_pyarray(py)
}

impl Mesh {
    /// The winding-number tree, built on first use (with the GIL released).
    fn winding(&self, py: Python<'_>) -> &WindingNumbers {
        py.allow_threads(|| {
            self.winding
                .get_or_init(|| WindingNumbers::new(&self.bvh, &self.mesh))
        })
    }
}

#[pymethods]
impl Mesh {
    /// Check the mesh and build its trees. `vertices` is `(n, 3)` float32, `faces` `(m, 3)`
    /// int64 (the Python wrapper converts); `builder` names one of arbor's builders.
    #[new]
    fn new(
        py: Python<'_>,
        vertices: PyReadonlyArray2<'_, f32>,
        faces: PyReadonlyArray2<'_, i64>,
        builder: &str,
    ) -> PyResult<Self> {
        let builder: BuilderKind = builder.parse().map_err(PyValueError::new_err)?;
        let v = points(&vertices, "vertices")?;
        if let Some(i) = v.iter().position(|p| !p.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "vertex {i} is not finite: {:?}",
                v[i].to_array()
            )));
        }
        let f = faces.as_array();
        if f.ncols() != 3 {
            return Err(PyValueError::new_err(format!(
                "faces must have shape (m, 3), not {:?}",
                f.shape()
            )));
        }
        let mut triangles = Vec::with_capacity(f.nrows());
        for (k, row) in f.rows().into_iter().enumerate() {
            let mut corner = [Vec3::ZERO; 3];
            for (c, &index) in corner.iter_mut().zip(row.iter()) {
                *c = usize::try_from(index)
                    .ok()
                    .and_then(|i| v.get(i).copied())
                    .ok_or_else(|| {
                        PyValueError::new_err(format!(
                            "face {k} refers to vertex {index}, outside the {} vertices",
                            v.len()
                        ))
                    })?;
            }
            triangles.push(Triangle::new(corner[0], corner[1], corner[2]));
        }
        let mesh = TriangleMesh::new(triangles);
        let (bvh, wide) = py
            .allow_threads(|| {
                let bvh = Bvh::build_primitives(&mesh, &BuildOptions::new(builder))?;
                let wide = WideBvh::<8, TriangleBlocks>::over_triangles(
                    &bvh,
                    &mesh.triangles,
                    Isa::best(),
                );
                Ok::<_, arbor_bvh::BuildError>((bvh, wide))
            })
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self {
            mesh,
            bvh,
            wide,
            winding: OnceLock::new(),
            builder,
        })
    }

    /// Number of triangles.
    #[getter]
    fn triangles(&self) -> usize {
        self.mesh.triangles.len()
    }

    /// The builder's name.
    #[getter]
    fn builder(&self) -> &'static str {
        self.builder.name()
    }

    /// Bytes of the trees and their copy of the triangles.
    #[getter]
    fn nbytes(&self) -> usize {
        self.bvh.bytes() + self.wide.bytes() + self.winding.get().map_or(0, |w| w.bytes())
    }

    /// Closest hits: `(t, prim, uv)` with `t` inf and `prim` -1 on a miss.
    #[pyo3(signature = (origins, directions, tmin, tmax, threads=None))]
    #[allow(clippy::type_complexity)]
    fn intersect<'py>(
        &self,
        py: Python<'py>,
        origins: PyReadonlyArray2<'py, f32>,
        directions: PyReadonlyArray2<'py, f32>,
        tmin: f32,
        tmax: f32,
        threads: Option<usize>,
    ) -> PyResult<(
        Bound<'py, PyArray1<f32>>,
        Bound<'py, PyArray1<i64>>,
        Bound<'py, PyArray2<f32>>,
    )> {
        let (o, d) = ray_arrays(&origins, &directions, tmin, tmax)?;
        let opts = options(threads)?;
        let (t, prim, uv) = on_pool(py, &opts, || {
            let n = o.len() / 3;
            let (mut t, mut prim, mut uv) = (vec![0f32; n], vec![0i64; n], vec![0f32; 2 * n]);
            runs(&o, &d)
                .zip(t.par_chunks_mut(RUN))
                .zip(prim.par_chunks_mut(RUN))
                .zip(uv.par_chunks_mut(2 * RUN))
                .for_each(|(((rays, t), prim), uv)| {
                    let rays = rays_of(rays, tmin, tmax);
                    let mut hits = [None; RUN];
                    let hits = &mut hits[..rays.len()];
                    self.wide.closest_hits_into(&self.mesh, &rays, hits);
                    for (((h, t), prim), uv) in
                        hits.iter().zip(t).zip(prim).zip(uv.chunks_exact_mut(2))
                    {
                        match h {
                            Some(h) => {
                                (*t, *prim) = (h.t, h.prim as i64);
                                uv.copy_from_slice(&[h.u, h.v]);
                            }
                            None => (*t, *prim) = (f32::INFINITY, -1),
                        }
                    }
                });
            (t, prim, uv)
        })?;
        Ok((t.into_pyarray(py), prim.into_pyarray(py), matrix(py, 2, uv)))
    }

    /// Whether each ray hits anything within `[tmin, tmax]`.
    #[pyo3(signature = (origins, directions, tmin, tmax, threads=None))]
    fn occluded<'py>(
        &self,
        py: Python<'py>,
        origins: PyReadonlyArray2<'py, f32>,
        directions: PyReadonlyArray2<'py, f32>,
        tmin: f32,
        tmax: f32,
        threads: Option<usize>,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let (o, d) = ray_arrays(&origins, &directions, tmin, tmax)?;
        let opts = options(threads)?;
        let answers = on_pool(py, &opts, || {
            let mut hit = vec![false; o.len() / 3];
            runs(&o, &d)
                .zip(hit.par_chunks_mut(RUN))
                .for_each(|(rays, hit)| {
                    let rays = rays_of(rays, tmin, tmax);
                    self.wide.any_hits_into(&self.mesh, &rays, hit);
                });
            hit
        })?;
        Ok(answers.into_pyarray(py))
    }

    /// Every hit of each ray, nearest first, at most `max_hits` a ray: flat arrays
    /// `(ray, prim, t)`.
    #[pyo3(signature = (origins, directions, tmin, tmax, max_hits, threads=None))]
    #[allow(clippy::type_complexity, clippy::too_many_arguments)]
    fn intersect_all<'py>(
        &self,
        py: Python<'py>,
        origins: PyReadonlyArray2<'py, f32>,
        directions: PyReadonlyArray2<'py, f32>,
        tmin: f32,
        tmax: f32,
        max_hits: usize,
        threads: Option<usize>,
    ) -> PyResult<(
        Bound<'py, PyArray1<i64>>,
        Bound<'py, PyArray1<i64>>,
        Bound<'py, PyArray1<f32>>,
    )> {
        let rays = rays(&origins, &directions, tmin, tmax)?;
        let opts = options(threads)?;
        let answers = released(py, || {
            self.bvh.all_hits_batch(&self.mesh, &rays, max_hits, &opts)
        })?;
        let total = answers.iter().map(Vec::len).sum();
        let (mut ray, mut prim, mut t) = (
            Vec::with_capacity(total),
            Vec::with_capacity(total),
            Vec::with_capacity(total),
        );
        for (i, hits) in answers.iter().enumerate() {
            for h in hits {
                ray.push(i as i64);
                prim.push(h.prim as i64);
                t.push(h.t);
            }
        }
        Ok((
            ray.into_pyarray(py),
            prim.into_pyarray(py),
            t.into_pyarray(py),
        ))
    }

    /// The nearest point of the mesh to each point, within `max_distance`:
    /// `(point, distance, prim, uv)`, with NaN, inf and -1 where nothing lies that near.
    #[pyo3(signature = (points, max_distance, threads=None))]
    #[allow(clippy::type_complexity)]
    fn closest_point<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f32>,
        max_distance: f32,
        threads: Option<usize>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray1<f32>>,
        Bound<'py, PyArray1<i64>>,
        Bound<'py, PyArray2<f32>>,
    )> {
        let p = self::points(&points, "points")?;
        let opts = options(threads)?;
        let answers = released(py, || {
            self.wide
                .closest_points(&self.mesh, &p, max_distance, &opts)
        })?;
        let n = answers.len();
        let mut point = Vec::with_capacity(3 * n);
        let (mut distance, mut prim, mut uv) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(2 * n),
        );
        for a in &answers {
            let h = a.unwrap_or(PointHit {
                point: Vec3::NAN,
                distance: f32::INFINITY,
                prim: u32::MAX,
                u: f32::NAN,
                v: f32::NAN,
            });
            point.extend(h.point.to_array());
            distance.push(h.distance);
            prim.push(if a.is_some() { h.prim as i64 } else { -1 });
            uv.extend([h.u, h.v]);
        }
        Ok((
            matrix(py, 3, point),
            distance.into_pyarray(py),
            prim.into_pyarray(py),
            matrix(py, 2, uv),
        ))
    }

    /// Generalised winding numbers at points (1 inside a closed mesh, 0 outside).
    #[pyo3(signature = (points, threads=None))]
    fn winding_number<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f32>,
        threads: Option<usize>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p = self::points(&points, "points")?;
        let opts = options(threads)?;
        let w = self.winding(py);
        Ok(released(py, || w.at_points(&p, &opts))?.into_pyarray(py))
    }

    /// Whether each point is inside (winding number above one half).
    #[pyo3(signature = (points, threads=None))]
    fn contains<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f32>,
        threads: Option<usize>,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let p = self::points(&points, "points")?;
        let opts = options(threads)?;
        let w = self.winding(py);
        Ok(released(py, || w.contain(&p, &opts))?.into_pyarray(py))
    }

    /// Signed distances, negative inside.
    #[pyo3(signature = (points, threads=None))]
    fn signed_distance<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f32>,
        threads: Option<usize>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let p = self::points(&points, "points")?;
        let opts = options(threads)?;
        let w = self.winding(py);
        let answers = released(py, || w.signed_distances(&self.wide, &self.mesh, &p, &opts))?;
        let d: Vec<f32> = answers.iter().map(|a| a.0).collect();
        Ok(d.into_pyarray(py))
    }
}

/// The builders a mesh can be built with.
#[pyfunction]
fn builders() -> Vec<&'static str> {
    BuilderKind::ALL.iter().map(|b| b.name()).collect()
}

#[pymodule]
fn _arbor(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Mesh>()?;
    m.add_function(wrap_pyfunction!(builders, m)?)?;
    Ok(())
}
