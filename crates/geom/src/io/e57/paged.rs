//! E57's physical layout: the file is pages (usually 1 KiB) whose last 4 bytes are
//! a CRC-32C of the rest. [`PagedFile`] reads *logical* byte ranges (page data
//! without the checksums), checking every page it touches — many pages at a time,
//! their checksums in parallel — so a corrupt page is an error, never silently
//! wrong points.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};

use rayon::prelude::*;

/// Bytes of checksum at the end of every page.
const CHECKSUM_BYTES: u64 = 4;

/// The fixed E57 file header: signature, version, lengths, page size.
const HEADER_BYTES: usize = 48;

/// Largest page size accepted (the standard's pages are 1 KiB).
const MAX_PAGE_BYTES: u64 = 1 << 20;

/// What the 48-byte header says.
#[derive(Debug, Clone, Copy)]
pub(super) struct FileHeader {
    pub xml_physical_offset: u64,
    pub xml_logical_length: u64,
    pub page_bytes: u64,
}

/// An open E57 file, read by logical offset.
pub(super) struct PagedFile {
    file: File,
    page_bytes: u64,
    pages: u64,
    /// Physical pages of the last read, kept so its memory is reused.
    scratch: Vec<u8>,
}

impl PagedFile {
    /// Opens the file and checks what its header says about its pages.
    pub fn open(file: File, file_len_bytes: u64) -> Result<(PagedFile, FileHeader), String> {
        let mut file = file;
        let mut h = [0u8; HEADER_BYTES];
        file.read_exact(&mut h).map_err(|_| {
            format!("file is truncated: {file_len_bytes} bytes, shorter than the E57 header")
        })?;
        if &h[..8] != b"ASTM-E57" {
            return Err(format!(
                "not an E57 file: it starts with \"{}\", not \"ASTM-E57\"",
                h[..8].escape_ascii()
            ));
        }
        let u64_at = |at: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&h[at..at + 8]);
            u64::from_le_bytes(b)
        };
        let header = FileHeader {
            xml_physical_offset: u64_at(24),
            xml_logical_length: u64_at(32),
            page_bytes: u64_at(40),
        };
        let page_bytes = header.page_bytes;
        if page_bytes <= CHECKSUM_BYTES || page_bytes > MAX_PAGE_BYTES {
            return Err(format!(
                "header gives an impossible page size of {page_bytes} bytes"
            ));
        }
        if !file_len_bytes.is_multiple_of(page_bytes) {
            return Err(format!(
                "file is truncated: its {file_len_bytes} bytes are not a whole number of {page_bytes}-byte pages"
            ));
        }
        let pages = file_len_bytes / page_bytes;
        Ok((
            PagedFile {
                file,
                page_bytes,
                pages,
                scratch: Vec::new(),
            },
            header,
        ))
    }

    /// Data bytes per page.
    fn data_bytes(&self) -> u64 {
        self.page_bytes - CHECKSUM_BYTES
    }

    /// The logical offset of a physical one.
    pub fn logical(&self, physical: u64) -> u64 {
        physical - physical / self.page_bytes * CHECKSUM_BYTES
    }

    /// Logical bytes in the file.
    pub fn logical_len(&self) -> u64 {
        self.pages * self.data_bytes()
    }

    /// Appends the logical bytes `start..start + len` to `out`, checking the CRC
    /// of every page they touch.
    pub fn read_logical(&mut self, start: u64, len: u64, out: &mut Vec<u8>) -> Result<(), String> {
        if len == 0 {
            return Ok(());
        }
        let end = start
            .checked_add(len)
            .filter(|&e| e <= self.logical_len())
            .ok_or_else(|| {
                format!(
                    "file is truncated: data at logical bytes {start}..{} lie past its end ({} bytes)",
                    start.saturating_add(len),
                    self.logical_len()
                )
            })?;
        let data = self.data_bytes();
        let (first_page, last_page) = (start / data, (end - 1) / data);
        let mut pages = std::mem::take(&mut self.scratch);
        pages.resize(((last_page - first_page + 1) * self.page_bytes) as usize, 0);
        let result = self.check_and_copy(&mut pages, first_page, start, end, out);
        self.scratch = pages;
        result
    }

    /// [`PagedFile::read_logical`] once the range is known to lie in the file.
    fn check_and_copy(
        &mut self,
        pages: &mut [u8],
        first_page: u64,
        start: u64,
        end: u64,
        out: &mut Vec<u8>,
    ) -> Result<(), String> {
        let data = self.data_bytes();
        let last_page = (end - 1) / data;
        self.file
            .seek(SeekFrom::Start(first_page * self.page_bytes))
            .and_then(|_| self.file.read_exact(pages))
            .map_err(|e| format!("cannot read pages {first_page}..={last_page}: {e}"))?;
        let page_bytes = self.page_bytes as usize;
        if let Some((k, expected, actual)) = pages
            .par_chunks(page_bytes)
            .enumerate()
            .find_map_first(|(k, page)| {
                let (body, sum) = page.split_at(page_bytes - CHECKSUM_BYTES as usize);
                let actual = crc32c(body).to_be_bytes();
                (sum != actual).then(|| (k as u64, [sum[0], sum[1], sum[2], sum[3]], actual))
            })
        {
            let page = first_page + k;
            return Err(format!(
                "page {page} (bytes {}..{}) has an invalid checksum (CRC-32C stored {:08x}, computed {:08x}): the file is corrupt",
                page * self.page_bytes,
                (page + 1) * self.page_bytes,
                u32::from_be_bytes(expected),
                u32::from_be_bytes(actual)
            ));
        }
        out.reserve((end - start) as usize);
        let mut at = start;
        while at < end {
            let page = at / data;
            let in_page = at % data;
            let take = (data - in_page).min(end - at);
            let from = ((page - first_page) * self.page_bytes + in_page) as usize;
            out.extend_from_slice(&pages[from..from + take as usize]);
            at += take;
        }
        Ok(())
    }
}

/// CRC-32C (Castagnoli): the CPU's instruction where it has one (SSE 4.2 on
/// x86-64, about 5× faster), else slicing by 8.
///
/// Kept rather than the `crc32c` crate (0.6.9, runtime dispatch) because on
/// E57's 1 KiB pages the crate is slower: 256 MiB of 1 020-byte page bodies,
/// one call per page, release build, x86-64 with SSE 4.2, best of three
/// rounds: ours 165 ms (1.6 GB/s), the crate's 215 ms (1.25 GB/s), about 30 %
/// slower (its three-way interleave only pays off on longer buffers).
pub(super) fn crc32c(bytes: &[u8]) -> u32 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("sse4.2") {
        // SAFETY: the CPU was just found to support SSE 4.2, the only
        // requirement of `crc32c_sse42`.
        return unsafe { crc32c_sse42(bytes) };
    }
    crc32c_table(bytes)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "sse4.2")]
fn crc32c_sse42(bytes: &[u8]) -> u32 {
    use std::arch::x86_64::{_mm_crc32_u64, _mm_crc32_u8};
    let mut crc = u64::from(!0u32);
    let mut words = bytes.chunks_exact(8);
    for w in &mut words {
        let mut b = [0u8; 8];
        b.copy_from_slice(w);
        crc = _mm_crc32_u64(crc, u64::from_le_bytes(b));
    }
    let mut crc = crc as u32;
    for &b in words.remainder() {
        crc = _mm_crc32_u8(crc, b);
    }
    !crc
}

/// CRC-32C in portable code, slicing by 8.
fn crc32c_table(bytes: &[u8]) -> u32 {
    let t = &CRC_TABLES;
    let mut crc = !0u32;
    let mut words = bytes.chunks_exact(8);
    for w in &mut words {
        let lo = crc ^ u32::from_le_bytes([w[0], w[1], w[2], w[3]]);
        crc = t[7][(lo & 0xff) as usize]
            ^ t[6][((lo >> 8) & 0xff) as usize]
            ^ t[5][((lo >> 16) & 0xff) as usize]
            ^ t[4][(lo >> 24) as usize]
            ^ t[3][w[4] as usize]
            ^ t[2][w[5] as usize]
            ^ t[1][w[6] as usize]
            ^ t[0][w[7] as usize];
    }
    for &b in words.remainder() {
        crc = t[0][((crc ^ u32::from(b)) & 0xff) as usize] ^ (crc >> 8);
    }
    !crc
}

static CRC_TABLES: [[u32; 256]; 8] = crc_tables();

const fn crc_tables() -> [[u32; 256]; 8] {
    const POLY: u32 = 0x82f6_3b78; // Castagnoli, reflected.
    let mut t = [[0u32; 256]; 8];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 { (c >> 1) ^ POLY } else { c >> 1 };
            k += 1;
        }
        t[0][i] = c;
        i += 1;
    }
    let mut s = 1;
    while s < 8 {
        let mut i = 0;
        while i < 256 {
            let prev = t[s - 1][i];
            t[s][i] = (prev >> 8) ^ t[0][(prev & 0xff) as usize];
            i += 1;
        }
        s += 1;
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32c_matches_the_standard_check_value() {
        assert_eq!(crc32c(b"123456789"), 0xe306_9283);
        assert_eq!(crc32c(b""), 0);
        let long: Vec<u8> = (0..1000u32).map(|i| (i * 7) as u8).collect();
        let bytewise = long.iter().fold(!0u32, |crc, &b| {
            CRC_TABLES[0][((crc ^ u32::from(b)) & 0xff) as usize] ^ (crc >> 8)
        });
        assert_eq!(crc32c(&long), !bytewise);
        assert_eq!(crc32c_table(&long), !bytewise);
    }
}
