//! Reading every scan of an E57 file, chunk by chunk, in world coordinates.
//!
//! The `e57` crate parses the XML (scans, prototypes, poses, limits); the binary
//! sections are read here: pages checked and read a window at a time
//! ([`super::paged`]), packets split into per-field bit streams
//! ([`super::stream`]), and points decoded from the streams in parallel with the
//! scan's pose applied in the same pass ([`super::decode`]). Reading the raw
//! values directly keeps intensity as stored, reads the `nor:` normals extension
//! and accepts the non-conforming float invalid-state fields PDAL writes.
//!
//! Empty files (no `data3D` entry, or scans with zero records) are *valid* E57 and
//! read as a [`CloudFile`] with an empty cloud and `records == 0`; deciding that an
//! empty scan is useless is the caller's job (the pipeline rejects it), not the
//! reader's.

use std::path::Path;

use e57::{E57Reader, RecordName};

use super::decode::{Column, Layout, Window};
use super::paged::PagedFile;
use super::stream::{BitStream, Section};
use super::Pose;
use crate::io::chunk::{collect, ChunkedFile, PointChunk, Station, DEFAULT_CHUNK_POINTS};
use crate::io::{CloudFile, Error, Result};

/// Upper bound on the points reserved up front when the file's size cannot
/// confirm a scan's claimed record count.
const MAX_RESERVE_POINTS: u64 = 1 << 20;

/// Points decoded at a time, whatever the window holds (fields whose values are
/// all equal take no bytes, so the bytes alone do not bound a window).
const MAX_WINDOW_POINTS: u64 = 1 << 21;

/// Reads all scans of an E57 file, each transformed by its pose into the file's
/// common frame.
///
/// * Cartesian and spherical records are both read (spherical converted with
///   x = r·cos(el)·cos(az), y = r·cos(el)·sin(az), z = r·sin(el)).
/// * Points whose invalid state is not 0 (direction-only or invalid), or that are
///   not finite, are dropped; [`CloudFile::records`] still counts them.
/// * Colours are mapped to 0–255 from the scan's `colorLimits`, or, without
///   limits, from the colour fields' declared ranges (an unbounded float colour is
///   taken as 0–1). Intensity is kept as stored. Normals (the libE57
///   `normalX/Y/Z` extension) are rotated into the common frame.
/// * One [`SensorOrigin`](crate::cloud::SensorOrigin) per scan, in file order:
///   position = pose translation, `world_from_sensor` = the pose (`None` when the
///   scan has no pose, in which case E57 defines the scan frame as the file frame
///   and the position is its origin).
///
/// An attribute is kept only if every scan that has points has it.
pub fn read(path: &Path) -> Result<CloudFile> {
    collect(|on_claim, on_chunk| read_inner(path, DEFAULT_CHUNK_POINTS, on_claim, on_chunk))
}

/// Reads an E57 file chunk by chunk (see [`crate::io::chunks`]): every chunk holds
/// points of one scan, already in the common frame, and names that scan as its
/// station.
pub fn read_chunks(
    path: &Path,
    chunk_points: usize,
    on_chunk: &mut dyn FnMut(PointChunk) -> Result<()>,
) -> Result<ChunkedFile> {
    read_inner(path, chunk_points, &mut |_| {}, on_chunk)
}

/// The record count the file's scans claim together (for progress).
pub(crate) fn claimed_points(path: &Path) -> Option<u64> {
    let e57 = E57Reader::from_file(path).ok()?;
    Some(e57.pointclouds().iter().map(|pc| pc.records).sum())
}

/// [`read_chunks`], telling `on_claim` first how many points are worth reserving.
fn read_inner(
    path: &Path,
    chunk_points: usize,
    on_claim: &mut dyn FnMut(usize),
    on_chunk: &mut dyn FnMut(PointChunk) -> Result<()>,
) -> Result<ChunkedFile> {
    let bad = |detail: String| Error::format(path, detail);
    let (mut paged, file_len_bytes) = open_checked(path)?;
    let e57 =
        E57Reader::from_file(path).map_err(|e| bad(format!("not a readable E57 file: {e}")))?;
    let e57_header = e57.header();
    let scans = e57.pointclouds();

    let mut fields: Vec<String> = Vec::new();
    let mut plans = Vec::with_capacity(scans.len());
    let mut reserve = 0u64;
    for (index, scan) in scans.iter().enumerate() {
        let plan = ScanPlan::of(path, index, scan, paged.logical_len(), file_len_bytes)?;
        for record in &scan.prototype {
            let name = field_name(&record.name).to_string();
            if !fields.contains(&name) {
                fields.push(name);
            }
        }
        reserve += scan.records;
        plans.push(plan);
    }
    // Never more room than the file's bytes would fill as f32 positions.
    on_claim(reserve.min(paged.logical_len() / 12) as usize);

    let stations: Vec<Station> = plans.iter().map(ScanPlan::station).collect();
    let mut origin: Option<[f64; 3]> = None;
    let mut records = 0u64;
    for (station, (scan, plan)) in scans.iter().zip(&plans).enumerate() {
        let scan_read = ScanRead {
            layout: &plan.layout,
            world_from_scan: plan.pose.unwrap_or(Pose::IDENTITY),
            station,
            claimed: scan.records,
            chunk_points: chunk_points.max(1),
        };
        records += scan_read
            .run(&mut paged, scan, &mut origin, on_chunk)
            .map_err(|(read, d)| {
                bad(format!(
                    "{}: after {read} of {} records: {d}",
                    plan.label, scan.records
                ))
            })?;
    }

    let format = match scans.len() {
        1 => format!("E57 {}.{}", e57_header.major, e57_header.minor),
        n => format!("E57 {}.{} ({n} scans)", e57_header.major, e57_header.minor),
    };
    Ok(ChunkedFile {
        format,
        fields,
        records,
        stations,
    })
}

/// Opens the file's pages and reads its XML section's pages, so a corrupt or
/// cut file gets its own message rather than an XML error; returns the pages
/// and the file's length.
fn open_checked(path: &Path) -> Result<(PagedFile, u64)> {
    let bad = |detail: String| Error::format(path, detail);
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let file_len_bytes = file.metadata().map_err(|e| Error::io(path, e))?.len();
    let (mut paged, header) = PagedFile::open(file, file_len_bytes).map_err(bad)?;
    let mut xml = Vec::new();
    paged
        .read_logical(
            paged.logical(header.xml_physical_offset),
            header.xml_logical_length,
            &mut xml,
        )
        .map_err(|d| bad(format!("XML section: {d}")))?;
    Ok((paged, file_len_bytes))
}

/// One scan as checked before any of its records is read.
struct ScanPlan {
    /// How errors name the scan.
    label: String,
    layout: Layout,
    /// `world_from_scan`, when the scan has a pose.
    pose: Option<Pose>,
}

impl ScanPlan {
    /// The plan of scan `index`, or what is wrong with its prototype, its pose
    /// or its claimed record count (more than the file's `logical_len` bytes hold).
    fn of(
        path: &Path,
        index: usize,
        scan: &e57::PointCloud,
        logical_len: u64,
        file_len_bytes: u64,
    ) -> Result<ScanPlan> {
        let bad = |detail: String| Error::format(path, detail);
        let label = scan_label(index, scan);
        let layout = Layout::of(scan).map_err(|d| bad(format!("{label}: {d}")))?;
        let pose = match &scan.transform {
            None => None,
            Some(t) => Some(Pose::from_e57(t).ok_or_else(|| {
                bad(format!(
                    "{label}: pose has a zero or non-finite quaternion or translation"
                ))
            })?),
        };
        let bits_per_record: u64 = scan
            .prototype
            .iter()
            .map(|r| Column::bits(&r.data_type))
            .sum();
        let backed = match bits_per_record {
            0 => MAX_RESERVE_POINTS,
            bits => logical_len.saturating_mul(8) / bits,
        };
        if scan.records > backed {
            return Err(bad(format!(
                "{label}: claims {} records of {bits_per_record} bits, more than the file's {file_len_bytes} bytes hold",
                scan.records
            )));
        }
        Ok(ScanPlan {
            label,
            layout,
            pose,
        })
    }

    /// The station the scan's points name: its pose's translation and pose.
    fn station(&self) -> Station {
        Station {
            position: self.pose.map_or([0.0; 3], |p| p.translation),
            world_from_sensor: self.pose.map(Pose::to_matrix),
        }
    }
}

/// One scan's decoding.
struct ScanRead<'a> {
    layout: &'a Layout,
    world_from_scan: Pose,
    station: usize,
    claimed: u64,
    chunk_points: usize,
}

impl ScanRead<'_> {
    /// Decodes the scan window by window. On failure returns how many records
    /// were read before it.
    fn run(
        &self,
        paged: &mut PagedFile,
        scan: &e57::PointCloud,
        origin: &mut Option<[f64; 3]>,
        on_chunk: &mut dyn FnMut(PointChunk) -> Result<()>,
    ) -> std::result::Result<u64, (u64, String)> {
        let used = self.layout.used_fields();
        let streams = scan
            .prototype
            .iter()
            .enumerate()
            .map(|(i, r)| {
                used.contains(&i).then(|| BitStream {
                    bits: Column::bits(&r.data_type),
                    ..Default::default()
                })
            })
            .collect();
        // Opened even for a scan of no records: its section header must still be sound.
        let mut section = Section::open(paged, scan.file_offset, streams).map_err(|d| (0, d))?;
        let mut read = 0u64;
        while read < self.claimed {
            let more = section.fill(paged).map_err(|d| (read, d))?;
            let n = section
                .streams
                .iter()
                .flatten()
                .map(BitStream::available)
                .min()
                .unwrap_or(u64::MAX)
                .min(self.claimed - read)
                .min(MAX_WINDOW_POINTS);
            if n > 0 {
                self.decode(&section.streams, n, origin, on_chunk)
                    .map_err(|e| (read, e.to_string()))?;
                section
                    .streams
                    .iter_mut()
                    .flatten()
                    .for_each(|s| s.consume(n));
                read += n;
            } else if !more {
                return Err((read, "the binary section ends early".into()));
            }
        }
        Ok(read)
    }

    fn decode(
        &self,
        streams: &[Option<BitStream>],
        n: u64,
        origin: &mut Option<[f64; 3]>,
        on_chunk: &mut dyn FnMut(PointChunk) -> Result<()>,
    ) -> Result<()> {
        let window = Window {
            layout: self.layout,
            streams,
            world_from_scan: self.world_from_scan,
            station: self.station,
        };
        // The first valid point fixes the file-wide origin, rounded to whole units
        // so it is tidy to print; every later point is within scanner range of it,
        // well inside f32's millimetre range even when the file is georeferenced.
        if origin.is_none() {
            *origin = (0..n)
                .find_map(|i| window.world(i))
                .map(|w| w.map(|c| c.round() + 0.0)); // + 0.0 turns -0.0 into 0.0
        }
        let Some(o) = *origin else {
            return Ok(()); // No valid point yet: nothing to hand over.
        };
        for chunk in window.decode(n, o, self.chunk_points) {
            if !chunk.points.is_empty() {
                on_chunk(chunk)?;
            }
        }
        Ok(())
    }
}

/// "scan 0 'name'" for error messages, so a user can find the scan in a viewer.
fn scan_label(index: usize, scan: &e57::PointCloud) -> String {
    match &scan.name {
        Some(name) => format!("scan {index} '{name}'"),
        None => format!("scan {index}"),
    }
}

/// The field's tag name as the file spells it (extensions without their prefix).
fn field_name(name: &RecordName) -> &str {
    match name {
        RecordName::CartesianX => "cartesianX",
        RecordName::CartesianY => "cartesianY",
        RecordName::CartesianZ => "cartesianZ",
        RecordName::CartesianInvalidState => "cartesianInvalidState",
        RecordName::SphericalRange => "sphericalRange",
        RecordName::SphericalAzimuth => "sphericalAzimuth",
        RecordName::SphericalElevation => "sphericalElevation",
        RecordName::SphericalInvalidState => "sphericalInvalidState",
        RecordName::Intensity => "intensity",
        RecordName::IsIntensityInvalid => "isIntensityInvalid",
        RecordName::ColorRed => "colorRed",
        RecordName::ColorGreen => "colorGreen",
        RecordName::ColorBlue => "colorBlue",
        RecordName::IsColorInvalid => "isColorInvalid",
        RecordName::RowIndex => "rowIndex",
        RecordName::ColumnIndex => "columnIndex",
        RecordName::ReturnCount => "returnCount",
        RecordName::ReturnIndex => "returnIndex",
        RecordName::TimeStamp => "timeStamp",
        RecordName::IsTimeStampInvalid => "isTimeStampInvalid",
        RecordName::Unknown { name, .. } => name,
    }
}

#[cfg(test)]
mod tests {
    use super::super::color::ValueRange;
    use e57::{RecordDataType, RecordValue};

    #[test]
    fn colour_ranges_map_onto_8_bit() {
        let r = ValueRange::for_channel(
            &None,
            &None,
            &RecordDataType::Integer { min: 0, max: 65535 },
        );
        assert_eq!(
            (r.to_u8(0.0), r.to_u8(65535.0), r.to_u8(32767.5)),
            (0, 255, 128)
        );
        // Usable limits win over the field type; degenerate limits fall back to it.
        let limits = (
            Some(RecordValue::Integer(0)),
            Some(RecordValue::Integer(255)),
        );
        let r = ValueRange::for_channel(
            &limits.0,
            &limits.1,
            &RecordDataType::Integer { min: 0, max: 65535 },
        );
        assert_eq!(r.to_u8(255.0), 255);
        let zero = (Some(RecordValue::Integer(0)), Some(RecordValue::Integer(0)));
        let r = ValueRange::for_channel(
            &zero.0,
            &zero.1,
            &RecordDataType::Integer { min: 0, max: 255 },
        );
        assert_eq!(r.to_u8(255.0), 255);
        let float = ValueRange::for_channel(
            &None,
            &None,
            &RecordDataType::Single {
                min: None,
                max: None,
            },
        );
        assert_eq!(
            (float.to_u8(1.0), float.to_u8(7.0), float.to_u8(f64::NAN)),
            (255, 255, 0)
        );
    }
}
