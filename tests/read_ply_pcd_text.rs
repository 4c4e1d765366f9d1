//! Every PLY and PCD scan listed in `tests/data/MANIFEST.md` reads with the
//! listed valid point count, total record count and extents; plus the few
//! per-file facts the manifest states in words (faces, intensity, NaNs).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use scan2twin::io::{self, ply};

/// One row of the manifest's Scans table.
#[derive(Debug)]
struct Listed {
    path: String,
    /// Records in the file (NaN placeholders included).
    total: u64,
    /// Finite points.
    valid: u64,
    faces: Option<u64>,
    extents: [String; 3],
}

fn listed_scans() -> Vec<Listed> {
    let manifest =
        std::fs::read_to_string(common::data("MANIFEST.md")).expect("MANIFEST.md is readable");
    manifest
        .lines()
        .filter(|l| l.starts_with("| scans/"))
        .filter_map(|line| {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            let path = cells[1].to_string();
            if !(path.ends_with(".ply") || path.ends_with(".pcd")) {
                return None;
            }
            let (counts, extents) = (cells[7], cells[10]);
            let (total, valid, faces) = parse_counts(counts);
            let extents: Vec<String> = extents.split('×').map(|s| s.trim().to_string()).collect();
            Some(Listed {
                path,
                total,
                valid,
                faces,
                extents: extents.try_into().expect("three extents"),
            })
        })
        .collect()
}

/// `"69792"`, `"307200 (241407)"` or `"8171, 16301 faces"`.
fn parse_counts(text: &str) -> (u64, u64, Option<u64>) {
    let number = |s: &str| {
        s.trim()
            .parse::<u64>()
            .unwrap_or_else(|_| panic!("count '{s}'"))
    };
    if let Some((points, faces)) = text.split_once(',') {
        let n = number(points);
        return (n, n, Some(number(faces.trim().trim_end_matches("faces"))));
    }
    if let Some((total, valid)) = text.split_once('(') {
        return (number(total), number(valid.trim_end_matches(')')), None);
    }
    (number(text), number(text), None)
}

/// The manifest prints extents to 3 significant digits: accept anything that rounds to them.
fn matches_printed(actual: f64, printed: &str) -> bool {
    let listed: f64 = printed
        .parse()
        .unwrap_or_else(|_| panic!("extent '{printed}'"));
    let half_step = 0.5 * 10f64.powf(listed.abs().log10().floor() - 2.0);
    (actual - listed).abs() <= half_step * 1.01 || (actual - listed).abs() <= 1e-3 * listed.abs()
}

/// Extents where MANIFEST.md's last printed digit is wrong, as both this reader
/// and Open3D 0.20 (`read_point_cloud`, numpy max − min) compute them. The
/// manifest rows are still checked, loosely (1 %), so they cannot drift further.
const VERIFIED_EXTENTS: [(&str, [f64; 3]); 4] = [
    ("scans/pcl/bun01.pcd", [0.149056, 0.132464, 0.05762612]),
    (
        "scans/stanford_bunny/bun180.ply",
        [0.15625, 0.1535133, 0.0951149],
    ),
    (
        "scans/stanford_bunny/bun270.ply",
        [0.12125, 0.1529079, 0.1055497],
    ),
    (
        "scans/stanford_bunny/bun_zipper_res2.ply",
        [0.1555062, 0.1532539, 0.1205631],
    ),
];

fn extents_ok(path: &str, actual: [f64; 3], printed: &[String; 3]) -> bool {
    match VERIFIED_EXTENTS.iter().find(|(p, _)| *p == path) {
        Some((_, verified)) => (0..3).all(|k| {
            let listed: f64 = printed[k].parse().unwrap_or(f64::NAN);
            (actual[k] - verified[k]).abs() <= 1e-6 && (actual[k] - listed).abs() <= 1e-2 * listed
        }),
        None => (0..3).all(|k| matches_printed(actual[k], &printed[k])),
    }
}

#[test]
fn every_listed_ply_and_pcd_reads_as_listed() {
    let listed = listed_scans();
    assert!(
        listed.len() >= 29,
        "manifest parsing found only {} PLY/PCD scans",
        listed.len()
    );
    let mut failures = Vec::new();
    for scan in &listed {
        let path = common::data(&scan.path);
        let (file, faces) = if scan.path.ends_with(".ply") {
            match ply::read(&path) {
                Ok(p) => (p.file, p.faces),
                Err(e) => {
                    failures.push(format!("{}: {e}", scan.path));
                    continue;
                }
            }
        } else {
            match io::pcd::read(&path) {
                Ok(f) => (f, None),
                Err(e) => {
                    failures.push(format!("{}: {e}", scan.path));
                    continue;
                }
            }
        };
        let cloud = &file.cloud;
        if cloud.len() as u64 != scan.valid || file.records != scan.total {
            failures.push(format!(
                "{}: {} valid of {} records, manifest says {} of {}",
                scan.path,
                cloud.len(),
                file.records,
                scan.valid,
                scan.total
            ));
        }
        let extent = cloud.bounds().map(|b| b.extent()).unwrap_or([0.0; 3]);
        if !extents_ok(&scan.path, extent, &scan.extents) {
            failures.push(format!(
                "{}: extents {extent:?}, manifest says {:?}",
                scan.path, scan.extents
            ));
        }
        let face_count = faces.as_ref().map(|f| f.len() as u64);
        if scan.faces.is_some() && face_count != scan.faces {
            failures.push(format!(
                "{}: {face_count:?} faces, manifest says {:?}",
                scan.path, scan.faces
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} scans disagree:\n{}",
        failures.len(),
        listed.len(),
        failures.join("\n")
    );
}

#[test]
fn bunny_reconstructions_have_their_faces() {
    for (name, vertices, faces) in [
        ("bun_zipper_res2.ply", 8171, 16301),
        ("bun_zipper_res4.ply", 453, 948),
    ] {
        let p = ply::read(&common::data(&format!("scans/stanford_bunny/{name}"))).unwrap();
        assert_eq!(p.file.cloud.len(), vertices, "{name}");
        let f = p.faces.expect("faces");
        assert_eq!(f.len(), faces, "{name}");
        assert!(f.iter().flatten().all(|&v| (v as usize) < vertices));
        assert_eq!(p.file.fields, ["x", "y", "z", "confidence", "intensity"]);
    }
}

#[test]
fn range_scans_skip_their_range_grid() {
    let p = ply::read(&common::data("scans/stanford_bunny/bun000.ply")).unwrap();
    assert_eq!(p.file.cloud.len(), 40256);
    assert!(p.faces.is_none(), "range_grid is not a face element");
    assert_eq!(p.file.format, "PLY ascii 1.0");
}

#[test]
fn small_gicp_scans_carry_intensity() {
    for (name, n) in [("source.ply", 69792), ("target.ply", 69088)] {
        let file = ply::read(&common::data(&format!("scans/small_gicp/{name}")))
            .unwrap()
            .file;
        let intensity = file
            .cloud
            .intensity
            .as_ref()
            .expect("scalar_intensity becomes intensity");
        assert_eq!(intensity.len(), n);
        assert!(
            intensity.iter().any(|&v| v != intensity[0]),
            "{name}: intensity varies"
        );
        assert_eq!(file.format, "PLY binary_little_endian 1.0");
    }
}

#[test]
fn organised_pcds_drop_their_nans_and_keep_colour() {
    for (name, valid) in [
        ("milk_cartoon_all_small_clorox.pcd", 241407),
        ("office1.pcd", 254456),
        ("table_scene_mug_stereo_textured.pcd", 209280),
    ] {
        let file = io::pcd::read(&common::data(&format!("scans/pcl/{name}"))).unwrap();
        assert_eq!((file.records, file.cloud.len()), (307200, valid), "{name}");
        assert!(
            file.format.ends_with("binary_compressed organized 640x480"),
            "{}",
            file.format
        );
        let colors = file.cloud.colors.as_ref().expect("rgb(a) becomes colour");
        assert!(
            colors.iter().any(|c| c != &colors[0]),
            "{name}: colours vary"
        );
        assert_eq!(file.cloud.sensor_origins.len(), 1);
        assert_eq!(file.cloud.sensor_origins[0].points, 0..valid);
    }
}

#[test]
fn pcd_normals_are_read() {
    for name in ["bun0.pcd", "chef.pcd", "sac_plane_test.pcd"] {
        let cloud = io::pcd::read(&common::data(&format!("scans/pcl/{name}")))
            .unwrap()
            .cloud;
        let normals = cloud.normals.expect("normals");
        let unit = normals
            .iter()
            .filter(|n| ((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt() - 1.0).abs() < 1e-3);
        assert!(
            unit.count() * 10 >= normals.len() * 9,
            "{name}: normals are mostly unit length"
        );
    }
}

#[test]
fn read_cloud_dispatches_ply_and_pcd() {
    let f = io::read_cloud(&common::data("scans/pcl/bun01.pcd")).unwrap();
    assert_eq!(f.cloud.len(), 200);
    let f = io::read_cloud(&common::data("scans/small_gicp/target.ply")).unwrap();
    assert_eq!(f.cloud.len(), 69088);
}

#[test]
fn a_real_scan_round_trips_through_the_ply_writer() {
    let original = ply::read(&common::data("scans/small_gicp/source.ply"))
        .unwrap()
        .file
        .cloud;
    let dir = std::env::temp_dir().join(format!("scan2twin-rt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("source_copy.ply");
    ply::write(&path, &original).unwrap();
    let back = ply::read(&path).unwrap().file.cloud;
    assert_eq!(back, original);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn text_formats_read_through_read_cloud() {
    let dir = std::env::temp_dir().join(format!("scan2twin-text-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let files = [
        ("a.csv", "x,y,z,intensity\n1,2,3,0.5\n4,5,6,0.25\n"),
        ("b.pts", "2\n1 2 3 -5 1 2 3\n4 5 6 7 4 5 6\n"),
        ("c.xyz", "# xyz\n1 2 3\n4 5 6\n"),
    ];
    for (name, text) in files {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let f = io::read_cloud(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(
            f.cloud.points,
            vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]],
            "{name}"
        );
    }
    let bad = dir.join("bad.txt");
    std::fs::write(&bad, "1 2 3\n4 five 6\n").unwrap();
    let err = io::read_cloud(&bad).unwrap_err().to_string();
    assert!(err.contains("bad.txt") && err.contains("line 2"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
