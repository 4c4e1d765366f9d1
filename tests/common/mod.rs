//! Helpers shared by the integration tests: where the third-party test data lives.
#![allow(dead_code)]

use std::path::PathBuf;

/// `../shared/data` beside the crate (CI lays it out the same way), or `$SCAN2TWIN_DATA`.
pub fn data_dir() -> PathBuf {
    if let Ok(dir) = std::env::var("SCAN2TWIN_DATA") {
        return PathBuf::from(dir);
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data")
}

/// A file under the data directory.
pub fn data(rel: &str) -> PathBuf {
    data_dir().join(rel)
}
pub mod cli;
pub mod clouds;
pub mod daemon;
pub mod models;
