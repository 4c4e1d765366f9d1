//! A whole scan file in memory: mapped when large, read when small.
//!
//! Shared by the PLY, PCD and text readers: the whole-file PLY reader parses
//! one byte slice (so every bounds check is against the real file size), the
//! streaming readers map the file or read its head and then stream the body.

use std::path::Path;

use crate::io::{Error, Result};

/// Below this, a plain read is as fast as mapping and needs no `unsafe`.
const MAP_FROM_BYTES: u64 = 4 << 20;

/// The bytes of a file.
pub(crate) enum FileBytes {
    Mapped(memmap2::Mmap),
    Owned(Vec<u8>),
}

impl std::ops::Deref for FileBytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            FileBytes::Mapped(map) => map,
            FileBytes::Owned(bytes) => bytes,
        }
    }
}

impl FileBytes {
    /// Hands the pages of `from..to` back to the kernel once they were read
    /// (mapped files only: the resident set then stays bounded while a large
    /// file is walked once). Returns how far pages were released (page-aligned,
    /// at most `to`; `from` when nothing was).
    pub(crate) fn release(&self, from: usize, to: usize) -> usize {
        let FileBytes::Mapped(map) = self else {
            return from;
        };
        const PAGE: usize = 4096;
        let start = from - from % PAGE;
        let end = to.min(map.len());
        let end = end - end % PAGE;
        if end <= start {
            return from;
        }
        // SAFETY: the map is a read-only shared mapping of a file; dropping its
        // pages only makes a later access read them from the file again (the
        // reader never touches them again), it cannot change what is read.
        let _ = unsafe {
            map.unchecked_advise_range(memmap2::UncheckedAdvice::DontNeed, start, end - start)
        };
        end
    }
}

/// Like [`load`], for one pass over a large file: mapped without reading it in
/// up front, with sequential read-ahead, so [`FileBytes::release`] can keep the
/// resident set small.
pub(crate) fn load_streaming(path: &Path) -> Result<FileBytes> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    if len == 0 {
        return Err(Error::format(path, "file is empty"));
    }
    if len >= MAP_FROM_BYTES {
        // SAFETY: as in `load`: read-only, and the daemon reads only settled files.
        if let Ok(map) = unsafe { memmap2::MmapOptions::new().map(&file) } {
            let _ = map.advise(memmap2::Advice::Sequential);
            return Ok(FileBytes::Mapped(map));
        }
    }
    std::fs::read(path)
        .map(FileBytes::Owned)
        .map_err(|e| Error::io(path, e))
}

/// Loads `path`; an empty file is a format error, since no scan format allows it.
pub(crate) fn load(path: &Path) -> Result<FileBytes> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    if len == 0 {
        return Err(Error::format(path, "file is empty"));
    }
    if len >= MAP_FROM_BYTES {
        // SAFETY: the map is read-only and dropped before the reader returns.
        // Its one hazard is another process truncating the file while we read
        // it (the access would fault); the daemon only reads scans whose size
        // has settled (DESIGN.md, inbox), and a mapped read of large scans
        // avoids copying hundreds of megabytes.
        // `populate` maps the whole file in one call instead of one page fault
        // per 4 KiB page as the decoder walks it (about a third of a read).
        if let Ok(map) = unsafe { memmap2::MmapOptions::new().populate().map(&file) } {
            return Ok(FileBytes::Mapped(map));
        }
    }
    std::fs::read(path)
        .map(FileBytes::Owned)
        .map_err(|e| Error::io(path, e))
}

/// The first `max` bytes of `path` (all of a shorter file), for parsing a
/// header without loading the body.
pub(crate) fn head(path: &Path, max: usize) -> Result<Vec<u8>> {
    use std::io::Read;
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut head = Vec::new();
    file.take(max as u64)
        .read_to_end(&mut head)
        .map_err(|e| Error::io(path, e))?;
    if head.is_empty() {
        return Err(Error::format(path, "file is empty"));
    }
    Ok(head)
}

/// `path` opened and positioned at byte `offset`, for streaming its body.
pub(crate) fn open_at(path: &Path, offset: usize) -> Result<std::fs::File> {
    use std::io::Seek;
    let mut file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    file.seek(std::io::SeekFrom::Start(offset as u64))
        .map_err(|e| Error::io(path, e))?;
    Ok(file)
}
