//! Read-speed figures for the scan readers against the readers users would
//! otherwise pick (run with `cargo bench --no-default-features --bench read_formats`).
//!
//! For each size (default 5 M and 50 M points; `READ_BENCH_SIZES=5` for millions
//! of your choice) the bench writes one simulated hall with machines as
//! * E57 with 4 posed scans (doubles, with intensity), scan2twin's own writer;
//! * LAS 1.2 point format 3 (georeferenced, 1 mm scale), the `las` crate;
//! * LAZ of the same points;
//! * binary PLY (float x y z, the hall's own frame), scan2twin's own writer;
//!
//! and prints, best of 3: scan2twin in-process (`io::read_cloud`), the whole
//! `scan2twin info FILE` process, and the peer in-process from the same run
//! (`benches/read_peers.py`: pye57 read + transform, laspy, laspy + lazrs,
//! Open3D), with the ratio peer / scan2twin (> 1 means scan2twin is faster).
//! A peer whose Python module is missing is reported as missing.
//!
//! Files go to a fresh folder under `target/` and are deleted at the end, unless
//! `READ_BENCH_DIR` names a folder: then they are kept and reused by later runs.
//! `SCAN2TWIN_BIN` times another `scan2twin` binary for the whole-process figure;
//! `READ_BENCH_FORMATS=las,laz` (of `e57`, `las`, `laz`, `ply`) times only those.
//!
//! `READ_BENCH_FORMATS` may also name the ascii kinds `ply_ascii`, `pcd_ascii`,
//! `pcd_binary` and `text` (x y z r g b intensity in each): for those the bench
//! prints, each from a fresh child process (this binary run as
//! `read_formats --probe chunks|whole FILE`), the time and the peak resident
//! set of `io::read_chunks` (default chunk) and of `io::read_cloud`, to show
//! that streaming keeps memory bounded by the chunk, not the file.
//!
//! A benchmark prints figures; it does not assert them.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use scan2twin::cloud::{PointCloud, SensorOrigin};
use scan2twin::io;
use scan2twin::rng::Rng;

const REPEATS: usize = 3;
const STATIONS: usize = 4;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() == 4 && args[1] == "--probe" {
        return probe(&args[2], Path::new(&args[3]));
    }
    let sizes_m: Vec<usize> = std::env::var("READ_BENCH_SIZES")
        .unwrap_or_else(|_| "5,50".into())
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    let keep = std::env::var_os("READ_BENCH_DIR").map(PathBuf::from);
    let dir = keep.clone().unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("target")
            .join(format!("read-bench-{}", std::process::id()))
    });
    std::fs::create_dir_all(&dir).unwrap();
    let bin = std::env::var_os("SCAN2TWIN_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_scan2twin")));
    println!(
        "files in {}, whole process: {}",
        dir.display(),
        bin.display()
    );
    println!(
        "\n| format | points | MB | scan2twin in-process s | scan2twin `info` s | peer | peer s | peer / in-process | peer / info |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let only = std::env::var("READ_BENCH_FORMATS").unwrap_or_default();
    let wants = |kind: &str| only.is_empty() || only.split(',').any(|f| f.trim() == kind);
    let ascii: Vec<&str> = ASCII_KINDS.into_iter().filter(|k| wants(k)).collect();
    let binary = ["e57", "las", "laz", "ply"].into_iter().any(wants);
    for millions in sizes_m {
        if !ascii.is_empty() {
            ascii_streaming::bench(&dir, millions, &ascii);
        }
        if !binary {
            continue;
        }
        let files = write_files(&dir, millions);
        for (kind, path) in files {
            if only.is_empty() || only.split(',').any(|f| f.trim() == kind.peer().0) {
                bench_one(kind, &path, &bin);
            }
        }
    }
    if keep.is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[path = "read_formats/ascii_streaming.rs"]
mod ascii_streaming;
use ascii_streaming::{probe, ASCII_KINDS};

#[derive(Clone, Copy)]
enum Kind {
    E57,
    Las,
    Laz,
    Ply,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::E57 => "E57, 4 posed scans",
            Kind::Las => "LAS 1.2 pdrf 3",
            Kind::Laz => "LAZ (same points)",
            Kind::Ply => "binary PLY",
        }
    }
    fn peer(self) -> (&'static str, &'static str) {
        match self {
            Kind::E57 => ("e57", "pye57 read+transform"),
            Kind::Las => ("las", "laspy"),
            Kind::Laz => ("laz", "laspy+lazrs"),
            Kind::Ply => ("ply", "Open3D"),
        }
    }
}

/// Writes (or, in a kept folder, reuses) the four files of one size.
fn write_files(dir: &Path, millions: usize) -> Vec<(Kind, PathBuf)> {
    let n = millions * 1_000_000;
    let path = |ext: &str| dir.join(format!("hall_{millions}m.{ext}"));
    let files = [
        (Kind::E57, path("e57")),
        (Kind::Las, path("las")),
        (Kind::Laz, path("laz")),
        (Kind::Ply, path("ply")),
    ];
    if files.iter().all(|(_, p)| p.exists()) {
        return files.to_vec();
    }
    let start = Instant::now();
    let cloud = posed_hall(n, 7);
    for (kind, p) in files.iter().filter(|(_, p)| !p.exists()) {
        let t = Instant::now();
        match kind {
            Kind::E57 => io::e57::write(p, &cloud).unwrap(),
            Kind::Las => write_las(p, &cloud, false),
            Kind::Laz => write_las(p, &cloud, true),
            // In the hall's own frame, so the PLY holds float x y z like most exports.
            Kind::Ply => {
                io::ply::write(p, &PointCloud::from_points([0.0; 3], cloud.points.clone())).unwrap()
            }
        }
        eprintln!(
            "wrote {} in {:.1} s",
            p.display(),
            t.elapsed().as_secs_f64()
        );
    }
    eprintln!(
        "{millions} M files ready in {:.1} s",
        start.elapsed().as_secs_f64()
    );
    files.to_vec()
}

fn bench_one(kind: Kind, path: &Path, bin: &Path) {
    let size_mb = std::fs::metadata(path)
        .map(|m| m.len() as f64 / 1e6)
        .unwrap_or(0.0);
    let mut points = 0;
    let ours = best_of(|| {
        points = match io::read_cloud(path) {
            Ok(f) => f.cloud.len(),
            Err(e) => {
                eprintln!("{}: {e}", path.display());
                0
            }
        };
    });
    let info = best_of(|| {
        let out = Command::new(bin).arg("info").arg(path).output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    });
    let (peer_arg, peer_name) = kind.peer();
    let (peer, peer_secs, by_ours, by_info) = match peer_secs(peer_arg, path) {
        Ok(secs) => (
            peer_name.to_string(),
            format!("{secs:.3}"),
            format!("{:.2}", secs / ours),
            format!("{:.2}", secs / info),
        ),
        Err(why) => (
            format!("{peer_name}: missing ({why})"),
            "–".into(),
            "–".into(),
            "–".into(),
        ),
    };
    println!(
        "| {} | {points} | {size_mb:.0} | {ours:.3} | {info:.3} | {peer} | {peer_secs} | {by_ours} | {by_info} |",
        kind.name()
    );
}

/// Best wall time of [`REPEATS`] runs, in seconds.
fn best_of<T>(mut f: impl FnMut() -> T) -> f64 {
    (0..REPEATS)
        .map(|_| {
            let start = Instant::now();
            std::hint::black_box(f());
            start.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn peer_secs(format: &str, path: &Path) -> Result<f64, String> {
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("benches/read_peers.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(format)
        .arg(path)
        .output()
        .map_err(|e| format!("cannot run python3: {e}"))?;
    if !out.status.success() {
        let why = String::from_utf8_lossy(&out.stderr);
        return Err(why
            .lines()
            .last()
            .unwrap_or("read_peers.py failed")
            .to_string());
    }
    let text = String::from_utf8_lossy(&out.stdout);
    text.split_whitespace()
        .next()
        .and_then(|s| s.parse::<f64>().ok())
        .ok_or_else(|| format!("unexpected output from read_peers.py: {text}"))
}

/// LAS 1.2 point format 3 (or its LAZ), georeferenced like a UTM survey: 1 mm
/// scale, offsets in the hundred thousands, intensity, colour and GPS time.
fn write_las(path: &Path, cloud: &PointCloud, compressed: bool) {
    let mut builder = las::Builder::from((1, 2));
    builder.point_format = las::point::Format::new(3).unwrap();
    builder.point_format.is_compressed = compressed;
    let t = |offset: f64| las::Transform {
        scale: 0.001,
        offset,
    };
    builder.transforms = las::Vector {
        x: t(512_000.0),
        y: t(5_403_000.0),
        z: t(0.0),
    };
    let header = builder.into_header().unwrap();
    let mut writer = las::Writer::from_path(path, header).unwrap();
    let mut rng = Rng::new(11);
    for (i, p) in cloud.points.iter().enumerate() {
        let grey = (rng.below(256) as u16) << 8;
        writer
            .write_point(las::Point {
                x: cloud.origin[0] + f64::from(p[0]),
                y: cloud.origin[1] + f64::from(p[1]),
                z: cloud.origin[2] + f64::from(p[2]),
                intensity: rng.below(4096) as u16,
                return_number: 1,
                number_of_returns: 1,
                gps_time: Some(i as f64 * 1e-6),
                color: Some(las::Color {
                    red: grey,
                    green: grey,
                    blue: grey,
                }),
                ..Default::default()
            })
            .unwrap();
    }
    writer.close().unwrap();
}

/// A hall scanned from [`STATIONS`] stations: each station's share of the points,
/// with a pose (a yaw and its position) so the E57 stores them in scanner frames.
fn posed_hall(n: usize, seed: u64) -> PointCloud {
    let mut cloud = simulated_hall(n, seed);
    cloud.origin = [512_300.0, 5_403_100.0, 200.0];
    cloud.intensity = Some((0..n).map(|i| (i % 4096) as f32).collect());
    let per_station = n.div_ceil(STATIONS);
    cloud.sensor_origins = (0..STATIONS)
        .map(|k| {
            let yaw = 0.4 + 1.3 * k as f64;
            let (s, c) = yaw.sin_cos();
            let position = [
                cloud.origin[0] + 6.0 + 6.0 * k as f64,
                cloud.origin[1] + 5.0 + 3.0 * (k % 2) as f64,
                cloud.origin[2] + 1.6,
            ];
            SensorOrigin {
                position,
                world_from_sensor: Some([
                    [c, -s, 0.0, position[0]],
                    [s, c, 0.0, position[1]],
                    [0.0, 0.0, 1.0, position[2]],
                    [0.0, 0.0, 0.0, 1.0],
                ]),
                points: (k * per_station).min(n)..((k + 1) * per_station).min(n),
            }
        })
        .collect();
    cloud
}

/// Points on the floor, walls and ceiling of a 30 × 20 × 7 m hall and on a
/// few box-shaped machines, with 3 mm range-like noise: the mix a terrestrial
/// scan of a factory has, so the file is not unrealistically compressible.
pub(crate) fn simulated_hall(n: usize, seed: u64) -> PointCloud {
    let machines: [([f64; 3], [f64; 3]); 4] = [
        ([4.0, 3.0, 0.0], [6.0, 1.2, 1.8]),
        ([14.0, 8.0, 0.0], [2.5, 2.5, 2.2]),
        ([20.0, 14.0, 0.0], [9.0, 1.0, 1.1]),
        ([8.0, 15.0, 0.0], [1.2, 0.8, 1.4]),
    ];
    let mut rng = Rng::new(seed);
    let points = (0..n)
        .map(|_| {
            let u = rng.uniform();
            let (a, b) = (rng.uniform(), rng.uniform());
            let p = if u < 0.45 {
                [a * 30.0, b * 20.0, 0.0]
            } else if u < 0.55 {
                [a * 30.0, b * 20.0, 7.0]
            } else if u < 0.75 {
                let x_wall = rng.uniform() < 0.5;
                if x_wall {
                    [
                        if rng.uniform() < 0.5 { 0.0 } else { 30.0 },
                        a * 20.0,
                        b * 7.0,
                    ]
                } else {
                    [
                        a * 30.0,
                        if rng.uniform() < 0.5 { 0.0 } else { 20.0 },
                        b * 7.0,
                    ]
                }
            } else {
                let (corner, size) = machines[rng.below(machines.len())];
                // A point on the top or one side of the box.
                match rng.below(3) {
                    0 => [corner[0] + a * size[0], corner[1] + b * size[1], size[2]],
                    1 => [corner[0] + a * size[0], corner[1], b * size[2]],
                    _ => [corner[0], corner[1] + a * size[1], b * size[2]],
                }
            };
            let noise = 0.003 * rng.gaussian();
            [
                (p[0] + noise) as f32,
                (p[1] + noise) as f32,
                (p[2] + noise) as f32,
            ]
        })
        .collect();
    PointCloud::from_points([0.0; 3], points)
}
