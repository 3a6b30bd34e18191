//! Wavefront OBJ through tobj, with errors that name the file and line.
//!
//! Polygons are fan-triangulated as `v0, vi, vi+1`, so triangle indices follow file order
//! (the benchmark's answers refer to them). tobj reports what went wrong but not where; a
//! reader wrapper counts the lines tobj has consumed when it stops, and for the faults tobj
//! finds only at the end of a group (an index out of range) or not at all (NaN coordinates)
//! a second pass over the text finds the line.

use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use arbor_bvh::{Triangle, Vec3};

use super::{Material, SceneError};

/// The triangles of an OBJ file in file order, with a material index per triangle into
/// `materials` (index 0 is the default material used where the file names none).
#[derive(Clone, Debug, Default)]
pub struct ObjMesh {
    pub triangles: Vec<Triangle>,
    pub material: Vec<u32>,
    pub materials: Vec<Material>,
    pub warnings: Vec<String>,
}

/// Counts the newlines of everything consumed through it.
struct LineCounter<R> {
    inner: R,
    newlines: usize,
    ends_with_newline: bool,
}

impl<R: BufRead> Read for LineCounter<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.count(&buf[..n]);
        Ok(n)
    }
}

impl<R: BufRead> LineCounter<R> {
    fn count(&mut self, bytes: &[u8]) {
        if let Some(&last) = bytes.last() {
            self.newlines += bytes.iter().filter(|&&b| b == b'\n').count();
            self.ends_with_newline = last == b'\n';
        }
    }

    /// The line tobj was reading when it stopped.
    fn current_line(&self) -> usize {
        self.newlines + usize::from(!self.ends_with_newline)
    }
}

impl<R: BufRead> BufRead for LineCounter<R> {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        self.inner.fill_buf()
    }

    fn consume(&mut self, amt: usize) {
        if let Ok(buf) = self.inner.fill_buf() {
            let consumed = buf[..amt.min(buf.len())].to_vec();
            self.count(&consumed);
        }
        self.inner.consume(amt);
    }
}

/// Load an OBJ file. MTL files it names are read from beside it; a missing one is a warning
/// (the default material is used), not an error.
pub fn load_obj(path: &Path) -> Result<ObjMesh, SceneError> {
    let file = super::error::open_regular(path)?;
    let mut reader = LineCounter {
        inner: BufReader::new(file),
        newlines: 0,
        ends_with_newline: true,
    };
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    let mtl_warnings = std::cell::RefCell::new(Vec::new());
    let result = tobj::load_obj_buf(&mut reader, &options, |mtl| {
        let full = dir.join(mtl);
        // Only a regular file: a device or pipe named as a material library would be read
        // forever.
        let r = match super::error::check_regular(&full) {
            Ok(()) => tobj::load_mtl(&full).map_err(|e| e.to_string()),
            Err(SceneError::Io { error, .. }) => Err(error.to_string()),
            Err(SceneError::Invalid { message, .. }) => Err(message),
            Err(e) => Err(e.to_string()),
        };
        r.map_err(|e| {
            mtl_warnings.borrow_mut().push(format!(
                "{}: material library {}: {e}; using the default material",
                path.display(),
                full.display()
            ));
            tobj::LoadError::OpenFileFailed
        })
    });
    let (models, materials) = match result {
        Ok(x) => x,
        Err(e) => return Err(locate_error(path, e, reader.current_line())),
    };
    let mut mesh = ObjMesh {
        warnings: mtl_warnings.into_inner(),
        materials: vec![Material::default()],
        ..Default::default()
    };
    if let Ok(mats) = materials {
        mesh.materials.extend(mats.iter().map(Material::from_mtl));
    }
    // Reserve fallibly: a file of a few GB holds more triangles than memory may.
    let total: usize = models.iter().map(|m| m.mesh.indices.len() / 3).sum();
    if mesh.triangles.try_reserve_exact(total).is_err()
        || mesh.material.try_reserve_exact(total).is_err()
    {
        return Err(SceneError::invalid(
            path,
            format!(
                "{total} triangles need {} MB, more memory than there is",
                total * (std::mem::size_of::<Triangle>() + 4) / 1_000_000
            ),
        ));
    }
    for m in &models {
        let p = &m.mesh.positions;
        if p.iter().any(|x| !x.is_finite()) {
            return Err(locate_non_finite(path));
        }
        let material = m.mesh.material_id.map_or(0, |i| i as u32 + 1);
        let vertex = |i: u32| {
            let i = i as usize * 3;
            Vec3::new(p[i], p[i + 1], p[i + 2])
        };
        for f in m.mesh.indices.chunks_exact(3) {
            mesh.triangles
                .push(Triangle::new(vertex(f[0]), vertex(f[1]), vertex(f[2])));
            mesh.material.push(material);
        }
    }
    if mesh.triangles.is_empty() {
        return Err(SceneError::invalid(
            path,
            "no faces: the file has no triangles to trace",
        ));
    }
    Ok(mesh)
}

/// Turn a tobj error into one that names the line.
fn locate_error(path: &Path, e: tobj::LoadError, line: usize) -> SceneError {
    use tobj::LoadError as E;
    match e {
        E::OpenFileFailed => SceneError::invalid(path, e.to_string()),
        // tobj reads lines as UTF-8 text; anything else (a binary file) fails to read.
        E::ReadError => SceneError::syntax(
            path,
            line,
            "cannot read this line as text (an OBJ file is UTF-8 text; is this a binary file?)",
        ),
        // tobj finds these only when a group ends; find the face that refers out of range.
        E::FaceVertexOutOfBounds | E::FaceTexCoordOutOfBounds | E::FaceNormalOutOfBounds => {
            locate_bad_index(path).unwrap_or_else(|| SceneError::invalid(path, e.to_string()))
        }
        _ => SceneError::syntax(path, line, e.to_string()),
    }
}

fn lines_of(path: &Path) -> impl Iterator<Item = (usize, String)> {
    let file = File::open(path).ok();
    file.into_iter()
        .flat_map(|f| BufReader::new(f).lines().map_while(Result::ok))
        .enumerate()
        .map(|(i, l)| (i + 1, l))
}

/// The first face line with an index outside the records defined before it.
fn locate_bad_index(path: &Path) -> Option<SceneError> {
    let mut counts = [0i64; 3]; // v, vt, vn
    for (n, line) in lines_of(path) {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => counts[0] += 1,
            Some("vt") => counts[1] += 1,
            Some("vn") => counts[2] += 1,
            Some("f") => {
                for w in words {
                    for (k, part) in w.split('/').enumerate().take(3) {
                        let Ok(i) = part.parse::<i64>() else { continue };
                        let resolved = if i < 0 { counts[k] + i + 1 } else { i };
                        if i == 0 || resolved < 1 || resolved > counts[k] {
                            let what = ["vertex", "texture coordinate", "normal"][k];
                            return Some(SceneError::syntax(
                                path,
                                n,
                                format!(
                                    "face refers to {what} {i}, but only {} are defined before this line",
                                    counts[k]
                                ),
                            ));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    None
}

/// The first vertex line with a NaN or infinite coordinate.
fn locate_non_finite(path: &Path) -> SceneError {
    for (n, line) in lines_of(path) {
        let mut words = line.split_whitespace();
        if words.next() == Some("v")
            && words
                .take(3)
                .any(|w| w.parse::<f32>().is_ok_and(|x| !x.is_finite()))
        {
            return SceneError::syntax(path, n, "vertex has a NaN or infinite coordinate");
        }
    }
    SceneError::invalid(path, "a vertex has a NaN or infinite coordinate")
}
