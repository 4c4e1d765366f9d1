//! Helpers shared by the integration tests: where the third-party test data lives.
#![allow(dead_code)]

use std::path::PathBuf;

/// `tests/data` in this repository (its `MANIFEST.md` gives every file's source and
/// licence), or `$SCAN2TWIN_DATA` for another folder laid out the same way.
pub fn data_dir() -> PathBuf {
    if let Ok(dir) = std::env::var("SCAN2TWIN_DATA") {
        return PathBuf::from(dir);
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data")
}

/// A file under the data directory.
pub fn data(rel: &str) -> PathBuf {
    data_dir().join(rel)
}
pub mod browser;
pub mod cli;
pub mod clouds;
pub mod daemon;
pub mod deviation;
pub mod halls;
pub mod models;
pub mod probes;
pub mod scenes;
pub mod tokens;
pub mod tools;
pub mod truth;
pub mod webhooks;
