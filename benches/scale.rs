//! Scale benchmark: a 100 M-point hall through the real binary in bounded memory
//! (prints figures; `cargo bench --bench scale`, see the flags below).
//!
//! 1. A random 60 × 40 × 8 m hall with columns, 20 machines from every
//!    machine-like model of the sample data's models/, 10 stations; the angular step
//!    is set so the scan holds `--points` points (default 100 M, or
//!    `$SCAN2TWIN_SCALE_POINTS`). Written as PLY and as E57 (`--formats`).
//! 2. `scan2twin register SCAN --library L --out layout.json` (automatic first
//!    scan) as a child process under `/usr/bin/time -v`: peak RSS, wall time and
//!    the stage split the command prints (read, segmentation, registration).
//!    Every true machine is judged as the small-hall benchmarks judge it: the
//!    placement standing on it (footprint centres within 1 m) has the right model
//!    and ADD-S ≤ 2 cm.
//! 3. A rescan (`sim::rescan`: a large move, a turn, a creep, a removal, an
//!    arrival) through `register --initial layout.json`: RSS, time split, every
//!    true change found and no false one (`sim::score`).
//! 4. `--read-points N` (e.g. 500000000): a scan of N points generated station by
//!    station into a PLY written as it goes (the simulator never holds more than
//!    one station), then `scan2twin segment` on it under `/usr/bin/time -v`: the
//!    read and the downsampling (and segmentation) within the same memory.
//! 5. `--compare SEEDS`: small 30 × 20 m halls (8 machines, 4 stations at 0.2°),
//!    each scan processed as read (`Twin::process_cloud` on the full cloud) and
//!    as the ingest gives it (`ingest::ingest_cloud` first): the first layouts'
//!    models and poses, and both rescans' scores side by side.
//!
//! 6. `--segment-points N [--seeds S]`: segmentation time of a small hall's
//!    downsampled cloud scanned with N points (issue 14: 10 M input points ≤ 1 s),
//!    beside the full cloud's.
//!
//! The binary is `$SCAN2TWIN_BIN` (default `target/release/scan2twin`, else
//! `target/debug/scan2twin`; build it with `--no-default-features`). Scratch
//! files go to `$SCAN2TWIN_SCALE_DIR` (default the temp folder) and are removed
//! at the end unless `--keep`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use scan2twin::ingest::{ingest_cloud, IngestParams};
use scan2twin::layout::{diff, DiffParams, Layout, Pose, ScanRef};
use scan2twin::sim::eval::add_s;
use scan2twin::sim::scene::{Hall, Scene};
use scan2twin::sim::score::{score_rescan, IdMap};
use scan2twin::sim::{self, GroundTruth, RandomSceneParams, RescanParams};
use scan2twin::twin::{ScanInput, Twin, TwinParams};

mod common;
use common::{init_logging, samples_of, BenchLibrary};

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .cloned()
}

fn binary() -> PathBuf {
    if let Some(b) = std::env::var_os("SCAN2TWIN_BIN") {
        return PathBuf::from(b);
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target");
    let release = root.join("release/scan2twin");
    if release.exists() {
        release
    } else {
        root.join("debug/scan2twin")
    }
}

/// What `/usr/bin/time -v` and the command said.
#[derive(Debug, Default)]
struct Run {
    ok: bool,
    peak_rss_mb: f64,
    wall_secs: f64,
    /// The command's own summary line (stage split).
    summary: String,
}

fn run_measured(args: &[&str]) -> Run {
    let t = Instant::now();
    let out = Command::new("/usr/bin/time")
        .arg("-v")
        .arg(binary())
        .args(args)
        .env("NO_COLOR", "1")
        .output()
        .expect("run /usr/bin/time");
    let wall_secs = t.elapsed().as_secs_f64();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let peak_kb = stderr
        .lines()
        .find_map(|l| {
            l.trim()
                .strip_prefix("Maximum resident set size (kbytes):")
                .and_then(|v| v.trim().parse::<f64>().ok())
        })
        .unwrap_or(0.0);
    let summary = stderr
        .lines()
        .filter(|l| {
            l.contains("facilities; read") || l.contains("segmented") || l.contains("error")
        })
        .collect::<Vec<_>>()
        .join(" | ");
    if !out.status.success() {
        println!(
            "   command failed: {args:?}\n{}",
            stderr.lines().take(40).collect::<Vec<_>>().join("\n")
        );
    }
    Run {
        ok: out.status.success(),
        peak_rss_mb: peak_kb / 1024.0,
        wall_secs,
        summary,
    }
}

/// The big hall's scene, its step set for about `points` points.
fn big_scene(bench: &BenchLibrary, points: u64, seed: u64) -> Scene {
    let size = [60.0, 40.0, 8.0];
    let mut params = RandomSceneParams {
        hall: Hall {
            columns: Hall::grid_columns(size, [12.0, 10.0]),
            ..Hall::new(size)
        },
        machines: 20,
        stations: 10,
        ..Default::default()
    };
    params.scanner.max_range_m = 60.0;
    params.scanner.step_deg = 0.5;
    let mut scene = sim::random_scene(&bench.candidates, &params, seed).expect("scene");
    // Points grow as 1/step²: calibrate on a coarse scan.
    let probe = sim::simulate(&scene).expect("probe").cloud.len() as f64;
    scene.scanner.step_deg = 0.5 * (probe / points as f64).sqrt();
    println!(
        "hall 60 × 40 m, {} machines, {} stations, step {:.4}° for ~{} points ({} at 0.5°)",
        scene.objects.len(),
        scene.stations.len(),
        scene.scanner.step_deg,
        points,
        probe
    );
    scene
}

/// Per true machine: right model with ADD-S ≤ 2 cm under the placement standing on it.
fn judge_first(twin: &Twin, bench: &BenchLibrary, layout: &Layout, truth: &GroundTruth) -> usize {
    let centre = |p: &scan2twin::layout::Placement| twin.footprint_centre(p);
    let ids = IdMap::by_footprint(layout, truth, &centre, 1.0);
    let mut right = 0;
    for t in &truth.placements {
        let placed = ids
            .0
            .iter()
            .find(|(_, tf)| **tf == t.facility)
            .and_then(|(f, _)| layout.placements.iter().find(|p| &p.facility == f));
        let verdict = match placed {
            None => "not found".to_string(),
            Some(p) => {
                let add = samples_of(&bench.lib, &t.model).map(|s| {
                    add_s(
                        &s,
                        &Pose::from_rows(&t.world_from_model).0,
                        &Pose::from_rows(&p.world_from_model).0,
                    )
                });
                let ok = p.model == t.model && add.is_some_and(|a| a <= 0.02);
                right += usize::from(ok);
                format!(
                    "{} as {} ({:?}), ADD-S {} {}",
                    p.facility,
                    p.model,
                    p.status,
                    add.map_or("-".into(), |a| format!("{:.1} mm", a * 1000.0)),
                    if ok { "right" } else { "WRONG" }
                )
            }
        };
        println!("   {} {}: {verdict}", t.facility, t.model);
    }
    right
}

fn write_scan(path: &Path, scan: &sim::SimScan, gt: &GroundTruth) -> f64 {
    let t = Instant::now();
    sim::write_outputs(path, scan, gt, None).expect("write scan");
    t.elapsed().as_secs_f64()
}

fn file_mb(path: &Path) -> f64 {
    std::fs::metadata(path).map_or(0.0, |m| m.len() as f64 / 1e6)
}

fn big_hall(bench: &BenchLibrary, dir: &Path, points: u64, formats: &[String]) {
    let scene = big_scene(bench, points, 7);
    let twin = Twin::open(&bench.db, TwinParams::default()).expect("twin");
    let lib = bench.db.to_str().unwrap();
    let t = Instant::now();
    let scan = sim::simulate(&scene).expect("simulate");
    println!(
        "simulated {} points in {:.1} s",
        scan.cloud.len(),
        t.elapsed().as_secs_f64()
    );
    let gt = GroundTruth::of_scene(&scene, None);
    let mut files = Vec::new();
    for f in formats {
        let path = dir.join(format!("hall.{f}"));
        let secs = write_scan(&path, &scan, &gt);
        println!(
            "wrote {} ({:.0} MB) in {secs:.1} s",
            path.display(),
            file_mb(&path)
        );
        files.push(path);
    }
    drop(scan);
    let re = sim::rescan(
        &scene,
        &bench.candidates,
        17,
        &RescanParams {
            stations: Some(10),
            ..Default::default()
        },
    )
    .expect("rescan");
    for path in &files {
        let layout_path = dir.join("layout.json");
        let run = run_measured(&[
            "register",
            path.to_str().unwrap(),
            "--library",
            lib,
            "--out",
            layout_path.to_str().unwrap(),
        ]);
        println!(
            "FIRST {}: peak RSS {:.0} MB, wall {:.1} s; {}",
            path.display(),
            run.peak_rss_mb,
            run.wall_secs,
            run.summary
        );
        if !run.ok {
            continue;
        }
        let layout: Layout =
            serde_json::from_str(&std::fs::read_to_string(&layout_path).unwrap()).unwrap();
        let right = judge_first(&twin, bench, &layout, &gt);
        println!(
            "FIRST {}: {right}/{} machines right (model and ADD-S ≤ 2 cm), {} placements, scan.points {}",
            path.display(),
            gt.placements.len(),
            layout.placements.len(),
            layout.scan.points
        );
        // The rescan in the same format.
        let ext = path.extension().unwrap().to_str().unwrap();
        let re_path = dir.join(format!("rescan.{ext}"));
        let t = Instant::now();
        let re_scan = sim::simulate(&re.scene).expect("simulate rescan");
        let after = GroundTruth::of_scene(&re.scene, None);
        sim::write_outputs(&re_path, &re_scan, &after, Some(&re.changes)).expect("write");
        drop(re_scan);
        println!(
            "rescan simulated and written in {:.1} s ({:.0} MB)",
            t.elapsed().as_secs_f64(),
            file_mb(&re_path)
        );
        let layout2_path = dir.join("layout2.json");
        let run = run_measured(&[
            "register",
            re_path.to_str().unwrap(),
            "--library",
            lib,
            "--initial",
            layout_path.to_str().unwrap(),
            "--out",
            layout2_path.to_str().unwrap(),
        ]);
        println!(
            "RESCAN {}: peak RSS {:.0} MB, wall {:.1} s; {}",
            re_path.display(),
            run.peak_rss_mb,
            run.wall_secs,
            run.summary
        );
        if run.ok {
            let layout2: Layout =
                serde_json::from_str(&std::fs::read_to_string(&layout2_path).unwrap()).unwrap();
            let d = diff(&layout, &layout2, &DiffParams::default());
            let centre = |p: &scan2twin::layout::Placement| twin.footprint_centre(p);
            let ids = IdMap::by_footprint(&layout, &gt, &centre, 1.0);
            let score = score_rescan(
                &d,
                &layout2,
                &ids,
                &re.changes.changes,
                &after,
                &centre,
                0.5,
            );
            println!(
                "RESCAN {}: {} true changes, {} found, {} missed, {} false; {}",
                re_path.display(),
                re.changes.changes.len(),
                score.found.len(),
                score.missed.len(),
                score.false_changes.len(),
                if score.all_right() {
                    "every change right"
                } else {
                    "NOT all right"
                }
            );
            for c in &score.missed {
                println!("   missed {:?} {} {}", c.kind, c.facility, c.model);
            }
            for g in &score.false_changes {
                println!("   false {:?} {} {}", g.kind, g.facility, g.model);
            }
        }
        let _ = std::fs::remove_file(&re_path);
    }
}

/// A PLY of `points` points written station by station as the simulator makes them.
fn streamed_ply(bench: &BenchLibrary, dir: &Path, points: u64) -> PathBuf {
    let scene = big_scene(bench, points, 7);
    let path = dir.join("big.ply");
    let mut file =
        std::io::BufWriter::with_capacity(8 << 20, std::fs::File::create(&path).unwrap());
    // The vertex count is patched in at the end (fixed-width field).
    let n = scene.stations.len();
    let head = |count: u64| {
        format!(
            "ply\nformat binary_little_endian 1.0\nelement vertex {count:<20}\nproperty float x\nproperty float y\nproperty float z\n\
             element station {n}\nproperty double x\nproperty double y\nproperty double z\nproperty uint first\nproperty uint count\nend_header\n"
        )
    };
    file.write_all(head(0).as_bytes()).unwrap();
    let mut ranges = Vec::new();
    let mut total = 0u64;
    let t = Instant::now();
    for (k, s) in scene.stations.iter().enumerate() {
        let mut one = scene.clone();
        one.stations = vec![*s];
        one.seed = scene.seed + k as u64;
        let scan = sim::simulate(&one).expect("simulate station");
        for p in &scan.cloud.points {
            for v in p {
                file.write_all(&v.to_le_bytes()).unwrap();
            }
        }
        ranges.push((*s, total as u32, scan.cloud.len() as u32));
        total += scan.cloud.len() as u64;
        println!(
            "   station {k}: {} points ({:.0} s so far)",
            scan.cloud.len(),
            t.elapsed().as_secs_f64()
        );
    }
    for (s, first, count) in ranges {
        for v in s {
            file.write_all(&v.to_le_bytes()).unwrap();
        }
        file.write_all(&first.to_le_bytes()).unwrap();
        file.write_all(&count.to_le_bytes()).unwrap();
    }
    let mut file = file.into_inner().unwrap();
    use std::io::Seek;
    file.seek(std::io::SeekFrom::Start(0)).unwrap();
    file.write_all(head(total).as_bytes()).unwrap();
    file.sync_all().unwrap();
    println!(
        "wrote {} points ({:.0} MB) station by station in {:.0} s",
        total,
        file_mb(&path),
        t.elapsed().as_secs_f64()
    );
    path
}

fn read_only(bench: &BenchLibrary, dir: &Path, points: u64) {
    let path = streamed_ply(bench, dir, points);
    let regions = dir.join("regions.json");
    let run = run_measured(&[
        "-v",
        "segment",
        path.to_str().unwrap(),
        "--out",
        regions.to_str().unwrap(),
    ]);
    println!(
        "READ {}: read + downsample + segment: peak RSS {:.0} MB, wall {:.1} s; {}",
        path.display(),
        run.peak_rss_mb,
        run.wall_secs,
        run.summary
    );
    let _ = std::fs::remove_file(&path);
}

/// Small halls, full cloud vs ingested cloud, through the same twin.
fn compare(bench: &BenchLibrary, seeds: u64) {
    let twin = Twin::open(&bench.db, TwinParams::default()).expect("twin");
    let params = IngestParams::default();
    let scene_params = common::columned_hall();
    let (mut same_first, mut right) = (0, [0usize; 2]);
    for seed in 1..=seeds {
        let scene = sim::random_scene(&bench.candidates, &scene_params, 300 + seed).expect("scene");
        let scan = sim::simulate(&scene).expect("simulate");
        let gt = GroundTruth::of_scene(&scene, None);
        let t = Instant::now();
        let ingested = ingest_cloud(&scan.cloud, &params);
        let ingest_secs = t.elapsed().as_secs_f64();
        let run = |cloud, previous: Option<&Layout>| {
            twin.process_cloud(cloud, ScanRef::default(), &ScanInput::default(), previous)
                .expect("process")
        };
        let full = run(scan.cloud.clone(), None);
        let down = run(ingested.cloud.clone(), None);
        let (a, b) = (&full.layout, &down.layout);
        let mut worst = (0.0f64, 0.0f64);
        let mut models_same = a.placements.len() == b.placements.len();
        for p in &a.placements {
            match b.placements.iter().find(|q| q.facility == p.facility) {
                Some(q) => {
                    models_same &= q.model == p.model;
                    let (pa, pb) = (
                        Pose::from_rows(&p.world_from_model),
                        Pose::from_rows(&q.world_from_model),
                    );
                    worst.0 = worst.0.max(pa.translation_to(&pb));
                    worst.1 = worst.1.max(pa.rotation_to_deg(&pb));
                }
                None => models_same = false,
            }
        }
        same_first += usize::from(models_same);
        let right_full = judge_quiet(&twin, bench, a, &gt);
        let right_down = judge_quiet(&twin, bench, b, &gt);
        println!(
            "seed {seed}: {} points → {} voxels ({ingest_secs:.2} s); first scan: full {} s, ingested {} s; same models {models_same}, poses within {:.1} mm / {:.2}°; right full {right_full}/{n}, ingested {right_down}/{n}",
            scan.cloud.len(),
            ingested.cloud.len(),
            fmt(full.timings.total_secs),
            fmt(down.timings.total_secs),
            worst.0 * 1000.0,
            worst.1,
            n = gt.placements.len()
        );
        let Ok(re) = sim::rescan(
            &scene,
            &bench.candidates,
            400 + seed,
            &RescanParams::default(),
        ) else {
            continue;
        };
        let re_scan = sim::simulate(&re.scene).expect("simulate");
        let after = GroundTruth::of_scene(&re.scene, None);
        for (k, (first, cloud)) in [
            (&full, re_scan.cloud.clone()),
            (&down, ingest_cloud(&re_scan.cloud, &params).cloud),
        ]
        .into_iter()
        .enumerate()
        {
            let report = run(cloud, Some(&first.layout));
            let centre = |p: &scan2twin::layout::Placement| twin.footprint_centre(p);
            let ids = IdMap::by_footprint(&first.layout, &gt, &centre, 1.0);
            let d = report.diff.clone().unwrap_or_default();
            let score = score_rescan(
                &d,
                &report.layout,
                &ids,
                &re.changes.changes,
                &after,
                &centre,
                0.5,
            );
            right[k] += usize::from(score.all_right());
            println!(
                "   rescan {}: {} changes reported, {} missed, {} false, {} s{}",
                ["full", "ingested"][k],
                d.changes.len(),
                score.missed.len(),
                score.false_changes.len(),
                fmt(report.timings.total_secs),
                if score.all_right() {
                    ""
                } else {
                    "  ← not all right"
                }
            );
        }
    }
    println!(
        "COMPARE {seeds} seeds: first layouts with the same models {same_first}/{seeds}; rescans all right: full {}/{seeds}, ingested {}/{seeds}",
        right[0], right[1]
    );
}

/// Segmentation of the downsampled cloud of a small hall scanned with ~`points` points.
fn segment_speed(bench: &BenchLibrary, points: u64, seeds: u64) {
    use scan2twin::segment::{segment, SegmentParams};
    let size = [30.0, 20.0, 7.0];
    let mut scene_params = RandomSceneParams {
        hall: Hall {
            columns: Hall::grid_columns(size, [10.0, 10.0]),
            ..Hall::new(size)
        },
        machines: 8,
        ..Default::default()
    };
    scene_params.scanner.step_deg = 0.2 * (5.05e6 / points as f64).sqrt();
    for seed in 1..=seeds {
        let scene = sim::random_scene(&bench.candidates, &scene_params, 300 + seed).expect("scene");
        let scan = sim::simulate(&scene).expect("simulate");
        let t = Instant::now();
        let ingested = ingest_cloud(&scan.cloud, &IngestParams::default());
        let ingest_secs = t.elapsed().as_secs_f64();
        let params = SegmentParams::default();
        let _warm = segment(&ingested.cloud, &params);
        let t = Instant::now();
        let down = segment(&ingested.cloud, &params);
        let down_secs = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let full = segment(&scan.cloud, &params);
        let full_secs = t.elapsed().as_secs_f64();
        println!(
            "SEGMENT seed {seed}: {} points → {} voxels (in-memory ingest {ingest_secs:.2} s); segmentation of the voxels {down_secs:.2} s ({} regions), of the full cloud {full_secs:.2} s ({} regions)",
            scan.cloud.len(),
            ingested.cloud.len(),
            down.regions.len(),
            full.regions.len()
        );
    }
}

fn fmt(secs: f64) -> String {
    format!("{secs:.2}")
}

fn judge_quiet(twin: &Twin, bench: &BenchLibrary, layout: &Layout, truth: &GroundTruth) -> usize {
    let centre = |p: &scan2twin::layout::Placement| twin.footprint_centre(p);
    let ids = IdMap::by_footprint(layout, truth, &centre, 1.0);
    truth
        .placements
        .iter()
        .filter(|t| {
            ids.0
                .iter()
                .find(|(_, tf)| **tf == t.facility)
                .and_then(|(f, _)| layout.placements.iter().find(|p| &p.facility == f))
                .is_some_and(|p| {
                    p.model == t.model
                        && samples_of(&bench.lib, &t.model).is_some_and(|s| {
                            add_s(
                                &s,
                                &Pose::from_rows(&t.world_from_model).0,
                                &Pose::from_rows(&p.world_from_model).0,
                            ) <= 0.02
                        })
                })
        })
        .count()
}

fn main() {
    init_logging();
    let args: Vec<String> = std::env::args().collect();
    let bench = BenchLibrary::build("scale");
    println!(
        "library: {} models imported in {:.1} s; binary {}",
        bench.records.len(),
        bench.import_secs,
        binary().display()
    );
    let dir = std::env::var_os("SCAN2TWIN_SCALE_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| bench.dir.clone());
    std::fs::create_dir_all(&dir).unwrap();
    if let Some(n) = arg(&args, "--segment-points").and_then(|s| s.parse().ok()) {
        let seeds = arg(&args, "--seeds")
            .and_then(|s| s.parse().ok())
            .unwrap_or(2);
        segment_speed(&bench, n, seeds);
    } else if let Some(seeds) = arg(&args, "--compare").and_then(|s| s.parse().ok()) {
        compare(&bench, seeds);
    } else if let Some(n) = arg(&args, "--read-points").and_then(|s| s.parse().ok()) {
        read_only(&bench, &dir, n);
    } else {
        let points: u64 = arg(&args, "--points")
            .or_else(|| std::env::var("SCAN2TWIN_SCALE_POINTS").ok())
            .and_then(|s| s.parse().ok())
            .unwrap_or(100_000_000);
        let formats: Vec<String> = arg(&args, "--formats")
            .unwrap_or_else(|| "ply,e57".into())
            .split(',')
            .map(str::to_string)
            .collect();
        big_hall(&bench, &dir, points, &formats);
    }
    if !args.iter().any(|a| a == "--keep") {
        for f in [
            "hall.ply",
            "hall.e57",
            "layout.json",
            "layout2.json",
            "regions.json",
        ] {
            let _ = std::fs::remove_file(dir.join(f));
        }
        let _ = std::fs::remove_dir_all(&bench.dir);
    }
}
