//! Every input of the fuzz corpora that is kept in the repository, through its target's
//! checks: the seed corpora (`fuzz/seeds/TARGET/`) and every crash case a fuzzing run found
//! (`fuzz/regressions/TARGET/`), so a fixed crash stays fixed without a nightly toolchain.

use std::path::PathBuf;

fn inputs(kind: &str, target: &str) -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz")
        .join(kind)
        .join(target);
    let mut files: Vec<PathBuf> = match std::fs::read_dir(&dir) {
        Ok(entries) => entries.map(|e| e.unwrap().path()).collect(),
        Err(_) => Vec::new(),
    };
    files.sort();
    files
}

fn replay(kind: &str) -> usize {
    let mut n = 0;
    for (target, check) in arbor_fuzz::TARGETS {
        for file in inputs(kind, target) {
            let data = std::fs::read(&file).unwrap();
            let result = std::panic::catch_unwind(|| check(&data));
            assert!(result.is_ok(), "{target}: {} fails", file.display());
            n += 1;
        }
    }
    n
}

#[test]
fn the_seed_corpora_pass() {
    let n = replay("seeds");
    // The seeds are committed; an empty folder would test nothing.
    assert!(n >= 20, "only {n} seed inputs");
}

#[test]
fn every_crash_found_stays_fixed() {
    replay("regressions");
}
