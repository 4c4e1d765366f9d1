//! LAS/LAZ and E57 readers (and the E57 writer) on the real third-party files listed
//! in `tests/data/MANIFEST.md`, plus damaged copies of them.
//!
//! Where this reader and the manifest disagree, the test asserts what the file
//! itself says and the comment explains why (two E57 files: the manifest counts
//! finite records, E57 counts points whose invalid state is 0).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};

use scan2twin::cloud::{PointCloud, SensorOrigin};
use scan2twin::io::{self, e57 as e57io, las as lasio};

fn scan(rel: &str) -> PathBuf {
    common::data(&format!("scans/{rel}"))
}

/// A scratch file unique to this test process, deleted when dropped. Each gets
/// its own folder: with one shared folder, a test dropping the last file removed
/// it while another test was about to write into it.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Scratch {
        let dir = std::env::temp_dir().join(format!(
            "scan2twin-read_las_e57-{}-{name}",
            std::process::id()
        ));
        std::fs::create_dir_all(&dir).expect("create scratch dir");
        Scratch(dir.join(name))
    }
}

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
        if let Some(dir) = self.0.parent() {
            let _ = std::fs::remove_dir(dir);
        }
    }
}

fn scratch(name: &str) -> Scratch {
    Scratch::new(name)
}

fn extent(cloud: &PointCloud) -> [f64; 3] {
    cloud.bounds().expect("non-empty cloud").extent()
}

/// `a` ≈ `b` to `rel` of the larger magnitude (and `abs` near zero).
fn close(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    (a - b).abs() <= abs.max(rel * a.abs().max(b.abs()))
}

// ---------------------------------------------------------------- LAS / LAZ

/// (file, valid points, format, extents as MANIFEST.md rounds them, in CRS units).
const LAS_FILES: &[(&str, usize, &str, [f64; 3])] = &[
    (
        "las/32-1-472-150-76.laz",
        5658,
        "LAS 1.1 pdrf 1 (LAZ)",
        [800.0, 27.5, 203.0],
    ),
    (
        "las/autzen.copc.laz",
        107,
        "LAS 1.4 pdrf 7 (LAZ)",
        [3.14e3, 4.51e3, 97.6],
    ),
    (
        "las/autzen.las",
        106,
        "LAS 1.2 pdrf 1",
        [3.25e3, 4.38e3, 129.0],
    ),
    (
        "las/autzen.laz",
        106,
        "LAS 1.2 pdrf 3 (LAZ)",
        [3.25e3, 4.38e3, 129.0],
    ),
    (
        "las/extra-bytes.las",
        1065,
        "LAS 1.2 pdrf 3",
        [3.36e3, 4.64e3, 180.0],
    ),
    (
        "las/extrabytes.laz",
        1065,
        "LAS 1.2 pdrf 3 (LAZ)",
        [3.36e3, 4.64e3, 180.0],
    ),
    (
        "las/point-time-color.las",
        1065,
        "LAS 1.2 pdrf 3",
        [999.0, 1.39e3, 54.8],
    ),
    (
        "las/point-time-color.laz",
        1065,
        "LAS 1.2 pdrf 3 (LAZ)",
        [999.0, 1.39e3, 54.8],
    ),
    (
        "las/point10.las",
        1065,
        "LAS 1.2 pdrf 0",
        [999.0, 1.39e3, 54.8],
    ),
    (
        "las/point10.laz",
        1065,
        "LAS 1.2 pdrf 0 (LAZ)",
        [999.0, 1.39e3, 54.8],
    ),
];

#[test]
fn las_files_have_the_manifest_point_counts_formats_and_header_bounds() {
    for &(rel, points, format, manifest_extent) in LAS_FILES {
        let path = scan(rel);
        let file = io::read_cloud(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(file.cloud.len(), points, "{rel}");
        assert_eq!(file.records, points as u64, "{rel}");
        assert_eq!(file.format, format, "{rel}");

        let header = las::Reader::from_path(&path)
            .expect("las crate opens it")
            .header()
            .clone();
        let hb = header.bounds();
        let (hmin, hmax) = (
            [hb.min.x, hb.min.y, hb.min.z],
            [hb.max.x, hb.max.y, hb.max.z],
        );
        let b = file.cloud.bounds().expect("points");
        for a in 0..3 {
            let tol = 1e-3 * (hmax[a] - hmin[a]).max(1.0);
            assert!(
                close(b.min[a], hmin[a], 0.0, tol),
                "{rel} axis {a} min {} vs header {}",
                b.min[a],
                hmin[a]
            );
            assert!(
                close(b.max[a], hmax[a], 0.0, tol),
                "{rel} axis {a} max {} vs header {}",
                b.max[a],
                hmax[a]
            );
            // MANIFEST.md gives three significant digits.
            assert!(
                close(b.extent()[a], manifest_extent[a], 6e-3, 0.0),
                "{rel} axis {a} extent {:?}",
                b.extent()
            );
        }
        assert!(
            file.cloud.intensity.is_some(),
            "{rel}: every LAS format has intensity"
        );
        let has_color = format.contains("pdrf 3") || format.contains("pdrf 7");
        assert_eq!(file.cloud.colors.is_some(), has_color, "{rel}");
        for f in [
            "x",
            "y",
            "z",
            "intensity",
            "return_number",
            "classification",
        ] {
            assert!(
                file.fields.iter().any(|n| n == f),
                "{rel} fields {:?} lack {f}",
                file.fields
            );
        }
        if has_color {
            assert!(
                file.fields.iter().any(|n| n == "gps_time")
                    && file.fields.iter().any(|n| n == "red"),
                "{rel}"
            );
        }
    }
}

#[test]
fn las_keeps_millimetres_of_utm_and_state_plane_coordinates() {
    // 32-1-472-150-76.laz: UTM northings near 6.7e6 m; autzen: Oregon Lambert feet.
    for rel in [
        "las/32-1-472-150-76.laz",
        "las/autzen.las",
        "las/point-time-color.laz",
    ] {
        let path = scan(rel);
        let file = lasio::read(&path).unwrap_or_else(|e| panic!("{e}"));
        let mut reader = las::Reader::from_path(&path).expect("open");
        let reference: Vec<las::Point> = reader
            .read_all()
            .expect("read")
            .points()
            .collect::<Result<_, _>>()
            .expect("decode");
        assert_eq!(reference.len(), file.cloud.len());
        for (i, p) in reference.iter().enumerate() {
            let w = file.cloud.world(i);
            for (a, want) in [p.x, p.y, p.z].into_iter().enumerate() {
                assert!(
                    (w[a] - want).abs() < 2e-4,
                    "{rel} point {i} axis {a}: {} vs {want}",
                    w[a]
                );
            }
            assert_eq!(
                file.cloud.intensity.as_ref().map(|v| v[i]),
                Some(f32::from(p.intensity))
            );
        }
    }
}

#[test]
fn las_and_laz_twins_give_the_same_points() {
    for (a, b) in [
        ("las/autzen.las", "las/autzen.laz"),
        ("las/point10.las", "las/point10.laz"),
        ("las/point-time-color.las", "las/point-time-color.laz"),
        ("las/extra-bytes.las", "las/extrabytes.laz"),
    ] {
        let (fa, fb) = (
            lasio::read(&scan(a)).expect(a),
            lasio::read(&scan(b)).expect(b),
        );
        assert_eq!(fa.cloud.len(), fb.cloud.len(), "{a} vs {b}");
        for i in 0..fa.cloud.len() {
            let (pa, pb) = (fa.cloud.world(i), fb.cloud.world(i));
            assert!(
                (0..3).all(|k| (pa[k] - pb[k]).abs() < 1e-6),
                "{a} vs {b} point {i}: {pa:?} {pb:?}"
            );
        }
        assert_eq!(fa.cloud.intensity, fb.cloud.intensity, "{a} vs {b}");
        if fa.cloud.colors.is_some() && fb.cloud.colors.is_some() {
            assert_eq!(fa.cloud.colors, fb.cloud.colors, "{a} vs {b}");
        }
    }
}

#[test]
fn las_header_claiming_more_points_than_the_file_holds_is_an_error() {
    // LAS 1.2: legacy point count is the u32 at byte 107.
    for rel in ["las/autzen.las", "las/autzen.laz"] {
        let mut bytes = std::fs::read(scan(rel)).expect("read");
        bytes[107..111].copy_from_slice(&4_000_000_000u32.to_le_bytes());
        let name = format!("huge-count-{}", rel.replace('/', "-"));
        let path = scratch(&name);
        std::fs::write(&path, &bytes).expect("write");
        let err = lasio::read(&path).expect_err("a 4e9-point claim in a 5 kB file must fail");
        let msg = err.to_string();
        assert!(msg.contains(&name), "{msg}");
        assert!(msg.contains("4000000000"), "{msg}");
    }
}

// ---------------------------------------------------------------------- E57

/// (file, valid points, records, extents as MANIFEST.md rounds them).
const E57_FILES: &[(&str, usize, u64, Option<[f64; 3]>)] = &[
    (
        "e57/bunnyDouble.e57",
        30571,
        30571,
        Some([0.156, 0.147, 0.121]),
    ),
    (
        "e57/bunnyInt19.e57",
        30571,
        30571,
        Some([0.156, 0.147, 0.121]),
    ),
    // MANIFEST.md says 3 valid points: its three records have cartesianInvalidState
    // 0, 1 and 2 (valid, direction only, invalid), so E57 defines one point. The
    // manifest's 6 × 6 × 6 extent is the cartesianBounds over all three records.
    ("e57/cartesian_invalid_state_single.e57", 1, 3, None),
    ("e57/empty.e57", 0, 0, None),
    ("e57/empty_pc.e57", 0, 0, None),
    (
        "e57/las2e57_no_images_tag.e57",
        153,
        153,
        Some([1.0, 1.0, 1.0]),
    ),
    (
        "e57/pumpAVisualReferenceImage.e57",
        155201,
        155201,
        Some([4.63, 4.51, 3.74]),
    ),
    // libE57Format's reproduction of cry-inc/e57 issue 12: all 2651 records are
    // valid spherical zeros, so every point is the scanner origin.
    ("e57/read_error.e57", 2651, 2651, None),
    ("e57/testWithNormals.e57", 2, 2, None),
    (
        "e57/tinyCartesianFloatRgb.e57",
        2090,
        2090,
        Some([3.01, 3.0, 3.01]),
    ),
    // MANIFEST.md says 360: the generator (libE57Format test data) sets
    // sphericalInvalidState = i % 2, so the odd 180 records are direction-only.
    ("e57/tiny_spherical.e57", 180, 360, None),
];

#[test]
fn e57_files_have_the_valid_point_counts_and_cartesian_bounds() {
    for &(rel, points, records, manifest_extent) in E57_FILES {
        let path = scan(rel);
        let file = io::read_cloud(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(file.cloud.len(), points, "{rel}");
        assert_eq!(file.records, records, "{rel}");
        assert!(file.format.starts_with("E57 1.0"), "{rel}: {}", file.format);
        assert!(
            file.cloud.points.iter().flatten().all(|c| c.is_finite()),
            "{rel}"
        );

        let reader = e57::E57Reader::from_file(&path).expect("e57 crate opens it");
        let scans = reader.pointclouds();
        assert_eq!(
            file.cloud.sensor_origins.len(),
            scans.len(),
            "{rel}: one station per scan"
        );
        if let Some(want) = manifest_extent {
            let got = extent(&file.cloud);
            // None of these files has a pose, so cartesianBounds are world bounds.
            assert!(scans.iter().all(|s| s.transform.is_none()), "{rel}");
            let b = scans[0].cartesian_bounds.as_ref().expect("cartesianBounds");
            let bounds = [(b.x_min, b.x_max), (b.y_min, b.y_max), (b.z_min, b.z_max)];
            for a in 0..3 {
                let (min, max) = (bounds[a].0.expect("min"), bounds[a].1.expect("max"));
                assert!(
                    close(got[a], max - min, 1e-3, 1e-6),
                    "{rel} axis {a}: {} vs bounds {}",
                    got[a],
                    max - min
                );
                assert!(
                    close(got[a], want[a], 6e-3, 0.0),
                    "{rel} axis {a}: {} vs manifest {}",
                    got[a],
                    want[a]
                );
            }
        }
    }
}

#[test]
fn pump_scan_has_colours_and_intensity() {
    let file =
        e57io::read(&scan("e57/pumpAVisualReferenceImage.e57")).unwrap_or_else(|e| panic!("{e}"));
    let cloud = &file.cloud;
    assert_eq!(cloud.len(), 155201);
    let colors = cloud.colors.as_ref().expect("colours");
    let intensity = cloud.intensity.as_ref().expect("intensity");
    assert_eq!((colors.len(), intensity.len()), (cloud.len(), cloud.len()));
    // A real photo-coloured scan spans most of the 8-bit range.
    let max = colors.iter().flatten().max().copied();
    let min = colors.iter().flatten().min().copied();
    assert!(
        max > Some(200) && min < Some(50),
        "colour range {min:?}..{max:?}"
    );
    // Intensity is a ScaledInteger 0..32767 × 1/32767 in the file: kept as stored.
    assert!(intensity.iter().all(|&i| (0.0..=1.0 + 1e-6).contains(&i)));
    assert!(intensity.iter().any(|&i| i > 0.1));
    for f in ["cartesianX", "intensity", "colorRed", "rowIndex"] {
        assert!(file.fields.iter().any(|n| n == f), "{:?}", file.fields);
    }
    let station = &cloud.sensor_origins[0];
    assert_eq!(station.points, 0..cloud.len());
}

#[test]
fn spherical_scans_convert_to_finite_cartesian_points() {
    let file = e57io::read(&scan("e57/tiny_spherical.e57")).unwrap_or_else(|e| panic!("{e}"));
    // Every valid record has range 1 around a pose-less scanner at the origin.
    for i in 0..file.cloud.len() {
        let p = file.cloud.world(i);
        let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        assert!((r - 1.0).abs() < 1e-5, "point {i} at range {r}");
    }
    let file = e57io::read(&scan("e57/read_error.e57")).unwrap_or_else(|e| panic!("{e}"));
    assert!(file.cloud.points.iter().flatten().all(|c| c.is_finite()));
    assert!(file.cloud.colors.is_some() && file.cloud.intensity.is_some());
}

#[test]
fn normals_are_read_from_the_normals_extension() {
    let file = e57io::read(&scan("e57/testWithNormals.e57")).unwrap_or_else(|e| panic!("{e}"));
    let normals = file.cloud.normals.as_ref().expect("normals");
    assert_eq!(normals.len(), 2);
    for n in normals {
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        assert!((len - 1.0).abs() < 1e-5, "{n:?}");
    }
}

#[test]
fn empty_e57_files_are_valid_and_empty() {
    for rel in ["e57/empty.e57", "e57/empty_pc.e57"] {
        let file = e57io::read(&scan(rel)).unwrap_or_else(|e| panic!("{e}"));
        assert!(file.cloud.is_empty(), "{rel}");
        assert_eq!(file.records, 0);
        assert_eq!(
            file.cloud.attribute_names(),
            ["x", "y", "z"],
            "{rel}: an empty cloud claims no attributes"
        );
    }
}

#[test]
fn broken_e57_files_give_errors_that_name_the_file() {
    for (name, says) in [
        ("bad-crc.e57", "checksum"),
        ("corrupt_crc.e57", "checksum"),
        ("InvalidCVHeader.e57", "compressed vector"),
        ("ZeroPointsInvalid.e57", "compressed vector"),
    ] {
        let err = io::read_cloud(&scan(&format!("e57/{name}"))).expect_err(name);
        let msg = err.to_string();
        assert!(msg.contains(name), "{msg}");
        assert!(msg.contains(says), "{name}: {msg}");
        assert!(matches!(err, io::Error::Format { .. }), "{name}: {err:?}");
    }
}

/// Truncated and bit-flipped copies must give an error or a cloud, never a panic
/// or a hang.
#[test]
fn damaged_copies_never_panic() {
    for rel in [
        "e57/tinyCartesianFloatRgb.e57",
        "e57/tiny_spherical.e57",
        "las/autzen.las",
        "las/autzen.laz",
    ] {
        let original = std::fs::read(scan(rel)).expect("read");
        let ext = Path::new(rel)
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("bin");
        let mut variants: Vec<Vec<u8>> = [0.1, 0.5, 0.9, 0.999]
            .iter()
            .map(|f| original[..(original.len() as f64 * f) as usize].to_vec())
            .collect();
        for k in 1..64 {
            let mut flipped = original.clone();
            let at = (k * 7919 * 13) % flipped.len();
            flipped[at] ^= 0x5a;
            variants.push(flipped);
        }
        for (i, bytes) in variants.iter().enumerate() {
            let path = scratch(&format!("damaged-{}-{i}.{ext}", rel.replace('/', "-")));
            std::fs::write(&path, bytes).expect("write");
            if let Err(e) = io::read_cloud(&path) {
                assert!(e.to_string().contains("damaged-"), "{e}");
            }
        }
    }
}

// --------------------------------------------------------------- E57 writer

/// Two stations 12 m apart in a georeferenced frame, the second turned 90° about z
/// and tilted, with colours, intensity and normals.
fn two_station_cloud() -> PointCloud {
    let origin = [512_300.0, 5_403_100.0, 210.0];
    let mut points = Vec::new();
    for i in 0..300 {
        let t = i as f32 * 0.1;
        points.push([
            t.sin() * 5.0,
            t.cos() * 3.0 + 1.0,
            (t * 0.37).sin() * 2.0 + 1.5,
        ]);
    }
    let n = points.len();
    let yaw = std::f64::consts::FRAC_PI_2;
    let tilt = 0.1f64;
    // world_from_sensor = Rz(yaw) · Rx(tilt), translated to the station.
    let (cy, sy, ct, st) = (yaw.cos(), yaw.sin(), tilt.cos(), tilt.sin());
    let second = [
        [cy, -sy * ct, sy * st, origin[0] + 12.0],
        [sy, cy * ct, -cy * st, origin[1] + 0.5],
        [0.0, st, ct, origin[2] + 1.8],
        [0.0, 0.0, 0.0, 1.0],
    ];
    PointCloud {
        origin,
        normals: Some(
            (0..n)
                .map(|i| {
                    if i % 2 == 0 {
                        [0.0, 0.0, 1.0]
                    } else {
                        [0.6, 0.8, 0.0]
                    }
                })
                .collect(),
        ),
        colors: Some(
            (0..n)
                .map(|i| [i as u8, (255 - i % 256) as u8, 7])
                .collect(),
        ),
        intensity: Some((0..n).map(|i| i as f32 * 0.25).collect()),
        sensor_origins: vec![
            SensorOrigin {
                position: [origin[0], origin[1], origin[2] + 1.5],
                world_from_sensor: None,
                points: 0..170,
            },
            SensorOrigin {
                position: [second[0][3], second[1][3], second[2][3]],
                world_from_sensor: Some(second),
                points: 170..n,
            },
        ],
        points,
    }
}

#[test]
fn e57_write_then_read_gives_back_points_and_stations() {
    let cloud = two_station_cloud();
    let path = scratch("two-stations.e57");
    e57io::write(&path, &cloud).unwrap_or_else(|e| panic!("{e}"));
    let back = e57io::read(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(back.cloud.len(), cloud.len());
    assert_eq!(back.records, cloud.len() as u64);
    for i in 0..cloud.len() {
        let (a, b) = (cloud.world(i), back.cloud.world(i));
        assert!(
            (0..3).all(|k| (a[k] - b[k]).abs() < 1e-5),
            "point {i}: {a:?} vs {b:?}"
        );
    }
    assert_eq!(back.cloud.colors, cloud.colors);
    assert_eq!(back.cloud.intensity, cloud.intensity);
    let (na, nb) = (
        cloud.normals.as_ref().expect("n"),
        back.cloud.normals.as_ref().expect("n"),
    );
    assert!(na
        .iter()
        .zip(nb)
        .all(|(a, b)| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-6)));

    assert_eq!(back.cloud.sensor_origins.len(), 2);
    for (want, got) in cloud.sensor_origins.iter().zip(&back.cloud.sensor_origins) {
        assert_eq!(got.points, want.points);
        assert!(
            (0..3).all(|k| (got.position[k] - want.position[k]).abs() < 1e-9),
            "{got:?}"
        );
        let pose = got.world_from_sensor.expect("written scans carry a pose");
        if let Some(m) = want.world_from_sensor {
            assert!(
                (0..4).all(|r| (0..4).all(|c| (pose[r][c] - m[r][c]).abs() < 1e-9)),
                "{pose:?} vs {m:?}"
            );
        }
    }
}

#[test]
fn e57_output_is_deterministic() {
    let cloud = two_station_cloud();
    let (a, b) = (scratch("det-a.e57"), scratch("det-b.e57"));
    e57io::write(&a, &cloud).expect("write a");
    e57io::write(&b, &cloud).expect("write b");
    assert_eq!(
        std::fs::read(&*a).expect("a"),
        std::fs::read(&*b).expect("b")
    );
}

#[test]
fn e57_rewrite_of_a_real_scan_keeps_every_point() {
    let original = e57io::read(&scan("e57/tinyCartesianFloatRgb.e57")).expect("read");
    let path = scratch("tiny-rewritten.e57");
    e57io::write(&path, &original.cloud).unwrap_or_else(|e| panic!("{e}"));
    let back = e57io::read(&path).expect("read back");
    assert_eq!(back.cloud.len(), original.cloud.len());
    assert_eq!(back.cloud.colors, original.cloud.colors);
    let (a, b) = (
        original.cloud.bounds().expect("a"),
        back.cloud.bounds().expect("b"),
    );
    assert!(
        (0..3).all(|k| (a.min[k] - b.min[k]).abs() < 1e-5 && (a.max[k] - b.max[k]).abs() < 1e-5)
    );
}

#[test]
fn e57_write_rejects_overlapping_stations() {
    let mut cloud = two_station_cloud();
    cloud.sensor_origins[1].points.start = 100;
    let path = scratch("overlap.e57");
    let err = e57io::write(&path, &cloud).expect_err("overlap");
    assert!(
        err.to_string().contains("overlap.e57") && err.to_string().contains("both claim"),
        "{err}"
    );
    assert!(!path.exists(), "no half-written file is left behind");
}

#[test]
fn e57_write_of_an_empty_cloud_reads_back_empty() {
    let path = scratch("empty-written.e57");
    e57io::write(&path, &PointCloud::default()).unwrap_or_else(|e| panic!("{e}"));
    let back = e57io::read(&path).unwrap_or_else(|e| panic!("{e}"));
    assert!(back.cloud.is_empty());
    assert_eq!(back.records, 0);
}

// ------------------------------------------------------------- chunked reads

/// The chunked readers deliver exactly the points, attributes and stations of
/// the whole-file read, in bounded chunks that never mix stations.
#[test]
fn chunked_reads_give_the_whole_file_read() {
    // Its own folder: a `Scratch` removes the shared one when it is the last out.
    let dir = tempfile::tempdir().expect("dir");
    let written = dir.path().join("two-stations.e57");
    e57io::write(&written, &two_station_cloud()).unwrap_or_else(|e| panic!("{e}"));
    for path in [
        scan("las/autzen.las"),
        scan("las/point-time-color.laz"),
        scan("las/32-1-472-150-76.laz"),
        scan("e57/pumpAVisualReferenceImage.e57"),
        scan("e57/testWithNormals.e57"),
        written.clone(),
    ] {
        let whole = io::read_cloud(&path).unwrap_or_else(|e| panic!("{e}"));
        let mut chunks = Vec::new();
        let info = io::read_chunks(&path, 100, &mut |c| {
            chunks.push(c);
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{e}"));
        let name = path.display();
        assert_eq!(info.records, whole.records, "{name}");
        assert_eq!(info.format, whole.format, "{name}");
        assert!(
            chunks
                .iter()
                .all(|c| !c.points.is_empty() && c.points.len() <= 100),
            "{name}"
        );
        let points: Vec<[f64; 3]> = chunks
            .iter()
            .flat_map(|c| {
                c.points
                    .iter()
                    .map(|p| [0, 1, 2].map(|a| c.origin[a] + f64::from(p[a])))
            })
            .collect();
        assert_eq!(points.len(), whole.cloud.len(), "{name}");
        for (i, p) in points.iter().enumerate() {
            let w = whole.cloud.world(i);
            assert!(
                (0..3).all(|a| (p[a] - w[a]).abs() < 1e-9),
                "{name} point {i}"
            );
        }
        assert_eq!(
            info.stations.len(),
            whole.cloud.sensor_origins.len(),
            "{name}"
        );
        for c in &chunks {
            if let Some(s) = c.station {
                let range = &whole.cloud.sensor_origins[s].points;
                assert!(!range.is_empty(), "{name}: a chunk of an empty station");
            }
        }
    }
}
