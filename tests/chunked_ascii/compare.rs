//! The two ways to read a file side by side: the chunks of `io::read_chunks`
//! collected the way `io::read_cloud` collects a file, and the check that
//! both give exactly the same cloud (or the same error).

use std::path::Path;

use scan2twin::cloud::SensorOrigin;
use scan2twin::io::{self, CloudFile, Colors};

/// Chunk sizes to try: 1, non-divisors (also of the origin sample), the default.
pub const CHUNKS: [usize; 5] = [1, 7, 1000, 65_549, 0];

/// The chunks of `path` collected like the whole-file reader collects them,
/// checking each chunk's size, origin and station on the way.
pub fn read_in_chunks(path: &Path, chunk_points: usize) -> Result<CloudFile, String> {
    let mut cloud = scan2twin::cloud::PointCloud::default();
    let (mut intensity, mut colors, mut normals) = (Vec::new(), Vec::new(), Vec::new());
    let (mut has_i, mut has_c, mut has_n) = (true, true, true);
    let mut ranges: Vec<Option<std::ops::Range<usize>>> = Vec::new();
    let mut first = true;
    let limit = if chunk_points == 0 {
        65_536
    } else {
        chunk_points
    };
    let info = io::read_chunks(path, chunk_points, &mut |chunk| {
        let n = chunk.points.len();
        assert!(n <= limit, "chunk of {n} points, asked for {limit}");
        if first {
            cloud.origin = chunk.origin;
            first = false;
        }
        assert_eq!(
            chunk.origin, cloud.origin,
            "every chunk has the file's origin"
        );
        let start = cloud.points.len();
        cloud.points.extend_from_slice(&chunk.points);
        has_i &= chunk
            .intensity
            .as_ref()
            .inspect(|v| intensity.extend_from_slice(v))
            .is_some();
        has_n &= chunk
            .normals
            .as_ref()
            .inspect(|v| normals.extend_from_slice(v))
            .is_some();
        has_c &= match &chunk.colors {
            Some(Colors::Rgb8(v)) => {
                colors.extend_from_slice(v);
                true
            }
            _ => false,
        };
        if let Some(s) = chunk.station {
            ranges.resize(ranges.len().max(s + 1), None);
            let r = ranges[s].get_or_insert(start..start);
            assert_eq!(r.end, start, "a station's chunks are consecutive");
            r.end = start + n;
        }
        Ok(())
    })
    .map_err(|e| e.to_string())?;
    let any = !cloud.points.is_empty();
    cloud.intensity = (has_i && any).then_some(intensity);
    cloud.colors = (has_c && any).then_some(colors);
    cloud.normals = (has_n && any).then_some(normals);
    let mut cursor = 0;
    cloud.sensor_origins = info
        .stations
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let points = ranges.get(k).cloned().flatten().unwrap_or(cursor..cursor);
            cursor = points.end;
            SensorOrigin {
                position: s.position,
                world_from_sensor: s.world_from_sensor,
                points,
            }
        })
        .collect();
    Ok(CloudFile {
        cloud,
        format: info.format,
        fields: info.fields,
        records: info.records,
    })
}

/// Whole-file and chunked reads of `path` agree exactly, at every chunk size,
/// and fails the test if the whole-file read fails.
pub fn assert_same(path: &Path) -> CloudFile {
    agree(path).unwrap_or_else(|e| panic!("{e}"))
}

/// Whole-file and chunked reads of `path` agree exactly, at every chunk size:
/// the same cloud and file info, or the same error; the whole-file result.
pub fn agree(path: &Path) -> Result<CloudFile, String> {
    let whole = io::read_cloud(path).map_err(|e| e.to_string());
    for chunk_points in CHUNKS {
        let chunked = read_in_chunks(path, chunk_points);
        match (&whole, &chunked) {
            (Ok(w), Ok(c)) => {
                let at = format!("{} at chunk size {chunk_points}", path.display());
                // Compared as bits, so -0.0 against 0.0 would show too.
                let bits = |f: &CloudFile| -> Vec<[u32; 3]> {
                    f.cloud.points.iter().map(|p| p.map(f32::to_bits)).collect()
                };
                assert_eq!(bits(w), bits(c), "{at}: points");
                assert_eq!(w.cloud.origin, c.cloud.origin, "{at}: origin");
                // As bits: real files hold NaN normals, and NaN ≠ NaN.
                let ibits = |f: &CloudFile| {
                    f.cloud
                        .intensity
                        .as_ref()
                        .map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                };
                let nbits = |f: &CloudFile| {
                    f.cloud
                        .normals
                        .as_ref()
                        .map(|v| v.iter().map(|n| n.map(f32::to_bits)).collect::<Vec<_>>())
                };
                assert_eq!(ibits(w), ibits(c), "{at}: intensity");
                assert_eq!(w.cloud.colors, c.cloud.colors, "{at}: colours");
                assert_eq!(nbits(w), nbits(c), "{at}: normals");
                assert_eq!(
                    w.cloud.sensor_origins, c.cloud.sensor_origins,
                    "{at}: stations"
                );
                assert_eq!(
                    (&w.format, &w.fields, w.records),
                    (&c.format, &c.fields, c.records),
                    "{at}: file info"
                );
            }
            (Err(w), Err(c)) => assert_eq!(w, c, "{}: errors differ", path.display()),
            (w, c) => panic!(
                "{} at chunk size {chunk_points}: whole {:?}, chunked {:?}",
                path.display(),
                w.as_ref().map(|f| f.cloud.len()),
                c.as_ref().map(|f| f.cloud.len())
            ),
        }
    }
    whole
}
