//! pcd reader.
// Placeholder: being written.

use std::path::Path;

use super::{CloudFile, Error, Result};

/// Reads a pcd file.
pub fn read(path: &Path) -> Result<CloudFile> {
    Err(Error::unsupported(path, "pcd reader not built yet"))
}
