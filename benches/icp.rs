//! GICP on the small_gicp pair (tests/data/scans/small_gicp): best-of-N wall
//! time of the whole pipeline (voxel grid, KD-trees, covariances, GICP) on a
//! rayon pool of 1 and of 2 threads, its error against `T_target_source.txt`,
//! and, in the same run, the same figures for the `small_gicp` Python package
//! (`pip install small-gicp`) when it is installed.
//!
//! Run: `CARGO_TARGET_DIR=/work/target cargo bench --bench icp`

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::time::Instant;

use nalgebra::Isometry3;
use scan2twin::cloud::kdtree::KdTree;
use scan2twin::cloud::normals::{self, NormalParams};
use scan2twin::cloud::voxel::{self, VoxelParams};
use scan2twin::cloud::PointCloud;
use scan2twin::layout::Pose;
use scan2twin::register::icp::{self, pose_error, IcpParams, Stage};
use scan2twin::register::prepared::PreparedCloud;
use scan2twin::register::{pairwise, PairwiseParams};

const RUNS: usize = 7;

/// `$SCAN2TWIN_BENCH_DATA`, else `../shared/data` beside the clone when it is there,
/// else the repository's `tests/data` (which holds the pair).
fn data_dir() -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    if let Some(dir) = std::env::var_os("SCAN2TWIN_BENCH_DATA") {
        return PathBuf::from(dir);
    }
    let shared = root.join("../shared/data");
    if shared.is_dir() {
        shared
    } else {
        root.join("tests/data")
    }
}

/// The crate's reader; until it reads PLY, a minimal stand-in for this pair's
/// binary little-endian PLY with float properties only (bench-only, not a reader).
fn load(path: &Path) -> PointCloud {
    if let Ok(file) = scan2twin::io::read_cloud(path) {
        return file.cloud;
    }
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .expect("PLY header")
        + 11;
    let header = String::from_utf8_lossy(&bytes[..end]);
    assert!(
        header.contains("binary_little_endian"),
        "stand-in reads binary LE only"
    );
    let mut count = 0usize;
    let mut props = 0usize;
    for line in header.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            ["element", "vertex", n] => count = n.parse().expect("vertex count"),
            ["property", "float", _] => props += 1,
            _ => {}
        }
    }
    let f = |i: usize| {
        f32::from_le_bytes(
            bytes[end + 4 * i..end + 4 * i + 4]
                .try_into()
                .expect("4 bytes"),
        )
    };
    let points = (0..count)
        .map(|k| [f(k * props), f(k * props + 1), f(k * props + 2)])
        .collect();
    PointCloud::from_points([0.0; 3], points)
}

fn read_truth(path: &Path) -> Isometry3<f64> {
    let text = std::fs::read_to_string(path).expect("truth file");
    let v: Vec<f64> = text
        .split_whitespace()
        .map(|s| s.parse().expect("number"))
        .collect();
    let rows: [[f64; 4]; 4] = std::array::from_fn(|r| std::array::from_fn(|c| v[r * 4 + c]));
    Pose::parse_rows(&rows).expect("a rigid transform").0
}

fn run(
    name: &str,
    source: &PointCloud,
    target: &PointCloud,
    truth: &Isometry3<f64>,
    params: &PairwiseParams,
) {
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        let mut best_ms = f64::INFINITY;
        let mut last = None;
        for _ in 0..RUNS {
            let t0 = Instant::now();
            let r = pool
                .install(|| pairwise(source, target, params))
                .expect("pairwise");
            best_ms = best_ms.min(t0.elapsed().as_secs_f64() * 1e3);
            last = Some(r);
        }
        let r = last.expect("ran");
        let (deg, m) = pose_error(&r.target_from_source, truth);
        println!(
            "scan2twin {name:<28} threads {threads}: {best_ms:7.1} ms  error {:.2} cm {:.3}° (source points moved {:.2} cm RMS)  iterations {} rmse {:.3} m fitness {:.3}",
            m * 100.0,
            deg,
            displacement_m(source, &r.target_from_source, truth) * 100.0,
            r.fine.iterations,
            r.fine.rmse_m,
            r.fine.fitness
        );
    }
}

/// RMS distance between the source points placed by `found` and by `truth`:
/// one figure for translation and rotation together, as the scan sees them.
fn displacement_m(source: &PointCloud, found: &Isometry3<f64>, truth: &Isometry3<f64>) -> f64 {
    let d = truth.inverse() * found;
    let sq: f64 = source
        .points
        .iter()
        .map(|p| {
            let o = source.origin;
            let q =
                nalgebra::Point3::new(p[0] as f64 + o[0], p[1] as f64 + o[1], p[2] as f64 + o[2]);
            (d * q - q).norm_squared()
        })
        .sum();
    (sq / source.len().max(1) as f64).sqrt()
}

/// Where one single-threaded run of the default pipeline spends its time:
/// best of `RUNS` per stage (voxel grid, KD-tree, normals, GICP), both clouds.
fn stages(source: &PointCloud, target: &PointCloud) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let vp = VoxelParams::new(0.25);
    let best = |f: &(dyn Fn() + Sync)| {
        (0..RUNS)
            .map(|_| {
                let t0 = Instant::now();
                pool.install(f);
                t0.elapsed().as_secs_f64() * 1e3
            })
            .fold(f64::INFINITY, f64::min)
    };
    let voxel_ms = best(&|| {
        voxel::downsample(&source.points, None, &vp);
        voxel::downsample(&target.points, None, &vp);
    });
    let (s, t) = (
        voxel::downsample(&source.points, None, &vp).points,
        voxel::downsample(&target.points, None, &vp).points,
    );
    let tree_ms = best(&|| {
        KdTree::build(&s);
        KdTree::build(&t);
    });
    let (st, tt) = (KdTree::build(&s), KdTree::build(&t));
    let normal_ms = best(&|| {
        normals::estimate(&s, &st, &NormalParams::default());
        normals::estimate(&t, &tt, &NormalParams::default());
    });
    let prep = scan2twin::register::prepared::PrepareParams {
        voxel_m: 0.25,
        ..Default::default()
    };
    let (sp, tp) = (
        PreparedCloud::new(&source.points, None, &prep),
        PreparedCloud::new(&target.points, None, &prep),
    );
    let icp_params = IcpParams {
        max_distance_m: 1.0,
        ..PairwiseParams::default().icp
    };
    let icp_ms = best(&|| {
        icp::align(&sp, &tp, &Isometry3::identity(), &icp_params);
    });
    println!(
        "scan2twin stages, threads 1 (both clouds): voxel grid {voxel_ms:.1} ms, KD-trees {tree_ms:.1} ms, normals {normal_ms:.1} ms, GICP {icp_ms:.1} ms ({} / {} points)",
        sp.len(),
        tp.len()
    );
}

const PYTHON: &str = r#"
import sys, time, numpy as np
import small_gicp
def load(p):
    b = open(p, 'rb').read()
    end = b.index(b'end_header\n') + 11
    h = b[:end].decode('latin1').split('\n')
    n = int([l for l in h if l.startswith('element vertex')][0].split()[2])
    k = sum(1 for l in h if l.startswith('property float'))
    return np.frombuffer(b[end:end + 4 * n * k], dtype='<f4').reshape(n, k)[:, :3].astype(np.float64)
src, tgt = load(sys.argv[1]), load(sys.argv[2])
truth = np.loadtxt(sys.argv[3])
for threads in (1, 2):
    best, res = 1e9, None
    for _ in range(int(sys.argv[4])):
        t0 = time.perf_counter()
        res = small_gicp.align(tgt, src, downsampling_resolution=0.25, max_correspondence_distance=1.0, num_threads=threads)
        best = min(best, time.perf_counter() - t0)
    T = res.T_target_source
    d = np.linalg.inv(truth) @ T
    ang = np.degrees(np.arccos(np.clip((np.trace(d[:3, :3]) - 1) / 2, -1, 1)))
    moved = np.sqrt(np.mean(np.sum((src @ d[:3, :3].T + d[:3, 3] - src) ** 2, axis=1)))
    print(f"small_gicp (python) 0.25 m / 1.0 m         threads {threads}: {best*1e3:7.1f} ms  error {np.linalg.norm(T[:3,3]-truth[:3,3])*100:.2f} cm {ang:.3f}° (source points moved {moved*100:.2f} cm RMS)  iterations {res.iterations}")
"#;

fn main() {
    let dir = data_dir().join("scans/small_gicp");
    if !dir.join("source.ply").is_file() {
        eprintln!(
            "{}: no source.ply; set SCAN2TWIN_BENCH_DATA to a folder laid out like tests/data",
            dir.display()
        );
        std::process::exit(2);
    }
    let (source, target) = (load(&dir.join("source.ply")), load(&dir.join("target.ply")));
    let truth = read_truth(&dir.join("T_target_source.txt"));
    println!(
        "small_gicp pair: {} source, {} target points; best of {RUNS}",
        source.len(),
        target.len()
    );

    stages(&source, &target);
    run(
        "GICP 0.25 m / 1.0 m (default)",
        &source,
        &target,
        &truth,
        &PairwiseParams::default(),
    );
    let two = PairwiseParams {
        stages: vec![
            Stage {
                voxel_m: 0.25,
                max_distance_m: 1.0,
            },
            Stage {
                voxel_m: 0.1,
                max_distance_m: 0.25,
            },
        ],
        ..Default::default()
    };
    run("GICP 0.25 → 0.1 m", &source, &target, &truth, &two);

    let out = std::process::Command::new("python3")
        .arg("-c")
        .arg(PYTHON)
        .arg(dir.join("source.ply"))
        .arg(dir.join("target.ply"))
        .arg(dir.join("T_target_source.txt"))
        .arg(RUNS.to_string())
        .output();
    match out {
        Ok(o) if o.status.success() => print!("{}", String::from_utf8_lossy(&o.stdout)),
        Ok(o) => println!(
            "small_gicp (python) not run: {}",
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
        ),
        Err(e) => println!("small_gicp (python) not run: {e}"),
    }
}
