//! The streaming ingest (issue 14, item 1): it gives the voxels that
//! downsampling the whole cloud gives, tells its progress, names the file of a
//! cut or corrupt scan, and a small hall's rescan through the real binary still
//! gives the right layout.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::cli::bin_in;

use std::collections::BTreeMap;
use std::process::Command;
use std::sync::{Arc, Mutex};

use scan2twin::cloud::voxel::{downsample, VoxelParams};
use scan2twin::cloud::{PointCloud, SensorOrigin};
use scan2twin::ingest::{ingest, IngestParams, ProgressObserver, ReadProgress};
use scan2twin::io;
use scan2twin::rng::Rng;

/// A cloud of `n` points on a few planes and blobs, in `stations` station ranges.
fn random_cloud(seed: u64, n: usize, stations: usize) -> PointCloud {
    let mut rng = Rng::new(seed);
    let points: Vec<[f32; 3]> = (0..n)
        .map(|i| match i % 3 {
            0 => [rng.range(0.0, 3.0) as f32, rng.range(0.0, 2.0) as f32, 0.0],
            1 => [rng.range(0.0, 3.0) as f32, 0.0, rng.range(0.0, 2.0) as f32],
            _ => [
                (1.0 + 0.2 * rng.gaussian()) as f32,
                (1.0 + 0.2 * rng.gaussian()) as f32,
                (0.5 + 0.2 * rng.gaussian()) as f32,
            ],
        })
        .collect();
    let per = n / stations.max(1);
    let sensor_origins = (0..stations)
        .map(|s| SensorOrigin {
            position: [s as f64, 1.0, 1.5],
            world_from_sensor: None,
            points: s * per..if s + 1 == stations { n } else { (s + 1) * per },
        })
        .collect();
    PointCloud {
        origin: [0.0; 3],
        points,
        sensor_origins,
        ..Default::default()
    }
}

/// Centroid (rounded to 0.1 µm) → count, of the whole-cloud downsampling.
fn whole_cloud_voxels(points: &[[f32; 3]], voxel_m: f32) -> BTreeMap<[i64; 3], u32> {
    let d = downsample(points, None, &VoxelParams::new(voxel_m));
    let mut counts: BTreeMap<[i64; 3], u32> = BTreeMap::new();
    let inv = 1.0 / voxel_m as f64;
    let mut by_cell: BTreeMap<[i64; 3], u32> = BTreeMap::new();
    for p in points {
        let cell = [0, 1, 2].map(|a| (p[a] as f64 * inv + 0.5).floor() as i64);
        *by_cell.entry(cell).or_default() += 1;
    }
    for c in &d.points {
        let cell = [0, 1, 2].map(|a| (c[a] as f64 * inv + 0.5).floor() as i64);
        counts.insert(key(c), by_cell[&cell]);
    }
    counts
}

fn key(c: &[f32; 3]) -> [i64; 3] {
    c.map(|v| (v as f64 * 1e7).round() as i64)
}

#[test]
fn the_ingest_gives_the_voxels_of_downsampling_the_whole_cloud() {
    let dir = tempfile::tempdir().unwrap();
    for seed in 1..=4u64 {
        let cloud = random_cloud(seed, 20_000 + 7_919 * seed as usize, 1 + seed as usize % 3);
        for ext in ["ply", "e57"] {
            let path = dir.path().join(format!("c{seed}.{ext}"));
            match ext {
                "ply" => io::ply::write(&path, &cloud).unwrap(),
                _ => io::e57::write(&path, &cloud).unwrap(),
            }
            let whole = io::read_cloud(&path).unwrap().cloud;
            for (voxel_m, chunk_points) in [(0.05, 0), (0.02, 1_000), (0.1, 333)] {
                let params = IngestParams {
                    voxel_m,
                    chunk_points,
                    near_stray_m: 0.0,
                    ..Default::default()
                };
                let got = ingest(&path, &params, None).unwrap();
                assert_eq!(got.points_read, whole.len() as u64, "{ext} seed {seed}");
                let want = whole_cloud_voxels(&whole.points, voxel_m as f32);
                let have: BTreeMap<[i64; 3], u32> = got
                    .cloud
                    .points
                    .iter()
                    .zip(&got.counts)
                    .map(|(c, &n)| (key(c), n))
                    .collect();
                assert_eq!(have.len(), got.cloud.len(), "voxels are distinct");
                assert_eq!(
                    have, want,
                    "{ext} seed {seed} voxel {voxel_m} chunk {chunk_points}"
                );
                assert_eq!(
                    got.counts.iter().map(|&c| c as u64).sum::<u64>(),
                    got.points_read
                );
                // Every station keeps one range, in order, covering the cloud.
                let ranges: Vec<_> = got
                    .cloud
                    .sensor_origins
                    .iter()
                    .map(|s| s.points.clone())
                    .collect();
                assert_eq!(ranges.len(), cloud.sensor_origins.len());
                assert_eq!(ranges.first().map(|r| r.start), Some(0));
                assert_eq!(ranges.last().map(|r| r.end), Some(got.cloud.len()));
                assert!(ranges.windows(2).all(|w| w[0].end == w[1].start));
            }
        }
    }
}

#[test]
fn progress_is_told_to_the_observer_and_logged_per_ten_percent() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = random_cloud(9, 50_000, 2);
    let path = dir.path().join("p.ply");
    io::ply::write(&path, &cloud).unwrap();
    let seen: Arc<Mutex<Vec<ReadProgress>>> = Arc::default();
    let sink = seen.clone();
    let observer = ProgressObserver::new(move |p| sink.lock().unwrap().push(*p));
    let log = Arc::new(Mutex::new(Vec::<u8>::new()));
    let writer = log.clone();
    let subscriber = tracing_subscriber::fmt()
        .with_writer(move || LogWriter(writer.clone()))
        .with_ansi(false)
        .with_max_level(tracing::Level::INFO)
        .finish();
    let params = IngestParams {
        chunk_points: 2_000,
        ..Default::default()
    };
    let got = tracing::subscriber::with_default(subscriber, || {
        ingest(&path, &params, Some(&observer)).unwrap()
    });
    let seen = seen.lock().unwrap();
    assert!(seen.len() >= 10, "{} calls", seen.len());
    assert!(seen
        .windows(2)
        .all(|w| w[0].points_read <= w[1].points_read));
    let last = seen.last().unwrap();
    assert!(last.done);
    assert_eq!(last.points_read, 50_000);
    assert_eq!(last.points_expected, Some(50_000));
    assert_eq!(last.voxels, got.cloud.len() as u64);
    let log = String::from_utf8(log.lock().unwrap().clone()).unwrap();
    for percent in (10..=100).step_by(10) {
        assert!(
            log.contains(&format!("percent={percent} ")),
            "{percent} % missing in\n{log}"
        );
    }
}

#[derive(Clone)]
struct LogWriter(Arc<Mutex<Vec<u8>>>);

impl std::io::Write for LogWriter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[test]
fn a_cut_or_corrupt_scan_gives_an_error_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = random_cloud(3, 30_000, 2);
    for ext in ["ply", "e57"] {
        let path = dir.path().join(format!("whole.{ext}"));
        match ext {
            "ply" => io::ply::write(&path, &cloud).unwrap(),
            _ => io::e57::write(&path, &cloud).unwrap(),
        }
        let bytes = std::fs::read(&path).unwrap();
        let cut = dir.path().join(format!("cut.{ext}"));
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
        let e = ingest(&cut, &IngestParams::default(), None).unwrap_err();
        let text = e.to_string();
        assert!(text.contains(&cut.display().to_string()), "{text}");
        let mut garbled = bytes.clone();
        for b in &mut garbled[..64.min(bytes.len())] {
            *b = b'#';
        }
        let bad = dir.path().join(format!("bad.{ext}"));
        std::fs::write(&bad, &garbled).unwrap();
        let e = ingest(&bad, &IngestParams::default(), None).unwrap_err();
        assert!(e.to_string().contains(&bad.display().to_string()), "{e}");
        // The real binary: exit 3, the file named.
        let o = Command::new(env!("CARGO_BIN_EXE_scan2twin"))
            .arg("segment")
            .arg(&cut)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(3), "{err}");
        assert!(err.contains("cut."), "{err}");
    }
}

fn ok(c: &mut Command) -> String {
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn scene(table_x: f64) -> serde_json::Value {
    serde_json::json!({
        "library": "lib.sqlite", "hall_m": [12, 10, 4],
        "placements": [
            {"model": "agv", "world_from_model": [[1,0,0,3],[0,1,0,3],[0,0,1,0],[0,0,0,1]]},
            {"model": "kit_tray_table", "world_from_model": [[1,0,0,table_x],[0,1,0,6.5],[0,0,1,0],[0,0,0,1]]}
        ],
        "stations": [[6, 5, 1.6], [2.5, 7.5, 1.6]], "step_deg": 0.3, "range_noise_m": 0.003, "max_range_m": 30, "seed": 3
    })
}

#[test]
fn a_small_halls_rescan_through_the_binary_gives_the_right_layout() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    ok(bin_in(root)
        .args(["library", "import", "--db", "lib.sqlite"])
        .arg(common::data("models/ariac/agv.stl"))
        .arg(common::data("models/ariac/kit_tray_table.stl")));
    std::fs::write(root.join("a.json"), scene(8.0).to_string()).unwrap();
    std::fs::write(root.join("b.json"), scene(9.5).to_string()).unwrap();
    ok(bin_in(root).args(["simulate", "a.json", "--out", "a.ply"]));
    ok(bin_in(root).args(["simulate", "b.json", "--out", "b.e57"]));
    let summary = ok(bin_in(root).args([
        "register",
        "a.ply",
        "--library",
        "lib.sqlite",
        "--out",
        "a.layout.json",
    ]));
    assert!(summary.contains("voxels"), "{summary}");
    ok(bin_in(root).args([
        "register",
        "b.e57",
        "--library",
        "lib.sqlite",
        "--initial",
        "a.layout.json",
        "--out",
        "b.layout.json",
    ]));
    let read = |p: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(root.join(p)).unwrap()).unwrap()
    };
    let (a, b) = (read("a.layout.json"), read("b.layout.json"));
    // The layout states the file's point count, not the voxels'.
    let file_points = io::read_cloud(&root.join("a.ply")).unwrap().cloud.len() as u64;
    assert_eq!(a["scan"]["points"].as_u64(), Some(file_points));
    let model_at = |l: &serde_json::Value, model: &str| -> [f64; 2] {
        let p = l["placements"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["model"] == model)
            .unwrap_or_else(|| panic!("no {model} in {l}"));
        let m = &p["position_mm"];
        [
            m[0].as_f64().unwrap() / 1000.0,
            m[1].as_f64().unwrap() / 1000.0,
        ]
    };
    for (l, x) in [(&a, 8.0), (&b, 9.5)] {
        assert_eq!(l["placements"].as_array().unwrap().len(), 2, "{l}");
        let agv = model_at(l, "agv");
        let table = model_at(l, "kit_tray_table");
        assert!(
            (agv[0] - 3.0).abs() < 0.03 && (agv[1] - 3.0).abs() < 0.03,
            "{agv:?}"
        );
        assert!(
            (table[0] - x).abs() < 0.03 && (table[1] - 6.5).abs() < 0.03,
            "{table:?}"
        );
    }
    let diff = String::from_utf8(
        bin_in(root)
            .args(["diff", "a.layout.json", "b.layout.json", "--json"])
            .output()
            .unwrap()
            .stdout,
    )
    .unwrap();
    let diff: serde_json::Value = serde_json::from_str(&diff).unwrap();
    let changes = diff["changes"].as_array().unwrap();
    assert_eq!(changes.len(), 1, "{diff}");
    assert_eq!(changes[0]["kind"], "moved");
    assert_eq!(changes[0]["model"], "kit_tray_table");
}
