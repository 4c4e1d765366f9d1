//! Read-speed figures for the scan readers (run with `cargo bench --bench read_formats`).
//!
//! 1. Writes a 5-million-point binary PLY (float x y z) of a simulated hall
//!    with machines, with scan2twin's own writer, and times `ply::read`, best of 3.
//! 2. Times Open3D's `read_point_cloud` on the same file through
//!    `benches/open3d_read.py` (pip package `open3d-cpu`), when it is installed,
//!    and prints the ratio (the target is ≥ 3× faster).
//! 3. Times `io::read_cloud` on the largest LAZ file in the shared data.
//!
//! A benchmark prints figures; it does not assert them.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use scan2twin::cloud::PointCloud;
use scan2twin::io;
use scan2twin::rng::Rng;

const BENCH_POINTS: usize = 5_000_000;
const REPEATS: usize = 3;

fn main() {
    let dir = std::env::temp_dir().join(format!("scan2twin-bench-{}", std::process::id()));
    if let Err(e) = std::fs::create_dir_all(&dir) {
        eprintln!("cannot create {}: {e}", dir.display());
        return;
    }
    let ply_path = dir.join("hall_5m.ply");
    bench_ply(&ply_path);
    bench_laz();
    let _ = std::fs::remove_dir_all(&dir);
}

fn bench_ply(path: &Path) {
    let cloud = simulated_hall(BENCH_POINTS, 7);
    let start = Instant::now();
    if let Err(e) = io::ply::write(path, &cloud) {
        eprintln!("writing the benchmark PLY failed: {e}");
        return;
    }
    let size_mb = std::fs::metadata(path)
        .map(|m| m.len() as f64 / 1e6)
        .unwrap_or(0.0);
    println!(
        "PLY binary_little_endian, float xyz: {BENCH_POINTS} points, {size_mb:.1} MB, written in {:.3} s",
        start.elapsed().as_secs_f64()
    );

    let raw_secs = best_of(|| std::fs::read(path).map(|b| b.len()).unwrap_or(0));
    println!("  std::fs::read (raw bytes)     {raw_secs:.4} s");
    let mut read_points = 0;
    let ours_secs = best_of(|| {
        read_points = io::ply::read(path).map(|p| p.file.cloud.len()).unwrap_or(0);
    });
    println!(
        "  scan2twin ply::read           {ours_secs:.4} s  ({:.1} M points/s, {read_points} points)",
        BENCH_POINTS as f64 / ours_secs / 1e6
    );
    match open3d_secs(path) {
        Ok(secs) => println!(
            "  open3d read_point_cloud       {secs:.4} s  ({:.1} M points/s)\n  speed-up over Open3D          {:.2}×",
            BENCH_POINTS as f64 / secs / 1e6,
            secs / ours_secs
        ),
        Err(why) => println!("  open3d read_point_cloud       skipped: {why}"),
    }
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

fn open3d_secs(path: &Path) -> Result<f64, String> {
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("benches/open3d_read.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(path)
        .output()
        .map_err(|e| format!("cannot run python3: {e}"))?;
    if !out.status.success() {
        let why = String::from_utf8_lossy(&out.stderr);
        return Err(format!(
            "{} (install with `pip install open3d-cpu`)",
            why.lines().last().unwrap_or("open3d_read.py failed")
        ));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    text.split_whitespace()
        .next()
        .and_then(|s| s.parse::<f64>().ok())
        .ok_or_else(|| format!("unexpected output from open3d_read.py: {text}"))
}

fn bench_laz() {
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/scans/las");
    let Some(path) = largest_laz(&data) else {
        println!("LAZ: no .laz file under {}", data.display());
        return;
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    // The file is small: read it many times per run so the timer sees milliseconds.
    const READS_PER_RUN: usize = 50;
    let mut result = Ok(0);
    let secs = best_of(|| {
        for _ in 0..READS_PER_RUN {
            result = io::read_cloud(&path).map(|f| f.cloud.len());
        }
    });
    match result {
        Ok(points) => println!(
            "LAZ {name}: {points} points, {:.2} ms per read ({:.1} M points/s, best of {REPEATS} × {READS_PER_RUN} reads)",
            secs / READS_PER_RUN as f64 * 1e3,
            (points * READS_PER_RUN) as f64 / secs / 1e6
        ),
        Err(e) if e.to_string().contains("not built yet") => println!("LAZ {name}: skipped, {e}"),
        Err(e) => println!("LAZ {name}: read failed: {e}"),
    }
}

fn largest_laz(dir: &Path) -> Option<PathBuf> {
    std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok())
        .filter(|e| {
            e.path()
                .extension()
                .is_some_and(|x| x.eq_ignore_ascii_case("laz"))
        })
        .max_by_key(|e| e.metadata().map(|m| m.len()).unwrap_or(0))
        .map(|e| e.path())
}

/// Points on the floor, walls and ceiling of a 30 × 20 × 7 m hall and on a
/// few box-shaped machines, with 3 mm range-like noise: the mix a terrestrial
/// scan of a factory has, so the file is not unrealistically compressible.
fn simulated_hall(n: usize, seed: u64) -> PointCloud {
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
