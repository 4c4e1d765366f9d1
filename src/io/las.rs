//! las reader.
// Placeholder: being written.

use std::path::Path;

use super::{CloudFile, Error, Result};

/// Reads a las file.
pub fn read(path: &Path) -> Result<CloudFile> {
    Err(Error::unsupported(path, "las reader not built yet"))
}
