//! dae model reader.
// Placeholder: being written.

use std::path::Path;

use super::RawMesh;
use crate::io::{Error, Result};

/// Reads a dae model file in its own units and axes.
pub fn read(path: &Path) -> Result<RawMesh> {
    Err(Error::unsupported(path, "dae reader not built yet"))
}
