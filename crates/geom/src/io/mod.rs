//! Readers and writers for scan files, one file per format.
//!
//! [`read_cloud`] picks the reader from the file's extension (and, where the
//! extension says nothing, its first bytes) and returns a [`CloudFile`]: the
//! [`PointCloud`] plus what `info` reports about the file. Every failure is an
//! [`Error`] that names the file and says what is wrong with it; no reader
//! panics, hangs or allocates more than the file's size justifies.
//!
//! [`read_chunks`] delivers the same points in bounded chunks (see [`chunks`]);
//! the LAS/LAZ, E57, PCD and text whole-file readers are a collect over it,
//! and PLY's shares its decoder (and its origin rule) with it.

mod chunk;
pub mod chunks;
pub mod e57;
pub mod las;
pub mod pcd;
pub mod ply;
pub(crate) mod records;
pub mod text;

use std::path::{Path, PathBuf};

use crate::cloud::PointCloud;

pub use chunk::{ChunkedFile, Colors, PointChunk, Station};
pub use chunks::read_chunks;

/// Everything that can go wrong reading or writing a scan file.
///
/// Each message is whole: [`Error::Io`] prints the operating system's reason and
/// so does not also report it as its `source()`, or every caller that prints a
/// cause chain would say it twice ("No such file … : No such file …").
#[derive(Debug)]
pub enum Error {
    /// The operating system refused (missing file, permissions, a directory).
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The file's content is not valid for its format. `detail` says where
    /// (line, byte offset, field) and what.
    Format { path: PathBuf, detail: String },
    /// The extension or content names no format scan2twin reads.
    Unsupported { path: PathBuf, detail: String },
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Error::Io { path, source } => write!(f, "{}: {source}", path.display()),
            Error::Format { path, detail } | Error::Unsupported { path, detail } => {
                write!(f, "{}: {detail}", path.display())
            }
        }
    }
}

impl std::error::Error for Error {}

impl Error {
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    pub fn format(path: &Path, detail: impl Into<String>) -> Self {
        Error::Format {
            path: path.to_path_buf(),
            detail: detail.into(),
        }
    }

    pub fn unsupported(path: &Path, detail: impl Into<String>) -> Self {
        Error::Unsupported {
            path: path.to_path_buf(),
            detail: detail.into(),
        }
    }

    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            Error::Io { path, .. }
            | Error::Format { path, .. }
            | Error::Unsupported { path, .. } => path,
        }
    }
}

pub type Result<T> = std::result::Result<T, Error>;

/// A scan file as read: the cloud and what the file said about itself.
#[derive(Debug, Clone)]
pub struct CloudFile {
    pub cloud: PointCloud,
    /// Format and variant, e.g. `"PLY binary_little_endian 1.0"`, `"LAS 1.2 pdrf 3 (LAZ)"`.
    pub format: String,
    /// Per-point fields as the file names them, in file order.
    pub fields: Vec<String>,
    /// Records the file holds, including those dropped as invalid (NaN, invalid state).
    pub records: u64,
}

/// The scan formats scan2twin reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CloudFormat {
    Ply,
    Pcd,
    Text,
    Las,
    E57,
}

impl CloudFormat {
    /// The format a file's extension names, if any.
    pub fn from_extension(path: &Path) -> Option<CloudFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "ply" => CloudFormat::Ply,
            "pcd" => CloudFormat::Pcd,
            "xyz" | "pts" | "txt" | "csv" | "asc" => CloudFormat::Text,
            "las" | "laz" => CloudFormat::Las,
            "e57" => CloudFormat::E57,
            _ => return None,
        })
    }
}

/// Checks that `path` is a non-empty regular file before a reader opens it, so
/// that a directory or an empty file gets the same clear error from every format.
pub fn check_input_file(path: &Path) -> Result<u64> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if meta.is_dir() {
        return Err(Error::unsupported(path, "is a directory, not a file"));
    }
    if meta.len() == 0 {
        return Err(Error::format(path, "file is empty"));
    }
    Ok(meta.len())
}

/// What an unknown extension is told.
const UNKNOWN_EXTENSION: &str =
    "unknown scan extension (expected .ply, .pcd, .xyz, .pts, .txt, .csv, .las, .laz or .e57)";

/// Reads any supported scan file.
pub fn read_cloud(path: &Path) -> Result<CloudFile> {
    check_input_file(path)?;
    let format = CloudFormat::from_extension(path)
        .ok_or_else(|| Error::unsupported(path, UNKNOWN_EXTENSION))?;
    match format {
        CloudFormat::Ply => ply::read(path).map(|p| p.file),
        CloudFormat::Pcd => pcd::read(path),
        CloudFormat::Text => text::read(path),
        CloudFormat::Las => las::read(path),
        CloudFormat::E57 => e57::read(path),
    }
}
