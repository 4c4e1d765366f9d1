//! e57 reader.
// Placeholder: being written.

use std::path::Path;

use super::{CloudFile, Error, Result};

/// Reads a e57 file.
pub fn read(path: &Path) -> Result<CloudFile> {
    Err(Error::unsupported(path, "e57 reader not built yet"))
}
