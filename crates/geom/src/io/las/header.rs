//! What a LAS/LAZ file says about itself before its points: the checks that
//! keep a lying header from making a reader allocate or seek wildly, the
//! version as written, and the names of the per-point fields.

use std::path::Path;

use crate::io::{Error, Result};

/// Refuses extended VLRs whose claimed length runs past the file's end before
/// the `las` crate sizes buffers from them, and returns where the point data
/// starts. `None` when the file is no LAS at all: the `las` crate then gives the
/// precise error.
pub(super) fn preflight(path: &Path, file_len_bytes: u64) -> Result<Option<u64>> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut header = [0u8; 108];
    if f.read_exact(&mut header).is_err() || &header[..4] != b"LASF" {
        return Ok(None);
    }
    check_evlr_lengths(path, &mut f, &header, file_len_bytes)?;
    Ok(Some(u64::from(u32::from_le_bytes([
        header[96], header[97], header[98], header[99],
    ]))))
}

/// Refuses LAS 1.4 extended VLRs whose claimed length runs past the end of the
/// file: the `las` crate sizes a buffer from the claimed (u64) length before reading.
fn check_evlr_lengths(
    path: &Path,
    f: &mut std::fs::File,
    header: &[u8; 108],
    file_len_bytes: u64,
) -> Result<()> {
    use std::io::{Read, Seek, SeekFrom};
    let (major, minor) = (header[24], header[25]);
    if major != 1 || minor < 4 {
        return Ok(());
    }
    let mut ext = [0u8; 12];
    if f.seek(SeekFrom::Start(235)).is_err() || f.read_exact(&mut ext).is_err() {
        return Ok(());
    }
    let mut at = u64::from_le_bytes([
        ext[0], ext[1], ext[2], ext[3], ext[4], ext[5], ext[6], ext[7],
    ]);
    let count = u32::from_le_bytes([ext[8], ext[9], ext[10], ext[11]]) as u64;
    const EVLR_HEADER_BYTES: u64 = 60;
    for k in 0..count.min(file_len_bytes / EVLR_HEADER_BYTES + 1) {
        let mut h = [0u8; 60];
        if f.seek(SeekFrom::Start(at)).is_err() || f.read_exact(&mut h).is_err() {
            return Err(Error::format(
                path,
                format!("extended VLR {k} at byte offset {at} is past the end of the file"),
            ));
        }
        let len = u64::from_le_bytes([h[20], h[21], h[22], h[23], h[24], h[25], h[26], h[27]]);
        let end = at.saturating_add(EVLR_HEADER_BYTES).saturating_add(len);
        if end > file_len_bytes {
            return Err(Error::format(
                path,
                format!("extended VLR {k} at byte offset {at} claims {len} bytes, past the end of the file ({file_len_bytes} bytes)"),
            ));
        }
        at = end;
    }
    Ok(())
}

/// The version as the file states it (header bytes 24–25). The `las` crate raises
/// `header.version()` to the lowest version that supports the features it finds,
/// so a LAS 1.1 file with a 1.2 global-encoding bit would be reported as 1.2.
pub(super) fn file_version(path: &Path) -> Option<String> {
    use std::io::Read;
    let mut start = [0u8; 26];
    std::fs::File::open(path)
        .ok()?
        .read_exact(&mut start)
        .ok()?;
    Some(format!("{}.{}", start[24], start[25]))
}

/// An uncompressed file must hold `points × record length` bytes after the header;
/// saying so up front gives a clearer message than a short read later.
/// (LAZ cannot be checked this way: its compression ratio is unknown.)
pub(super) fn check_claim_fits_file(
    path: &Path,
    header: &las::Header,
    file_len_bytes: u64,
) -> Result<()> {
    let point_format = header.point_format();
    if point_format.is_compressed {
        return Ok(());
    }
    let need_bytes = header
        .number_of_points()
        .saturating_mul(u64::from(point_format.len()));
    if need_bytes > file_len_bytes {
        return Err(Error::format(
            path,
            format!(
                "header claims {} points of {} bytes ({need_bytes} bytes), but the file has only {file_len_bytes} bytes",
                header.number_of_points(),
                point_format.len()
            ),
        ));
    }
    Ok(())
}

/// The point attributes a record of this header's format carries, in record order,
/// with extra-bytes fields named from their descriptor VLR when there is one.
pub(super) fn field_names(header: &las::Header) -> Vec<String> {
    let f = header.point_format();
    let mut names: Vec<String> = [
        "x",
        "y",
        "z",
        "intensity",
        "return_number",
        "number_of_returns",
    ]
    .into_iter()
    .map(String::from)
    .collect();
    if f.is_extended {
        names.push("classification_flags".into());
        names.push("scanner_channel".into());
    }
    names.extend(
        [
            "scan_direction",
            "edge_of_flight_line",
            "classification",
            "scan_angle",
            "user_data",
            "point_source_id",
        ]
        .map(String::from),
    );
    if f.has_gps_time {
        names.push("gps_time".into());
    }
    if f.has_color {
        names.extend(["red", "green", "blue"].map(String::from));
    }
    if f.has_nir {
        names.push("nir".into());
    }
    if f.has_waveform {
        names.push("wave_packet".into());
    }
    if f.extra_bytes > 0 {
        let described = extra_bytes_names(header);
        if described.is_empty() {
            names.push(format!("extra_bytes[{}]", f.extra_bytes));
        } else {
            names.extend(described);
        }
    }
    names
}

/// Names from the LAS 1.4 "extra bytes" VLR (user id `LASF_Spec`, record 4): one
/// 192-byte descriptor per field, its name in bytes 4..36, NUL-padded.
fn extra_bytes_names(header: &las::Header) -> Vec<String> {
    const DESCRIPTOR_BYTES: usize = 192;
    let Some(vlr) = header
        .all_vlrs()
        .find(|v| v.user_id.trim_end_matches('\0') == "LASF_Spec" && v.record_id == 4)
    else {
        return Vec::new();
    };
    vlr.data
        .chunks_exact(DESCRIPTOR_BYTES)
        .map(|d| {
            let raw = &d[4..36];
            let end = raw.iter().position(|&b| b == 0).unwrap_or(raw.len());
            String::from_utf8_lossy(&raw[..end]).trim().to_string()
        })
        .filter(|n| !n.is_empty())
        .collect()
}
