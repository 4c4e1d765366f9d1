//! Writing a [`PointCloud`] as binary little-endian PLY.
//!
//! Positions are `float` when the cloud's origin is zero (the offsets are then
//! the coordinates, exactly) and `double` world coordinates otherwise, so a
//! georeferenced cloud keeps its millimetres. Normals, colours and intensity
//! follow when present, and the scan2twin `station` element records sensor
//! origins. Same cloud, same bytes.

use std::io::Write;
use std::path::Path;

use crate::cloud::PointCloud;
use crate::io::{Error, Result};

/// Writes `cloud` to `path` through a temporary file renamed into place, so a
/// watcher never sees half a file.
pub(crate) fn write(path: &Path, cloud: &PointCloud) -> Result<()> {
    check_attributes(cloud).map_err(|d| Error::format(path, d))?;
    let stations = station_rows(cloud).map_err(|d| Error::format(path, d))?;
    let double = cloud.origin != [0.0; 3];
    let mut out = header(cloud, double, stations.len()).into_bytes();
    out.reserve(cloud.len() * record_size(cloud, double) + stations.len() * 32);
    push_vertices(&mut out, cloud, double);
    for (position, first, count) in &stations {
        for v in position {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&first.to_le_bytes());
        out.extend_from_slice(&count.to_le_bytes());
    }
    write_atomically(path, &out)
}

fn check_attributes(cloud: &PointCloud) -> std::result::Result<(), String> {
    if let Some((name, len)) = cloud.mismatched_attribute() {
        let n = cloud.len();
        return Err(format!(
            "cannot write PLY: {name} has {len} entries for {n} points"
        ));
    }
    Ok(())
}

/// Sensor origins as (position, first, count), checked to fit `uint` and the cloud.
fn station_rows(cloud: &PointCloud) -> std::result::Result<Vec<([f64; 3], u32, u32)>, String> {
    cloud
        .sensor_origins
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let range = &s.points;
            if range.start > range.end || range.end > cloud.len() {
                return Err(format!(
                    "cannot write PLY: sensor origin {k} covers points {}..{} of {}",
                    range.start,
                    range.end,
                    cloud.len()
                ));
            }
            let first = u32::try_from(range.start);
            let count = u32::try_from(range.end - range.start);
            match (first, count) {
                (Ok(first), Ok(count)) => Ok((s.position, first, count)),
                _ => Err(format!(
                    "cannot write PLY: sensor origin {k} indexes beyond 2^32 points"
                )),
            }
        })
        .collect()
}

fn header(cloud: &PointCloud, double: bool, stations: usize) -> String {
    let position_ty = if double { "double" } else { "float" };
    let mut h = format!(
        "ply\nformat binary_little_endian 1.0\ncomment written by scan2twin\nelement vertex {}\n",
        cloud.len()
    );
    for axis in ["x", "y", "z"] {
        h.push_str(&format!("property {position_ty} {axis}\n"));
    }
    if cloud.normals.is_some() {
        h.push_str("property float nx\nproperty float ny\nproperty float nz\n");
    }
    if cloud.colors.is_some() {
        h.push_str("property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    if cloud.intensity.is_some() {
        h.push_str("property float intensity\n");
    }
    if stations > 0 {
        h.push_str(&format!(
            "element station {stations}\nproperty double x\nproperty double y\nproperty double z\n\
             property uint first\nproperty uint count\n"
        ));
    }
    h.push_str("end_header\n");
    h
}

fn record_size(cloud: &PointCloud, double: bool) -> usize {
    (if double { 24 } else { 12 })
        + if cloud.normals.is_some() { 12 } else { 0 }
        + if cloud.colors.is_some() { 3 } else { 0 }
        + if cloud.intensity.is_some() { 4 } else { 0 }
}

fn push_vertices(out: &mut Vec<u8>, cloud: &PointCloud, double: bool) {
    for (i, p) in cloud.points.iter().enumerate() {
        if double {
            // World = origin + offset in f64: exact for any f32 offset.
            for v in cloud.world(i) {
                out.extend_from_slice(&v.to_le_bytes());
            }
        } else {
            for v in p {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        if let Some(n) = cloud.normals.as_ref().and_then(|n| n.get(i)) {
            for v in n {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        if let Some(c) = cloud.colors.as_ref().and_then(|c| c.get(i)) {
            out.extend_from_slice(c);
        }
        if let Some(v) = cloud.intensity.as_ref().and_then(|v| v.get(i)) {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
}

/// Writes to `.<name>.tmp` beside `path`, then renames over `path`.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "cloud.ply".into());
    let tmp = path.with_file_name(format!(".{name}.tmp"));
    let result = std::fs::File::create(&tmp)
        .and_then(|mut f| {
            f.write_all(bytes)?;
            f.sync_all()
        })
        .and_then(|()| std::fs::rename(&tmp, path));
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(())
}
