//! PLY: ascii, binary little and big endian, as points (and faces for meshes).
// Placeholder: the PLY reader and writer are being written.

use std::path::Path;

use super::{CloudFile, Error, Result};
use crate::cloud::PointCloud;

/// A PLY file as read: the vertices as a cloud, and faces when it has them.
#[derive(Debug, Clone)]
pub struct PlyFile {
    pub file: CloudFile,
    /// Triangles (polygons fan-triangulated) indexing `file.cloud.points`.
    pub faces: Option<Vec<[u32; 3]>>,
}

/// Reads a PLY file.
pub fn read(path: &Path) -> Result<PlyFile> {
    Err(Error::unsupported(path, "PLY reader not built yet"))
}

/// Writes a binary little-endian PLY with the cloud's attributes and sensor origins.
pub fn write(path: &Path, _cloud: &PointCloud) -> Result<()> {
    Err(Error::unsupported(path, "PLY writer not built yet"))
}
