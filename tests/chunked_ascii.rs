//! Issue 14: ascii PLY, PCD (ascii, binary, binary_compressed) and text read
//! in chunks give exactly what the whole-file reader gives — same points,
//! origin, attributes, stations, format, fields and record count — for chunk
//! sizes of 1, a few non-divisors and the default, on generated files with
//! colour, intensity, normals, NaN points and far coordinates, and on the
//! real PCL and Stanford files; malformed files give the same errors.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use scan2twin::cloud::SensorOrigin;
use scan2twin::io::{self, CloudFile, Colors};
use scan2twin::rng::Rng;

/// Chunk sizes to try: 1, non-divisors (also of the origin sample), the default.
const CHUNKS: [usize; 5] = [1, 7, 1000, 65_549, 0];

/// A point as the generators write it.
struct Point {
    xyz: [f64; 3],
    normal: [f32; 3],
    rgb: [u8; 3],
    intensity: f32,
}

/// `n` points near `base` (NaN every 97th when `nans`), deterministic.
fn points(n: usize, base: [f64; 3], nans: bool, seed: u64) -> Vec<Point> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|i| {
            let mut xyz = [0, 1, 2].map(|k| base[k] + rng.range(-20.0, 20.0));
            if nans && i % 97 == 5 {
                xyz = [f64::NAN; 3];
            }
            let c = rng.range(-1.0, 1.0) as f32;
            Point {
                xyz: xyz.map(|v| (v * 1e4).round() / 1e4),
                normal: [c, (1.0 - c * c).sqrt(), 0.0],
                rgb: [rng.below(256) as u8, rng.below(256) as u8, (i % 256) as u8],
                intensity: rng.below(4096) as f32,
            }
        })
        .collect()
}

/// The chunks of `path` collected like the whole-file reader collects them,
/// checking each chunk's size, origin and station on the way.
fn read_in_chunks(path: &Path, chunk_points: usize) -> Result<CloudFile, String> {
    let mut cloud = scan2twin::cloud::PointCloud::default();
    let (mut intensity, mut colors, mut normals) = (Vec::new(), Vec::new(), Vec::new());
    let (mut has_i, mut has_c, mut has_n) = (true, true, true);
    let mut ranges: Vec<Option<std::ops::Range<usize>>> = Vec::new();
    let mut first = true;
    let limit = if chunk_points == 0 { 65_536 } else { chunk_points };
    let info = io::read_chunks(path, chunk_points, &mut |chunk| {
        let n = chunk.points.len();
        assert!(n <= limit, "chunk of {n} points, asked for {limit}");
        if first {
            cloud.origin = chunk.origin;
            first = false;
        }
        assert_eq!(chunk.origin, cloud.origin, "every chunk has the file's origin");
        let start = cloud.points.len();
        cloud.points.extend_from_slice(&chunk.points);
        has_i &= chunk.intensity.as_ref().inspect(|v| intensity.extend_from_slice(v)).is_some();
        has_n &= chunk.normals.as_ref().inspect(|v| normals.extend_from_slice(v)).is_some();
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

/// Whole-file and chunked reads of `path` agree exactly, at every chunk size.
fn assert_same(path: &Path) -> CloudFile {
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
                    f.cloud.intensity.as_ref().map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                };
                let nbits = |f: &CloudFile| {
                    f.cloud.normals.as_ref().map(|v| v.iter().map(|n| n.map(f32::to_bits)).collect::<Vec<_>>())
                };
                assert_eq!(ibits(w), ibits(c), "{at}: intensity");
                assert_eq!(w.cloud.colors, c.cloud.colors, "{at}: colours");
                assert_eq!(nbits(w), nbits(c), "{at}: normals");
                assert_eq!(w.cloud.sensor_origins, c.cloud.sensor_origins, "{at}: stations");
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
    whole.unwrap_or_else(|e| panic!("{e}"))
}

fn ascii_ply(pts: &[Point], lists: bool, late_stations: bool) -> String {
    let n = pts.len();
    let mut s = format!(
        "ply\nformat ascii 1.0\ncomment generated\nelement vertex {n}\nproperty double x\n\
         property double y\nproperty double z\nproperty float nx\nproperty float ny\nproperty float nz\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\nproperty float intensity\n"
    );
    if lists {
        s.push_str("property list uchar int tags\n");
    }
    let stations = format!(
        "element station 2\nproperty double x\nproperty double y\nproperty double z\n\
         property uint first\nproperty uint count\n"
    );
    if !late_stations {
        s = s.replacen("element vertex", &format!("{stations}element vertex"), 1);
    }
    s.push_str("element face 2\nproperty list uchar int vertex_indices\n");
    if late_stations {
        s.push_str(&stations);
    }
    s.push_str("end_header\n");
    let station_lines = format!("1.5 2.5 3.5 0 {}\n-4 5 6 {} {}\n", n / 3, n / 3, n - n / 3);
    if !late_stations {
        s.push_str(&station_lines);
    }
    for (i, p) in pts.iter().enumerate() {
        let [x, y, z] = p.xyz;
        let [a, b, c] = p.normal;
        let [r, g, bl] = p.rgb;
        write!(s, "{x} {y} {z} {a} {b} {c} {r} {g} {bl} {}", p.intensity).unwrap();
        if lists {
            write!(s, " {} {}", i % 3, " 9".repeat(i % 3)).unwrap();
        }
        s.push('\n');
    }
    s.push_str("3 0 1 2\n4 0 1 2 3\n");
    if late_stations {
        s.push_str(&station_lines);
    }
    s
}

fn pcd(pts: &[Point], data: &str) -> Vec<u8> {
    let n = pts.len();
    let mut out = format!(
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z normal_x normal_y normal_z rgb intensity\n\
         SIZE 8 8 8 4 4 4 4 4\nTYPE F F F F F F U F\nCOUNT 1 1 1 1 1 1 1 1\nWIDTH {n}\nHEIGHT 1\n\
         VIEWPOINT 1 2 3 0.5 0.5 0.5 0.5\nPOINTS {n}\nDATA {data}\n"
    )
    .into_bytes();
    let rgb = |p: &Point| u32::from_be_bytes([0, p.rgb[0], p.rgb[1], p.rgb[2]]);
    if data == "ascii" {
        for p in pts {
            let [x, y, z] = p.xyz;
            let [a, b, c] = p.normal;
            let line = format!("{x} {y} {z} {a} {b} {c} {} {}\n", rgb(p), p.intensity);
            out.extend_from_slice(line.as_bytes());
        }
        return out;
    }
    // Field-major for binary_compressed, interleaved for binary.
    let fields: [&dyn Fn(&Point) -> Vec<u8>; 8] = [
        &|p| p.xyz[0].to_le_bytes().to_vec(),
        &|p| p.xyz[1].to_le_bytes().to_vec(),
        &|p| p.xyz[2].to_le_bytes().to_vec(),
        &|p| p.normal[0].to_le_bytes().to_vec(),
        &|p| p.normal[1].to_le_bytes().to_vec(),
        &|p| p.normal[2].to_le_bytes().to_vec(),
        &|p| rgb(p).to_le_bytes().to_vec(),
        &|p| p.intensity.to_le_bytes().to_vec(),
    ];
    if data == "binary" {
        for p in pts {
            fields.iter().for_each(|f| out.extend(f(p)));
        }
        return out;
    }
    let soa: Vec<u8> = fields.iter().flat_map(|f| pts.iter().flat_map(f)).collect();
    // Valid LZF of literal runs only (32 bytes at most each).
    let lzf: Vec<u8> = soa
        .chunks(32)
        .flat_map(|c| std::iter::once((c.len() - 1) as u8).chain(c.iter().copied()))
        .collect();
    out.extend((lzf.len() as u32).to_le_bytes());
    out.extend((soa.len() as u32).to_le_bytes());
    out.extend(lzf);
    out
}

/// Text rows: `x y z` then what `columns` asks for, with comments and blanks.
fn text(pts: &[Point], header: Option<&str>, columns: fn(&Point) -> String) -> String {
    let mut s = String::from("# generated\n\n");
    if let Some(h) = header {
        s.push_str(h);
        s.push('\n');
    }
    for (i, p) in pts.iter().enumerate() {
        let [x, y, z] = p.xyz;
        writeln!(s, "{x} {y} {z} {}", columns(p)).unwrap();
        if i % 500 == 3 {
            s.push_str("// a comment between rows\n\r\n");
        }
    }
    s
}

fn write(dir: &Path, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn ascii_ply_in_chunks_is_the_whole_file_read() {
    let dir = tempfile::tempdir().unwrap();
    let near = points(3001, [0.0; 3], true, 1);
    let far = points(70_001, [512_345.0, 5_403_210.0, 310.0], true, 2);
    for (name, pts, lists, late) in [
        ("near.ply", &near, false, false),
        ("lists_late_stations.ply", &near, true, true),
        ("far.ply", &far, false, true),
    ] {
        let f = assert_same(&write(dir.path(), name, ascii_ply(pts, lists, late)));
        assert_eq!(f.records, pts.len() as u64);
        let finite: Vec<&Point> = pts.iter().filter(|p| p.xyz[0].is_finite()).collect();
        assert_eq!(f.cloud.len(), finite.len());
        let w = f.cloud.world(finite.len() - 1);
        let last = finite[finite.len() - 1].xyz;
        assert!((0..3).all(|k| (w[k] - last[k]).abs() < 1e-3), "{w:?} vs {last:?}");
        assert_eq!(f.cloud.sensor_origins.len(), 2);
        assert!(f.cloud.colors.is_some() && f.cloud.normals.is_some() && f.cloud.intensity.is_some());
    }
}

#[test]
fn pcd_in_chunks_is_the_whole_file_read() {
    let dir = tempfile::tempdir().unwrap();
    let pts = points(70_001, [512_345.0, 5_403_210.0, 310.0], true, 3);
    for data in ["ascii", "binary", "binary_compressed"] {
        let path = write(dir.path(), &format!("{data}.pcd"), pcd(&pts, data));
        assert_eq!(io::chunks::expected_points(&path), Some(70_001));
        let f = assert_same(&path);
        assert_eq!(f.format, format!("PCD 0.7 {data}"));
        let finite = pts.iter().filter(|p| p.xyz[0].is_finite()).count();
        assert_eq!((f.records, f.cloud.len()), (70_001, finite));
        assert_eq!(f.cloud.sensor_origins.len(), 1);
        assert_eq!(f.cloud.sensor_origins[0].points, 0..finite);
        let c = f.cloud.colors.as_ref().unwrap();
        assert_eq!(c[0], pts[0].rgb, "{data}: packed colour");
        assert_eq!(f.cloud.intensity.as_ref().unwrap()[1], pts[1].intensity);
    }
}

#[test]
fn text_in_chunks_is_the_whole_file_read() {
    let dir = tempfile::tempdir().unwrap();
    let pts = points(70_001, [0.0; 3], true, 4);
    let far = points(3_001, [512_345.0, 5_403_210.0, 310.0], false, 5);
    let rgbi = |p: &Point| format!("{} {} {} {}", p.rgb[0], p.rgb[1], p.rgb[2], p.intensity);
    let normals = |p: &Point| format!("{} {} {}", p.normal[0], p.normal[1], p.normal[2]);
    let nine = |p: &Point| format!("{} {} {} {}", p.rgb[0], p.rgb[1], p.rgb[2], normals_of(p));
    let cases: [(&str, &[Point], Option<&str>, fn(&Point) -> String); 6] = [
        ("rgbi.xyz", &pts, None, rgbi),
        ("normals.txt", &pts, None, normals),
        ("nine.asc", &far, None, nine),
        ("named.csv", &far, Some("X;Y;Z;Red;Green;Blue;Intensity"), rgbi),
        ("plain.xyz", &far, None, |_| String::new()),
        ("scan.pts", &far, Some("3001"), |p| format!("{} 1 2 3", p.intensity)),
    ];
    for (name, pts, header, columns) in cases {
        let path = write(dir.path(), name, text(pts, header, columns));
        let estimate = io::chunks::expected_points(&path).unwrap();
        let n = pts.len() as f64;
        assert!((estimate as f64 - n).abs() < 0.1 * n, "{name}: estimate {estimate} for {n}");
        let f = assert_same(&path);
        assert_eq!(f.records, pts.len() as u64, "{name}");
    }
    let f = io::read_cloud(&dir.path().join("rgbi.xyz")).unwrap();
    assert_eq!(f.fields, ["x", "y", "z", "red", "green", "blue", "intensity"]);
    let nine = io::read_cloud(&dir.path().join("nine.asc")).unwrap();
    assert!(nine.cloud.colors.is_some() && nine.cloud.normals.is_some());
    let pts_file = io::read_cloud(&dir.path().join("scan.pts")).unwrap();
    assert_eq!(pts_file.cloud.colors.as_ref().unwrap()[0], [1, 2, 3]);
}

fn normals_of(p: &Point) -> String {
    format!("{} {} {}", p.normal[0], p.normal[1], p.normal[2])
}

#[test]
fn a_colour_column_that_leaves_0_to_255_late_in_the_file_is_still_seen() {
    // The positional rule looks at whole columns: a value of 300 in row 70 000
    // makes the three columns normals, not colour, in chunks as in the whole file.
    let dir = tempfile::tempdir().unwrap();
    let pts = points(70_001, [0.0; 3], false, 6);
    let mut rows = text(&pts, None, |p| format!("{} {} {}", p.rgb[0], p.rgb[1], p.rgb[2]));
    rows.push_str("1 2 3 300 0 0\n");
    let path = write(dir.path(), "late.xyz", rows);
    let f = assert_same(&path);
    assert!(f.cloud.colors.is_none() && f.cloud.normals.is_some());
}

#[test]
fn real_ascii_and_compressed_files_read_the_same_in_chunks() {
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/scans");
    let files = [
        "pcl/bun0.pcd",
        "pcl/sac_plane_test.pcd",
        "pcl/lamppost.pcd",
        "pcl/milk_color.pcd",
        "pcl/office1.pcd",
        "pcl/table_scene_mug_stereo_textured.pcd",
        "stanford_bunny/bun000.ply",
        "stanford_bunny/bun_zipper_res2.ply",
    ];
    let present: Vec<PathBuf> = files.iter().map(|f| data.join(f)).filter(|p| p.exists()).collect();
    assert!(!present.is_empty() || !data.exists(), "no listed file found under {}", data.display());
    for path in present {
        let f = assert_same(&path);
        assert!(f.cloud.len() > 0, "{}", path.display());
        if path.extension().is_some_and(|e| e == "pcd") {
            assert_eq!(io::chunks::expected_points(&path), Some(f.records));
        }
    }
}

#[test]
fn malformed_files_fail_the_same_way_in_chunks() {
    let dir = tempfile::tempdir().unwrap();
    let pts = points(200, [0.0; 3], false, 7);
    let ply = ascii_ply(&pts, false, false);
    let pcd_ascii = String::from_utf8(pcd(&pts, "ascii")).unwrap();
    let pcd_binary = pcd(&pts, "binary");
    let xyz = text(&pts, None, |p| format!("{}", p.intensity));
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("bad_value.ply", ply.replacen("\n1.5 2.5", "\n1.5 oops", 1).into_bytes(), "line"),
        ("short.ply", ply[..ply.len() - 40].as_bytes().to_vec(), "file ends"),
        ("face_index.ply", ply.replace("3 0 1 2\n", "3 0 1 999\n").into_bytes(), "out of range"),
        ("station_range.ply", ply.replacen("-4 5 6 66 134", "-4 5 6 66 135", 1).into_bytes(), "station 1"),
        ("no_header_end.ply", b"ply\nformat ascii 1.0\nelement vertex 1\n".to_vec(), "end_header"),
        ("bad_value.pcd", bad_first_row(&pcd_ascii).into_bytes(), "line 12"),
        ("short_ascii.pcd", pcd_ascii[..pcd_ascii.len() - 30].as_bytes().to_vec(), "file ends at point"),
        ("short_binary.pcd", pcd_binary[..pcd_binary.len() - 3].to_vec(), "only"),
        ("bad_data.pcd", pcd_ascii.replace("DATA ascii", "DATA zip").into_bytes(), "unknown DATA"),
        ("ragged.xyz", format!("{xyz}1 2\n").into_bytes(), "expected 4 values"),
        ("not_a_number.xyz", format!("{xyz}1 2 x 4\n").into_bytes(), "column 3"),
        ("comments_only.xyz", b"# nothing\n\n".to_vec(), "no data rows"),
        ("one_long_line.xyz", vec![b'7'; (1 << 20) + 10], "longer than"),
    ];
    for (name, bytes, expect) in cases {
        let path = write(dir.path(), name, bytes);
        let whole = io::read_cloud(&path).expect_err(name).to_string();
        assert!(whole.contains(expect) && whole.contains(name), "{name}: {whole}");
        for chunk_points in CHUNKS {
            let chunked = read_in_chunks(&path, chunk_points).expect_err(name);
            assert_eq!(whole, chunked, "{name} at chunk size {chunk_points}");
        }
    }
}

/// The PCD text with its first data row (line 12) starting with a non-number.
fn bad_first_row(pcd: &str) -> String {
    let mut lines: Vec<String> = pcd.lines().map(str::to_string).collect();
    lines[11] = format!("x{}", lines[11]);
    lines.join("\n") + "\n"
}
