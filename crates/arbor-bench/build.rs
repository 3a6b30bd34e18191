//! Tell the peers' code which versions of the peer crates Cargo.lock resolved, so reports name
//! the versions that ran instead of hard-coding them.

fn main() {
    let lock = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../Cargo.lock");
    println!("cargo:rerun-if-changed={}", lock.display());
    let text = std::fs::read_to_string(&lock).unwrap_or_default();
    for (krate, var) in [
        ("obvhs", "ARBOR_OBVHS_VERSION"),
        ("bvh", "ARBOR_BVH_CRATE_VERSION"),
    ] {
        let version = version_of(&text, krate).unwrap_or_else(|| "unknown".into());
        println!("cargo:rustc-env={var}={version}");
    }
}

/// The version of the first `[[package]]` named `krate` in a Cargo.lock.
fn version_of(lock: &str, krate: &str) -> Option<String> {
    let mut lines = lock.lines();
    while let Some(line) = lines.next() {
        if line.trim() == format!("name = \"{krate}\"") {
            let v = lines.next()?.trim().strip_prefix("version = \"")?;
            return Some(v.trim_end_matches('"').to_string());
        }
    }
    None
}
