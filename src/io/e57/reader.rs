//! Reading every scan of an E57 file into one world-frame [`PointCloud`].
//!
//! Decoding uses the crate's *raw* record reader rather than its "simple" one: the
//! simple reader cannot return normals, rescales intensity to 0–1 and rejects
//! nothing we want to be lenient about, whereas the raw values let this module keep
//! intensity as stored, read the `nor:` normals extension and accept the
//! non-conforming float invalid-state fields PDAL writes.
//!
//! Empty files (no `data3D` entry, or scans with zero records) are *valid* E57 and
//! read as a [`CloudFile`] with an empty cloud and `records == 0`; deciding that an
//! empty scan is useless is the caller's job (the pipeline rejects it), not the
//! reader's.

use std::ops::Range;
use std::path::Path;

use e57::{E57Reader, Record, RecordDataType, RecordName, RecordValue};

use super::Pose;
use crate::cloud::{PointCloud, SensorOrigin};
use crate::io::{CloudFile, Error, Result};

/// Upper bound on the points reserved up front, so a scan whose XML claims
/// billions of records cannot make us allocate before the data proves it.
const MAX_RESERVE_POINTS: u64 = 1 << 20;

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
/// * One [`SensorOrigin`] per scan, in file order: position = pose translation,
///   `world_from_sensor` = the pose (`None` when the scan has no pose, in which case
///   E57 defines the scan frame as the file frame and the position is its origin).
///
/// An attribute is kept only if every scan that has points has it.
pub fn read(path: &Path) -> Result<CloudFile> {
    let mut file = E57Reader::from_file(path)
        .map_err(|e| Error::format(path, format!("not a readable E57 file: {e}")))?;
    let header = file.header();
    let scans = file.pointclouds();

    let mut parts: Vec<ScanPoints> = Vec::with_capacity(scans.len());
    let mut fields: Vec<String> = Vec::new();
    let mut origin: Option<[f64; 3]> = None;
    let mut records: u64 = 0;
    for (index, scan) in scans.iter().enumerate() {
        let label = scan_label(index, scan);
        let layout =
            Layout::of(scan).map_err(|detail| Error::format(path, format!("{label}: {detail}")))?;
        for record in &scan.prototype {
            let name = field_name(&record.name).to_string();
            if !fields.contains(&name) {
                fields.push(name);
            }
        }
        let pose = match &scan.transform {
            None => None,
            Some(t) => Some(Pose::from_e57(t).ok_or_else(|| {
                Error::format(
                    path,
                    format!("{label}: pose has a zero or non-finite quaternion or translation"),
                )
            })?),
        };
        let raw = file
            .pointcloud_raw(scan)
            .map_err(|e| Error::format(path, format!("{label}: {e}")))?;
        let part =
            read_scan(raw, &layout, pose, scan.records, &mut origin).map_err(|(read, e)| {
                Error::format(
                    path,
                    format!("{label}: after {read} of {} records: {e}", scan.records),
                )
            })?;
        records += part.records;
        parts.push(part);
    }

    let format = match scans.len() {
        1 => format!("E57 {}.{}", header.major, header.minor),
        n => format!("E57 {}.{} ({n} scans)", header.major, header.minor),
    };
    Ok(CloudFile {
        cloud: merge(parts, origin.unwrap_or([0.0; 3])),
        format,
        fields,
        records,
    })
}

/// "scan 0 'name'" for error messages, so a user can find the scan in a viewer.
fn scan_label(index: usize, scan: &e57::PointCloud) -> String {
    match &scan.name {
        Some(name) => format!("scan {index} '{name}'"),
        None => format!("scan {index}"),
    }
}

/// One scan's decoded points, as offsets from the file-wide origin.
struct ScanPoints {
    points: Vec<[f32; 3]>,
    normals: Option<Vec<[f32; 3]>>,
    colors: Option<Vec<[u8; 3]>>,
    intensity: Option<Vec<f32>>,
    pose: Option<Pose>,
    records: u64,
}

/// Where each attribute sits in a scan's records and how to scale it.
struct Layout {
    prototype: Vec<Record>,
    cartesian: Option<([usize; 3], Option<usize>)>,
    spherical: Option<([usize; 3], Option<usize>)>,
    color: Option<([usize; 3], Option<usize>, [ValueRange; 3])>,
    intensity: Option<(usize, Option<usize>)>,
    normal: Option<[usize; 3]>,
}

impl Layout {
    fn of(scan: &e57::PointCloud) -> std::result::Result<Layout, String> {
        let proto = &scan.prototype;
        let find = |name: RecordName| proto.iter().position(|r| r.name == name);
        let find_ext = |tag: &str| {
            proto
                .iter()
                .position(|r| matches!(&r.name, RecordName::Unknown { name, .. } if name == tag))
        };
        let triple = |a: Option<usize>, b: Option<usize>, c: Option<usize>| Some([a?, b?, c?]);
        let cartesian = triple(
            find(RecordName::CartesianX),
            find(RecordName::CartesianY),
            find(RecordName::CartesianZ),
        )
        .map(|xyz| (xyz, find(RecordName::CartesianInvalidState)));
        let spherical = triple(
            find(RecordName::SphericalRange),
            find(RecordName::SphericalAzimuth),
            find(RecordName::SphericalElevation),
        )
        .map(|rae| (rae, find(RecordName::SphericalInvalidState)));
        if cartesian.is_none() && spherical.is_none() {
            return Err(
                "has neither cartesianX/Y/Z nor sphericalRange/Azimuth/Elevation fields".into(),
            );
        }
        let color = match triple(
            find(RecordName::ColorRed),
            find(RecordName::ColorGreen),
            find(RecordName::ColorBlue),
        ) {
            None => None,
            Some(rgb) => {
                let limits = scan.color_limits.as_ref();
                let channel = |i: usize| {
                    let (min, max) = match limits {
                        Some(l) => [
                            (&l.red_min, &l.red_max),
                            (&l.green_min, &l.green_max),
                            (&l.blue_min, &l.blue_max),
                        ][i],
                        None => (&None, &None),
                    };
                    ValueRange::for_channel(min, max, &proto[rgb[i]].data_type)
                };
                Some((
                    rgb,
                    find(RecordName::IsColorInvalid),
                    [channel(0), channel(1), channel(2)],
                ))
            }
        };
        let intensity =
            find(RecordName::Intensity).map(|i| (i, find(RecordName::IsIntensityInvalid)));
        let normal = triple(
            find_ext("normalX"),
            find_ext("normalY"),
            find_ext("normalZ"),
        );
        Ok(Layout {
            prototype: proto.clone(),
            cartesian,
            spherical,
            color,
            intensity,
            normal,
        })
    }

    fn f64_at(&self, values: &[RecordValue], i: usize) -> e57::Result<f64> {
        match (values.get(i), self.prototype.get(i)) {
            (Some(v), Some(r)) => v.to_f64(&r.data_type),
            _ => e57::Error::invalid("record has fewer values than its prototype"),
        }
    }

    /// An invalid-state or is-invalid flag; absent means valid (0).
    fn state_at(&self, values: &[RecordValue], i: Option<usize>) -> e57::Result<i64> {
        match i {
            Some(i) => match (values.get(i), self.prototype.get(i)) {
                (Some(v), Some(r)) => v.to_i64(&r.data_type),
                _ => e57::Error::invalid("record has fewer values than its prototype"),
            },
            None => Ok(0),
        }
    }

    /// The point's position in the scan frame, or `None` if the record holds none.
    fn position(&self, v: &[RecordValue]) -> e57::Result<Option<[f64; 3]>> {
        if let Some((xyz, state)) = self.cartesian {
            if self.state_at(v, state)? == 0 {
                return Ok(Some([
                    self.f64_at(v, xyz[0])?,
                    self.f64_at(v, xyz[1])?,
                    self.f64_at(v, xyz[2])?,
                ]));
            }
        }
        if let Some((rae, state)) = self.spherical {
            if self.state_at(v, state)? == 0 {
                let (range, azimuth, elevation) = (
                    self.f64_at(v, rae[0])?,
                    self.f64_at(v, rae[1])?,
                    self.f64_at(v, rae[2])?,
                );
                let horizontal = range * elevation.cos();
                return Ok(Some([
                    horizontal * azimuth.cos(),
                    horizontal * azimuth.sin(),
                    range * elevation.sin(),
                ]));
            }
        }
        Ok(None)
    }
}

/// The range a colour channel's values span, mapped linearly onto 0–255.
#[derive(Debug, Clone, Copy)]
struct ValueRange {
    min: f64,
    max: f64,
}

impl ValueRange {
    /// From the scan's colour limits when they are usable, else the field's type.
    fn for_channel(
        min: &Option<RecordValue>,
        max: &Option<RecordValue>,
        field: &RecordDataType,
    ) -> ValueRange {
        let limit = |v: &Option<RecordValue>| -> Option<f64> {
            match v.as_ref()? {
                RecordValue::Integer(i) => Some(*i as f64),
                RecordValue::Single(s) => Some(f64::from(*s)),
                RecordValue::Double(d) => Some(*d),
                // Limits in ScaledInteger are raw integers in the field's own scaling.
                RecordValue::ScaledInteger(i) => match field {
                    RecordDataType::ScaledInteger { scale, offset, .. } => {
                        Some(*i as f64 * scale + offset)
                    }
                    _ => Some(*i as f64),
                },
            }
        };
        if let (Some(min), Some(max)) = (limit(min), limit(max)) {
            if min.is_finite() && max.is_finite() && max > min {
                return ValueRange { min, max };
            }
        }
        let (min, max) = match *field {
            RecordDataType::Integer { min, max } => (min as f64, max as f64),
            RecordDataType::ScaledInteger {
                min,
                max,
                scale,
                offset,
            } => (min as f64 * scale + offset, max as f64 * scale + offset),
            RecordDataType::Single { min, max } => {
                (min.map_or(0.0, f64::from), max.map_or(1.0, f64::from))
            }
            RecordDataType::Double { min, max } => (min.unwrap_or(0.0), max.unwrap_or(1.0)),
        };
        ValueRange {
            min: min.min(max),
            max: max.max(min),
        }
    }

    fn to_u8(self, value: f64) -> u8 {
        let span = self.max - self.min;
        // `span` is NaN or ≤ 0 for degenerate limits: no scale to map through.
        if span.is_nan() || span <= 0.0 || !value.is_finite() {
            return 0;
        }
        (((value - self.min) / span).clamp(0.0, 1.0) * 255.0).round() as u8
    }
}

/// Decodes one scan. On failure returns how many records were read before it.
fn read_scan(
    raw: impl Iterator<Item = e57::Result<e57::RawValues>>,
    layout: &Layout,
    pose: Option<Pose>,
    claimed_records: u64,
    origin: &mut Option<[f64; 3]>,
) -> std::result::Result<ScanPoints, (u64, e57::Error)> {
    let reserve = claimed_records.min(MAX_RESERVE_POINTS) as usize;
    let mut out = ScanPoints {
        points: Vec::with_capacity(reserve),
        normals: layout.normal.map(|_| Vec::with_capacity(reserve)),
        colors: layout.color.as_ref().map(|_| Vec::with_capacity(reserve)),
        intensity: layout.intensity.map(|_| Vec::with_capacity(reserve)),
        pose,
        records: 0,
    };
    let to_world = pose.unwrap_or(Pose::IDENTITY);
    for values in raw {
        let read = out.records;
        let v = values.map_err(|e| (read, e))?;
        out.records += 1;
        decode_point(&v, layout, &to_world, origin, &mut out).map_err(|e| (read, e))?;
    }
    Ok(out)
}

fn decode_point(
    v: &[RecordValue],
    layout: &Layout,
    to_world: &Pose,
    origin: &mut Option<[f64; 3]>,
    out: &mut ScanPoints,
) -> e57::Result<()> {
    let Some(local) = layout.position(v)? else {
        return Ok(());
    };
    let world = to_world.apply(local);
    if !world.iter().all(|c| c.is_finite()) {
        return Ok(());
    }
    // The first point fixes the file-wide origin, rounded to whole units so it is
    // tidy to print; every later point is within scanner range of it, well inside
    // f32's millimetre range even when the file is georeferenced.
    let o = *origin.get_or_insert(world.map(|c| c.round() + 0.0)); // + 0.0 turns -0.0 into 0.0
    out.points.push([0, 1, 2].map(|i| (world[i] - o[i]) as f32));
    if let (Some(normals), Some(n)) = (out.normals.as_mut(), layout.normal) {
        let local_n = [
            layout.f64_at(v, n[0])?,
            layout.f64_at(v, n[1])?,
            layout.f64_at(v, n[2])?,
        ];
        normals.push(to_world.rotate(local_n).map(|c| c as f32));
    }
    if let (Some(colors), Some((rgb, state, ranges))) = (out.colors.as_mut(), layout.color.as_ref())
    {
        // A point with an invalid colour still has a position; black keeps the
        // colour array aligned with the points.
        let color = if layout.state_at(v, *state)? == 0 {
            [
                ranges[0].to_u8(layout.f64_at(v, rgb[0])?),
                ranges[1].to_u8(layout.f64_at(v, rgb[1])?),
                ranges[2].to_u8(layout.f64_at(v, rgb[2])?),
            ]
        } else {
            [0, 0, 0]
        };
        colors.push(color);
    }
    if let (Some(intensity), Some((i, state))) = (out.intensity.as_mut(), layout.intensity) {
        let value = if layout.state_at(v, state)? == 0 {
            layout.f64_at(v, i)? as f32
        } else {
            0.0
        };
        intensity.push(value);
    }
    Ok(())
}

/// Concatenates the scans, keeping an attribute only when every scan with points has it.
fn merge(parts: Vec<ScanPoints>, origin: [f64; 3]) -> PointCloud {
    // `all` over no scans is true; an empty cloud claims no attributes instead.
    let any_points = parts.iter().any(|p| !p.points.is_empty());
    let non_empty = || parts.iter().filter(|p| !p.points.is_empty());
    let keep_normals = any_points && non_empty().all(|p| p.normals.is_some());
    let keep_colors = any_points && non_empty().all(|p| p.colors.is_some());
    let keep_intensity = any_points && non_empty().all(|p| p.intensity.is_some());
    let total: usize = parts.iter().map(|p| p.points.len()).sum();
    let mut cloud = PointCloud {
        origin,
        points: Vec::with_capacity(total),
        normals: keep_normals.then(Vec::new),
        colors: keep_colors.then(Vec::new),
        intensity: keep_intensity.then(Vec::new),
        sensor_origins: Vec::with_capacity(parts.len()),
    };
    for part in parts {
        let start = cloud.points.len();
        let range: Range<usize> = start..start + part.points.len();
        cloud.points.extend_from_slice(&part.points);
        extend(&mut cloud.normals, part.normals);
        extend(&mut cloud.colors, part.colors);
        extend(&mut cloud.intensity, part.intensity);
        let pose = part.pose;
        cloud.sensor_origins.push(SensorOrigin {
            position: pose.map_or([0.0; 3], |p| p.translation),
            world_from_sensor: pose.map(Pose::to_matrix),
            points: range,
        });
    }
    cloud
}

fn extend<T>(all: &mut Option<Vec<T>>, part: Option<Vec<T>>) {
    if let (Some(all), Some(part)) = (all.as_mut(), part) {
        all.extend(part);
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
    use super::*;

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
