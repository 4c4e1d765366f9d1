//! text reader.
// Placeholder: being written.

use std::path::Path;

use super::{CloudFile, Error, Result};

/// Reads a text file.
pub fn read(path: &Path) -> Result<CloudFile> {
    Err(Error::unsupported(path, "text reader not built yet"))
}
