use std::path::PathBuf;

/// Why a scene could not be loaded. Every variant about a file names it, and the line where
/// the fault is when there is one.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// (The I/O error is in the message, not a source, so a chain of causes prints it once.)
    #[error("{}: {error}", path.display())]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{}:{line}: {message}", path.display())]
    Syntax {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
    #[error("scene `{0}` has no geometry: nothing to build or render")]
    Empty(String),
    #[error("unknown scene `{0}`: give an .obj file, a .toml scene file, or a built-in (default, seed, soup:N, spheres:N, instances:N[:FILE.obj])")]
    Unknown(String),
    #[error("built-in scene `{spec}`: {message}")]
    BadBuiltin { spec: String, message: String },
}

impl SceneError {
    pub(crate) fn syntax(path: &std::path::Path, line: usize, message: impl Into<String>) -> Self {
        SceneError::Syntax {
            path: path.to_path_buf(),
            line,
            message: message.into(),
        }
    }

    pub(crate) fn invalid(path: &std::path::Path, message: impl Into<String>) -> Self {
        SceneError::Invalid {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

/// Open a file the user named, refusing anything that is not a regular file: a directory
/// gives a confusing read error, and a device or pipe (`/dev/zero`, `/dev/stdin`) never ends,
/// so a loader would read until memory runs out.
pub(crate) fn open_regular(path: &std::path::Path) -> Result<std::fs::File, SceneError> {
    check_regular(path)?;
    std::fs::File::open(path).map_err(|error| SceneError::Io {
        path: path.to_path_buf(),
        error,
    })
}

/// Whether `path` is a regular file, for a reader that opens it itself (see
/// [`open_regular`]).
pub(crate) fn check_regular(path: &std::path::Path) -> Result<(), SceneError> {
    let meta = std::fs::metadata(path).map_err(|error| SceneError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    if meta.is_file() {
        return Ok(());
    }
    let what = if meta.is_dir() {
        "a directory"
    } else {
        "a device, pipe or socket"
    };
    Err(SceneError::invalid(
        path,
        format!("is {what}, not a regular file"),
    ))
}

/// The 1-based line of a byte offset in `text`.
pub(crate) fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}
