//! Reading any scan file in chunks, for files that do not fit in memory: the
//! dispatch by format of [`read_chunks`] and [`expected_points`].
//!
//! The chunk types live in [`super::chunk`] (re-exported here), the decoding in
//! each format's module.

use std::path::Path;

pub use super::chunk::{ChunkedFile, Colors, PointChunk, Station, DEFAULT_CHUNK_POINTS};
use super::{CloudFormat, Result};

/// Reads any supported scan file, handing `on_chunk` chunks of at most
/// `chunk_points` points (0 means [`DEFAULT_CHUNK_POINTS`]) in file order.
///
/// Every format decodes chunk by chunk in bounded memory, except PCD's
/// `binary_compressed`, which is one LZF block by the format: it is
/// decompressed whole, then handed over in chunks.
pub fn read_chunks(
    path: &Path,
    chunk_points: usize,
    on_chunk: &mut dyn FnMut(PointChunk) -> Result<()>,
) -> Result<ChunkedFile> {
    let chunk_points = if chunk_points == 0 {
        DEFAULT_CHUNK_POINTS
    } else {
        chunk_points
    };
    super::check_input_file(path)?;
    match CloudFormat::from_extension(path) {
        Some(CloudFormat::Las) => super::las::read_chunks(path, chunk_points, on_chunk),
        Some(CloudFormat::E57) => super::e57::read_chunks(path, chunk_points, on_chunk),
        Some(CloudFormat::Ply) => super::ply::read_chunks(path, chunk_points, on_chunk),
        Some(CloudFormat::Pcd) => super::pcd::read_chunks(path, chunk_points, on_chunk),
        Some(CloudFormat::Text) => super::text::read_chunks(path, chunk_points, on_chunk),
        None => Err(super::Error::unsupported(path, super::UNKNOWN_EXTENSION)),
    }
}

/// How many points the file's header claims, for progress (`None` when the
/// header cannot be read: the read itself then reports what is wrong). Text
/// files have no header: theirs is an estimate from the first lines' length.
pub fn expected_points(path: &Path) -> Option<u64> {
    match CloudFormat::from_extension(path)? {
        CloudFormat::Las => super::las::claimed_points(path),
        CloudFormat::E57 => super::e57::claimed_points(path),
        CloudFormat::Ply => super::ply::claimed_vertices(path),
        CloudFormat::Pcd => super::pcd::claimed_points(path),
        CloudFormat::Text => super::text::estimated_points(path),
    }
}
