//! What the integration tests share: where the shared scenes are.

use std::path::PathBuf;

/// The shared scenes (`ARBOR_SCENES`, else `../shared/scenes` beside the repository), or
/// `None`, said aloud, when they are absent.
pub fn scenes_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("ARBOR_SCENES")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scenes")
        });
    if dir.join("suzanne.obj").exists() {
        Some(dir)
    } else {
        eprintln!(
            "SKIPPED: the shared scenes are not at {} (set ARBOR_SCENES); nothing was checked",
            dir.display()
        );
        None
    }
}
