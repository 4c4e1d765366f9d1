//! Writing a [`PointCloud`] as E57: one scan per [`SensorOrigin`](crate::cloud::SensorOrigin).
//!
//! Each station becomes a scan whose pose is the station's `world_from_sensor` and
//! whose points are stored in that scanner frame, as E57 intends (so other tools
//! see proper per-scan local coordinates). Coordinates are written as doubles, so
//! a georeferenced cloud loses nothing and [`read`](super::read) gives back the
//! same `f32` offsets up to one rounding.
//!
//! Output is byte-for-byte deterministic: the `e57` crate writes no time stamps of
//! its own, and the file and scan GUIDs are derived from a SHA-256 of the cloud
//! instead of being random.

use std::ops::Range;
use std::path::Path;

use e57::{E57Writer, Extension, IntensityLimits, Record, RecordDataType, RecordName, RecordValue};
use sha2::{Digest, Sha256};

use super::Pose;
use crate::cloud::PointCloud;
use crate::io::{Error, Result};

/// The libE57 surface-normals extension, as CloudCompare and PDAL write it.
const NORMALS_PREFIX: &str = "nor";
const NORMALS_URI: &str = "http://www.libe57.org/E57_NOR_surface_normals.txt";

/// One scan to write: which points, and the pose of their scanner frame.
struct ScanPlan {
    points: Vec<Range<usize>>,
    pose: Option<Pose>,
}

/// Writes `cloud` to `path` as E57 (see the module docs).
///
/// Stations are written in `sensor_origins` order, each with its `position` as the
/// pose translation (so [`read`](super::read) reports the same station) and the
/// rotation of `world_from_sensor`. A station without `world_from_sensor`, or with
/// one that is not rigid (E57 cannot store scale or mirrors), gets a
/// translation-only pose. Points that belong to no station go into one extra scan
/// without a pose (file frame). Overlapping or out-of-range station point ranges
/// are an error, since they would duplicate or invent points.
pub fn write(path: &Path, cloud: &PointCloud) -> Result<()> {
    check_attributes(path, cloud)?;
    let plans = plan_scans(path, cloud)?;
    let result = write_plans(path, cloud, &plans);
    if result.is_err() {
        // A half-written E57 has no XML section and would only confuse a watcher;
        // the error says what happened, so removing the remains loses nothing.
        let _ = std::fs::remove_file(path);
    }
    result
}

fn check_attributes(path: &Path, cloud: &PointCloud) -> Result<()> {
    if let Some((name, len)) = cloud.mismatched_attribute() {
        let n = cloud.points.len();
        return Err(Error::format(
            path,
            format!("cannot write: cloud has {n} points but {len} {name}"),
        ));
    }
    Ok(())
}

fn plan_scans(path: &Path, cloud: &PointCloud) -> Result<Vec<ScanPlan>> {
    let n = cloud.points.len();
    if cloud.sensor_origins.is_empty() {
        return Ok(vec![ScanPlan {
            points: std::iter::once(0..n).collect(),
            pose: None,
        }]);
    }
    let mut plans = Vec::with_capacity(cloud.sensor_origins.len() + 1);
    let mut claimed: Vec<(Range<usize>, usize)> = Vec::with_capacity(cloud.sensor_origins.len());
    for (i, station) in cloud.sensor_origins.iter().enumerate() {
        let r = station.points.clone();
        if r.start > r.end || r.end > n {
            return Err(Error::format(
                path,
                format!(
                    "cannot write: sensor origin {i} claims points {}..{} of a {n}-point cloud",
                    r.start, r.end
                ),
            ));
        }
        // Any consistent (R, t) round-trips the points; the position is what a
        // reader reports as the station, so it is the translation that is kept.
        let rotation = station
            .world_from_sensor
            .as_ref()
            .and_then(Pose::from_matrix)
            .map(|p| p.rotation);
        if station.world_from_sensor.is_some() && rotation.is_none() {
            tracing::warn!(file = %path.display(), station = i, "station pose is not rigid; writing a translation-only pose");
        }
        let mut pose = Pose::translation_only(station.position);
        if let Some(rotation) = rotation {
            pose.rotation = rotation;
        }
        claimed.push((r.clone(), i));
        plans.push(ScanPlan {
            points: vec![r],
            pose: Some(pose),
        });
    }
    claimed.sort_by_key(|(r, _)| (r.start, r.end));
    let mut unassigned = Vec::new();
    let mut next = 0;
    for pair in claimed.windows(2) {
        let ((a, ia), (b, ib)) = (&pair[0], &pair[1]);
        if b.start < a.end {
            return Err(Error::format(
                path,
                format!(
                    "cannot write: sensor origins {ia} and {ib} both claim points {}..{}",
                    b.start,
                    a.end.min(b.end)
                ),
            ));
        }
    }
    for (r, _) in &claimed {
        if r.start > next {
            unassigned.push(next..r.start);
        }
        next = next.max(r.end);
    }
    if next < n {
        unassigned.push(next..n);
    }
    if !unassigned.is_empty() {
        plans.push(ScanPlan {
            points: unassigned,
            pose: None,
        });
    }
    Ok(plans)
}

fn prototype(cloud: &PointCloud) -> Vec<Record> {
    let double = || RecordDataType::Double {
        min: None,
        max: None,
    };
    let single = || RecordDataType::Single {
        min: None,
        max: None,
    };
    let mut proto = vec![
        Record {
            name: RecordName::CartesianX,
            data_type: double(),
        },
        Record {
            name: RecordName::CartesianY,
            data_type: double(),
        },
        Record {
            name: RecordName::CartesianZ,
            data_type: double(),
        },
    ];
    if cloud.colors.is_some() {
        for name in [
            RecordName::ColorRed,
            RecordName::ColorGreen,
            RecordName::ColorBlue,
        ] {
            proto.push(Record {
                name,
                data_type: RecordDataType::Integer { min: 0, max: 255 },
            });
        }
    }
    if cloud.intensity.is_some() {
        proto.push(Record {
            name: RecordName::Intensity,
            data_type: single(),
        });
    }
    if cloud.normals.is_some() {
        for tag in ["normalX", "normalY", "normalZ"] {
            let name = RecordName::Unknown {
                namespace: NORMALS_PREFIX.into(),
                name: tag.into(),
            };
            proto.push(Record {
                name,
                data_type: single(),
            });
        }
    }
    proto
}

fn write_plans(path: &Path, cloud: &PointCloud, plans: &[ScanPlan]) -> Result<()> {
    let e57_err = |what: &str, e: e57::Error| Error::format(path, format!("{what}: {e}"));
    let file_hash = content_hash(cloud);
    let mut writer = E57Writer::from_file(path, &guid(&file_hash, None))
        .map_err(|e| e57_err("cannot create E57 file", e))?;
    if cloud.normals.is_some() {
        writer
            .register_extension(Extension::new(NORMALS_PREFIX, NORMALS_URI))
            .map_err(|e| e57_err("cannot register the normals extension", e))?;
    }
    let proto = prototype(cloud);
    for (index, plan) in plans.iter().enumerate() {
        let label = format!("cannot write scan {index}");
        let mut scan = writer
            .add_pointcloud(&guid(&file_hash, Some(index)), proto.clone())
            .map_err(|e| e57_err(&label, e))?;
        scan.set_name(Some(match plan.pose {
            Some(_) => format!("station {}", index + 1),
            None => "unassigned points".to_string(),
        }));
        scan.set_transform(plan.pose.map(Pose::to_e57));
        if let Some(intensity) = &cloud.intensity {
            // Declared limits let other readers (CloudCompare, PDAL) scale intensity sensibly.
            let values = plan
                .points
                .iter()
                .flat_map(|r| intensity[r.clone()].iter().copied());
            let (min, max) = values.fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
            if min <= max {
                scan.set_intensity_limits(Some(IntensityLimits {
                    intensity_min: Some(RecordValue::Single(min)),
                    intensity_max: Some(RecordValue::Single(max)),
                }));
            }
        }
        let frame = plan.pose.unwrap_or(Pose::IDENTITY);
        for i in plan.points.iter().flat_map(Clone::clone) {
            let local = frame.apply_inverse(cloud.world(i));
            let mut values: Vec<RecordValue> =
                local.iter().map(|&c| RecordValue::Double(c)).collect();
            if let Some(colors) = &cloud.colors {
                values.extend(
                    colors[i]
                        .iter()
                        .map(|&c| RecordValue::Integer(i64::from(c))),
                );
            }
            if let Some(intensity) = &cloud.intensity {
                values.push(RecordValue::Single(intensity[i]));
            }
            if let Some(normals) = &cloud.normals {
                let n = frame.rotate_inverse(normals[i].map(f64::from));
                values.extend(n.iter().map(|&c| RecordValue::Single(c as f32)));
            }
            scan.add_point(values).map_err(|e| e57_err(&label, e))?;
        }
        scan.finalize().map_err(|e| e57_err(&label, e))?;
    }
    writer
        .finalize()
        .map_err(|e| e57_err("cannot finish E57 file", e))
}

/// SHA-256 of everything written, so equal clouds get equal GUIDs (and bytes).
fn content_hash(cloud: &PointCloud) -> [u8; 32] {
    let mut h = Sha256::new();
    for c in cloud.origin {
        h.update(c.to_le_bytes());
    }
    for p in &cloud.points {
        for c in p {
            h.update(c.to_le_bytes());
        }
    }
    if let Some(colors) = &cloud.colors {
        h.update(b"rgb");
        for c in colors {
            h.update(c);
        }
    }
    if let Some(intensity) = &cloud.intensity {
        h.update(b"intensity");
        for v in intensity {
            h.update(v.to_le_bytes());
        }
    }
    if let Some(normals) = &cloud.normals {
        h.update(b"normals");
        for n in normals.iter().flatten() {
            h.update(n.to_le_bytes());
        }
    }
    for s in &cloud.sensor_origins {
        for c in s
            .position
            .iter()
            .chain(s.world_from_sensor.iter().flatten().flatten())
        {
            h.update(c.to_le_bytes());
        }
        h.update((s.points.start as u64).to_le_bytes());
        h.update((s.points.end as u64).to_le_bytes());
    }
    h.finalize().into()
}

/// A GUID-shaped string from the content hash: the file's own (`scan = None`) or a scan's.
fn guid(file_hash: &[u8; 32], scan: Option<usize>) -> String {
    let bytes: [u8; 32] = match scan {
        None => *file_hash,
        Some(i) => Sha256::new()
            .chain_update(file_hash)
            .chain_update((i as u64).to_le_bytes())
            .finalize()
            .into(),
    };
    let hex: String = bytes[..16].iter().map(|b| format!("{b:02x}")).collect();
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}
