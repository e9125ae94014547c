//! Shared test helpers: locating `../shared/data` (skipped when absent on a user's clone,
//! required under CI) and scratch directories.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// `../shared/data` beside the checkout, or `None` (with a note) when it is absent. Under CI
/// (`CI` set) its absence is a failure: CI must run every test.
pub fn shared_data() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var_os("CI").is_some() {
        panic!("CI is set but {} is missing", dir.display());
    }
    eprintln!("skipping: {} is absent (tests that need the shared caches are skipped)", dir.display());
    None
}

/// The bundled example cache (a copy of mantaflow128 frame 16), always present.
pub fn bundled_frame() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/explosion.0016.vdb")
}

/// A fresh scratch directory under the target directory, unique to `name`.
pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
