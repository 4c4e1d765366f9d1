//! LAS and LAZ reader (ASPRS LAS 1.0–1.4, LASzip-compressed or not), via the `las` crate.
//!
//! This module owns turning a `.las`/`.laz` file into a [`CloudFile`]; it does not
//! reproject, change units or filter points (a LAS file in US survey feet stays in
//! feet: the CRS unit is the caller's business, see `units`).
//!
//! Precision: LAS stores every coordinate as an `i32` times a per-axis scale plus a
//! per-axis offset, and georeferenced files put those offsets in the millions
//! (UTM northings, state-plane feet). The cloud's `f64` origin is placed on the
//! smallest raw integer coordinate actually present, and every `f32` offset is
//! `(raw - raw_min) · scale`, with the difference taken in exact integer arithmetic
//! and the product in `f64`. So the only rounding is the final `f32` one, on a value
//! no larger than the cloud's extent — the header's (often sloppy) bounds are not
//! trusted for this.
//!
//! Memory: points are decoded in chunks of [`CHUNK_POINTS`], so a header that claims
//! more points than the file holds fails with an error when the data runs out
//! instead of allocating for the claim up front.

use std::path::Path;

use las::{PointDataBuilder, Reader};

use super::{CloudFile, Error, Result};
use crate::cloud::PointCloud;

/// Points decoded per `fill_points` call: large enough to amortise the per-call
/// overhead, small enough (≈ 2–4 MB of records) that a lying header costs nothing.
const CHUNK_POINTS: u64 = 65_536;

/// Upper bound on how many points we reserve room for before reading, so the
/// header's point count cannot make us allocate more than the file can back.
const MAX_RESERVE_POINTS: u64 = 1 << 20;

/// Refuses a LAZ file whose chunk table claims more chunks than the file has
/// bytes. The `laz` crate reserves memory for the claimed count before reading
/// (16 bytes a chunk: a lying u32 asks for up to 64 GiB and aborts the process),
/// so the claim is checked here first. Files that are not LAZ pass untouched.
fn check_laz_chunk_table(path: &Path, file_len_bytes: u64) -> Result<()> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut header = [0u8; 108];
    if f.read_exact(&mut header).is_err() || &header[..4] != b"LASF" {
        return Ok(()); // The las crate gives the precise error.
    }
    check_evlr_lengths(path, &mut f, &header, file_len_bytes)?;
    let compressed = header[104] & 0x80 != 0 || header[104] & 0x40 != 0;
    if !compressed {
        return Ok(());
    }
    let data_offset = u32::from_le_bytes([header[96], header[97], header[98], header[99]]) as u64;
    let read_i64_at = |f: &mut std::fs::File, pos: SeekFrom| -> Option<i64> {
        let mut b = [0u8; 8];
        f.seek(pos).ok()?;
        f.read_exact(&mut b).ok()?;
        Some(i64::from_le_bytes(b))
    };
    let mut table = read_i64_at(&mut f, SeekFrom::Start(data_offset)).unwrap_or(0);
    if table <= data_offset as i64 {
        table = read_i64_at(&mut f, SeekFrom::End(-8)).unwrap_or(0);
    }
    if table <= data_offset as i64 || table as u64 >= file_len_bytes {
        return Ok(()); // No chunk table the decoder would trust; it reports what it finds.
    }
    let mut b = [0u8; 8];
    if f.seek(SeekFrom::Start(table as u64)).is_err() || f.read_exact(&mut b).is_err() {
        return Ok(());
    }
    let chunks = u32::from_le_bytes([b[4], b[5], b[6], b[7]]) as u64;
    if chunks > file_len_bytes {
        return Err(Error::format(
            path,
            format!("LAZ chunk table at byte offset {table} claims {chunks} chunks, more than the file's {file_len_bytes} bytes can hold"),
        ));
    }
    Ok(())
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

/// Reads a `.las` or `.laz` file.
///
/// Positions keep the file's CRS units (see the module docs for how millimetres
/// survive). Colours are scaled to 8 bit: LAS specifies 16-bit channels, but many
/// writers store 0–255 in them, so channels are shifted down by 8 bits only when some
/// value exceeds 255. Intensity is kept as stored (no rescaling).
pub fn read(path: &Path) -> Result<CloudFile> {
    let las_err = |what: &str, e: las::Error| Error::format(path, format!("{what}: {e}"));
    let file_len_bytes = std::fs::metadata(path)
        .map_err(|e| Error::io(path, e))?
        .len();
    check_laz_chunk_table(path, file_len_bytes)?;
    let mut reader = contain_panic(path, || Reader::from_path(path))?.map_err(|e| match e {
        las::Error::Io(io) => Error::io(path, io),
        other => las_err("not a readable LAS/LAZ header", other),
    })?;

    let header = reader.header().clone();
    let point_format = *header.point_format();
    let format_id = point_format
        .to_u8()
        .map_err(|e| las_err("bad point format", e))?;
    let claimed_points = header.number_of_points();
    check_claim_fits_file(path, &header, file_len_bytes)?;

    let format = format!(
        "LAS {} pdrf {}{}",
        file_version(path).unwrap_or_else(|| header.version().to_string()),
        format_id,
        if point_format.is_compressed {
            " (LAZ)"
        } else {
            ""
        }
    );
    let fields = field_names(&header);

    let reserve = claimed_points.min(MAX_RESERVE_POINTS) as usize;
    let mut raw_xyz: Vec<[i32; 3]> = Vec::with_capacity(reserve);
    let mut intensity: Vec<f32> = Vec::with_capacity(reserve);
    let mut rgb16: Option<Vec<[u16; 3]>> =
        point_format.has_color.then(|| Vec::with_capacity(reserve));

    let mut chunk = PointDataBuilder::new().for_header(&header).build();
    let mut read_points: u64 = 0;
    while read_points < claimed_points {
        let want = (claimed_points - read_points).min(CHUNK_POINTS);
        let got = contain_panic(path, || reader.fill_points(want, &mut chunk))?.map_err(|e| {
            Error::format(
                path,
                format!(
                    "point data ends or is corrupt after {read_points} of the {claimed_points} points the header claims: {e}"
                ),
            )
        })?;
        if got == 0 {
            return Err(Error::format(
                path,
                format!("point data ends after {read_points} of the {claimed_points} points the header claims"),
            ));
        }
        raw_xyz.extend(
            chunk
                .x_raw()
                .zip(chunk.y_raw())
                .zip(chunk.z_raw())
                .map(|((x, y), z)| [x, y, z]),
        );
        intensity.extend(chunk.intensity().map(f32::from));
        if let (Some(out), Some(col)) = (rgb16.as_mut(), chunk.rgb()) {
            out.extend(col.map(|(r, g, b)| [r, g, b]));
        }
        read_points += got;
    }

    let mut cloud = to_cloud(&raw_xyz, header.transforms());
    drop(raw_xyz);
    cloud.intensity = Some(intensity);
    cloud.colors = rgb16.map(|c| to_8bit(&c));

    Ok(CloudFile {
        cloud,
        format,
        fields,
        records: read_points,
    })
}

/// Runs a `las`/`laz` call, turning a panic into an error.
///
/// Last resort, on purpose: the `laz` decoder (0.13) `assert!`s on symbols that
/// corrupt data produces (`sym < (1 << 16)` in `decoders.rs`, found by
/// `damaged_copies_never_panic`), and scan2twin must not panic on any input. The
/// reader is dropped right after a caught panic, so no broken state is reused.
fn contain_panic<T>(path: &Path, f: impl FnOnce() -> T) -> Result<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|payload| {
        let why = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown reason".to_string());
        Error::format(
            path,
            format!("corrupt LAS/LAZ data (the decoder gave up: {why})"),
        )
    })
}

/// The version as the file states it (header bytes 24–25). The `las` crate raises
/// `header.version()` to the lowest version that supports the features it finds,
/// so a LAS 1.1 file with a 1.2 global-encoding bit would be reported as 1.2.
fn file_version(path: &Path) -> Option<String> {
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
fn check_claim_fits_file(path: &Path, header: &las::Header, file_len_bytes: u64) -> Result<()> {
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

/// Positions from raw integer coordinates; see the module docs for the precision argument.
fn to_cloud(raw_xyz: &[[i32; 3]], transforms: &las::Vector<las::Transform>) -> PointCloud {
    let axes = [transforms.x, transforms.y, transforms.z];
    let Some(first) = raw_xyz.first() else {
        return PointCloud::default();
    };
    let mut raw_min = *first;
    for p in raw_xyz {
        for a in 0..3 {
            raw_min[a] = raw_min[a].min(p[a]);
        }
    }
    let origin = [0, 1, 2].map(|a| axes[a].direct(raw_min[a]));
    let points = raw_xyz
        .iter()
        .map(|p| {
            // i64 difference: exact even across the full i32 range.
            [0, 1, 2]
                .map(|a| ((i64::from(p[a]) - i64::from(raw_min[a])) as f64 * axes[a].scale) as f32)
        })
        .collect();
    PointCloud::from_points(origin, points)
}

/// LAS colours are 16 bit by spec, but files written by 8-bit tools hold 0–255;
/// treat the whole file as 8 bit unless some channel value says otherwise.
fn to_8bit(rgb16: &[[u16; 3]]) -> Vec<[u8; 3]> {
    let is_16_bit = rgb16.iter().flatten().any(|&c| c > 255);
    let shift = if is_16_bit { 8 } else { 0 };
    rgb16
        .iter()
        .map(|c| c.map(|v| (v >> shift) as u8))
        .collect()
}

/// The point attributes a record of this header's format carries, in record order,
/// with extra-bytes fields named from their descriptor VLR when there is one.
fn field_names(header: &las::Header) -> Vec<String> {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_stay_8_bit_when_the_file_stores_8_bit_values() {
        assert_eq!(to_8bit(&[[255, 0, 17]]), vec![[255, 0, 17]]);
        assert_eq!(
            to_8bit(&[[65535, 256, 0], [255, 0, 0]]),
            vec![[255, 1, 0], [0, 0, 0]]
        );
    }

    #[test]
    fn large_offsets_keep_sub_millimetre_precision() {
        // State-plane-like: 0.001 scale, offset in the millions.
        let t = las::Transform {
            scale: 0.001,
            offset: 4_000_000.0,
        };
        let transforms = las::Vector {
            x: t,
            y: t,
            z: las::Transform {
                scale: 0.01,
                offset: 0.0,
            },
        };
        let raw = [[1_234_567, -7, 10], [1_234_568, 3_000_000, -10]];
        let cloud = to_cloud(&raw, &transforms);
        for (i, r) in raw.iter().enumerate() {
            let w = cloud.world(i);
            assert!((w[0] - t.direct(r[0])).abs() < 1e-6);
            assert!(
                (w[1] - t.direct(r[1])).abs() < 1e-3,
                "{} vs {}",
                w[1],
                t.direct(r[1])
            );
        }
    }
}
