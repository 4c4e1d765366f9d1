//! Registration benchmark (prints figures; run with `cargo bench --bench register`).
//!
//! 1. Accuracy: random simulated halls (8 machines, 3 mm noise, 4 stations at
//!    0.2°) drawn from a library of every machine-like model in the sample data's models/
//!    (the STL files, incl. look-alikes ShelfD/ShelfE and agv/warehouse_robot, and
//!    the two assembled KUKA arms; not the loose link parts), rough regions 5–30 cm
//!    too big on each side; a machine counts when it gets the right model with
//!    ADD-S ≤ 2 cm. Several seeds.
//! 2. Speed: the paper's workload, 4 regions around workcell_shelf-sized machines
//!    (≈ 4 × 2.5 × 2.9 m), 5 candidates each; cold (a new model bank over the
//!    library, whose preparations `library import` stored: the first
//!    registration after a start) and warm (the daemon's case: the bank stays prepared).
//! 3. The same speed scene through Open3D's pipeline (FPFH + RANSAC + point-to-plane
//!    ICP, lowest MSE wins: benches/open3d_pipeline.py, pip package open3d-cpu) on
//!    the same regions and candidates, if Open3D imports.
//!
//! Arguments: `--seeds N` (default 5), `--no-open3d`, `--speed-only`,
//! `--speed-runs N` (warm runs of the paper's workload, best kept; default 3),
//! `--params JSON` (registration settings as the config's `[register]`
//! section holds them, e.g. `'{"schedule": {"settled_fitness": 2}}'`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use scan2twin::cloud::PointCloud;
use scan2twin::layout::Pose;
use scan2twin::library::Library;
use scan2twin::register::pipeline::{register_regions, RegionInput, RegisterParams};
use scan2twin::sim::eval::{evaluate, rough_regions};
use scan2twin::sim::{self, Candidate, GroundTruth, RandomSceneParams};

mod common;
use common::{init_logging, samples_of, BenchLibrary};

fn main() {
    init_logging();
    let args: Vec<String> = std::env::args().collect();
    let seeds: u64 = common::arg(&args, "--seeds").unwrap_or(5);
    let run_open3d = !args.iter().any(|a| a == "--no-open3d");
    // `--params JSON`: registration settings as in the config's [register]
    // section (for trying schedules without a rebuild).
    let base: RegisterParams = args
        .iter()
        .position(|a| a == "--params")
        .and_then(|i| args.get(i + 1))
        .map(|j| serde_json::from_str(j).expect("--params: RegisterParams as JSON"))
        .unwrap_or_default();
    let skip_accuracy = args.iter().any(|a| a == "--speed-only");
    let speed_runs: usize = common::arg(&args, "--speed-runs").unwrap_or(3);
    let bench = BenchLibrary::build("register");
    let (dir, db, lib, records, candidates, failed) = (
        &bench.dir,
        &bench.db,
        &bench.lib,
        &bench.records,
        &bench.candidates,
        bench.failed,
    );
    println!(
        "library: {} models imported in {:.1} s ({failed} failed), registration preparations stored in {:.1} s",
        records.len(),
        bench.import_secs,
        bench.prepare_secs
    );

    // 1. Accuracy over seeds.
    let (mut total, mut correct) = (0usize, 0usize);
    let mut register_secs = 0.0;
    for seed in (1..=seeds).filter(|_| !skip_accuracy) {
        let params = RandomSceneParams {
            machines: 8,
            ..Default::default()
        };
        let scene = sim::random_scene(candidates, &params, seed).expect("scene");
        let scan = sim::simulate(&scene).expect("simulate");
        let gt = GroundTruth::of_scene(&scene, Some(&scan));
        let regions = rough_regions(&gt.placements, [0.05, 0.30], seed);
        let bank =
            scan2twin::twin::bank_from_library(Library::open(db).expect("library")).expect("bank");
        let t = Instant::now();
        let out = register_regions(
            &scan.cloud,
            &regions,
            &bank,
            &RegisterParams { seed, ..base },
        );
        let secs = t.elapsed().as_secs_f64();
        register_secs += secs;
        let ev = evaluate(&out, &gt.placements, 0.02, |m| samples_of(lib, m));
        total += ev.machines.len();
        correct += ev.correct;
        println!("seed {seed}: {}/{} right model with ADD-S ≤ 2 cm, {} points, registration {:.2} s (cold bank)", ev.correct, ev.machines.len(), scan.cloud.len(), secs);
        for ((m, o), r) in ev
            .machines
            .iter()
            .zip(&out)
            .zip(&regions)
            .filter(|((m, _), _)| !m.correct)
        {
            if let Some(dump) = args
                .iter()
                .position(|a| a == "--dump")
                .and_then(|i| args.get(i + 1))
            {
                let (lo, hi) = (r.bounds.min, r.bounds.max);
                let pts: Vec<[f32; 3]> = scan
                    .cloud
                    .points
                    .iter()
                    .copied()
                    .filter(|p| (0..3).all(|k| (p[k] as f64) >= lo[k] && (p[k] as f64) <= hi[k]))
                    .collect();
                let file = Path::new(dump).join(format!("seed{seed}_{}.ply", m.facility));
                let _ = scan2twin::io::ply::write(&file, &PointCloud::from_points([0.0; 3], pts));
                println!("   dumped {}", file.display());
            }
            let seen: Vec<String> = o
                .candidates
                .iter()
                .map(|c| format!("{} f{:.2} c{:.2}", c.model, c.fit.fitness, c.fit.coverage))
                .collect();
            println!(
                "   miss {} true {} chose {:?} ADD-S {:?}; observed {:.2?} m, {} points; candidates {:?}",
                m.facility,
                m.true_model,
                m.chosen_model,
                m.add_s_m.map(|a| (a * 1000.0).round() / 1000.0),
                o.box_extent_m,
                o.points,
                seen
            );
        }
    }
    println!(
        "ACCURACY: {correct}/{total} = {:.1} % right model with ADD-S ≤ 2 cm over {seeds} seeds; mean registration {:.2} s per 8-machine hall",
        100.0 * correct as f64 / total.max(1) as f64,
        register_secs / seeds as f64
    );

    // 2. Speed: the paper's workload.
    let big: Vec<Candidate> = candidates
        .iter()
        .filter(|c| c.name == "workcell_shelf")
        .cloned()
        .collect();
    let params = RandomSceneParams {
        machines: 4,
        ..Default::default()
    };
    let scene = sim::random_scene(&big, &params, 7).expect("speed scene");
    let scan = sim::simulate(&scene).expect("simulate");
    let gt = GroundTruth::of_scene(&scene, Some(&scan));
    let regions = rough_regions(&gt.placements, [0.05, 0.30], 7);
    let bank =
        scan2twin::twin::bank_from_library(Library::open(db).expect("library")).expect("bank");
    // The paper registers 5 candidates per region; the library has one model of
    // this size, so the size filter is opened until the 5 closest sizes pass.
    let rp = RegisterParams {
        candidates: scan2twin::register::candidates::CandidateParams {
            tolerance: 0.99,
            top_k: 5,
            ..base.candidates
        },
        ..base
    };
    let (t, cpu) = (Instant::now(), cpu_secs());
    let cold = register_regions(&scan.cloud, &regions, &bank, &rp);
    let (cold_secs, cold_cpu) = (t.elapsed().as_secs_f64(), cpu_secs() - cpu);
    let (mut warm_secs, mut warm_cpu) = (f64::INFINITY, f64::INFINITY);
    let mut warm = cold.clone();
    for _ in 0..speed_runs.max(1) {
        let (t, cpu) = (Instant::now(), cpu_secs());
        warm = register_regions(&scan.cloud, &regions, &bank, &rp);
        warm_secs = warm_secs.min(t.elapsed().as_secs_f64());
        warm_cpu = warm_cpu.min(cpu_secs() - cpu);
    }
    let t = Instant::now();
    let images = scan2twin::cloud::range_images::RangeImages::build(
        &scan.cloud,
        scan2twin::cloud::range_images::DEFAULT_BIN_DEG,
    );
    let images_secs = t.elapsed().as_secs_f64();
    drop(images);
    let sum = |f: &dyn Fn(&scan2twin::register::pipeline::StageSecs) -> f64| -> f64 {
        warm.iter().map(|o| f(&o.stage_secs)).sum()
    };
    let own: f64 = warm.iter().map(|o| o.seconds).sum();
    println!(
        "SPEED split (warm, last run; stages summed over the 4 regions, which run 2 at a time): the scan's range images {images_secs:.3} s; regions {own:.3} s = crop {:.3} + preselection {:.3} + region pyramid {:.3} + models {:.3} + coarse {:.3} + fine {:.3}",
        own - sum(&|s| s.preselect + s.region + s.models + s.coarse + s.fine),
        sum(&|s| s.preselect),
        sum(&|s| s.region),
        sum(&|s| s.models),
        sum(&|s| s.coarse),
        sum(&|s| s.fine),
    );
    let ev = evaluate(&warm, &gt.placements, 0.02, |m| samples_of(lib, m));
    let cands: usize = warm.iter().map(|o| o.considered.len()).sum();
    let prep = bank.preparation_counts();
    println!(
        "SPEED: 4 regions, {cands} candidates in all: cold {cold_secs:.3} s, warm {warm_secs:.3} s (best of {speed_runs}); CPU time cold {cold_cpu:.3} s, warm {warm_cpu:.3} s; {}/{} right with ADD-S ≤ 2 cm; cold bank: {} models read from the library's stored preparations, {} built",
        ev.correct,
        ev.machines.len(),
        prep.loaded,
        prep.computed
    );

    // 3. Open3D on the same regions and candidates.
    if run_open3d {
        match open3d_job(dir, &scan.cloud, &regions, &warm, lib) {
            Ok(job) => run_open3d_job(&job, &gt.placements, lib, warm_secs, ev.correct),
            Err(e) => println!("OPEN3D: skipped ({e})"),
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// User + system CPU time of this process so far (s): on a shared machine it
/// says what a run costs when the wall time also holds other programs' turns.
fn cpu_secs() -> f64 {
    // SAFETY: getrusage only writes the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) } != 0 {
        return f64::NAN;
    }
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

/// Writes the scan, every candidate's samples and the job file for open3d_pipeline.py.
fn open3d_job(
    dir: &Path,
    cloud: &PointCloud,
    regions: &[RegionInput],
    outcomes: &[scan2twin::register::pipeline::RegionOutcome],
    lib: &Library,
) -> Result<PathBuf, String> {
    let scan = dir.join("speed.ply");
    scan2twin::io::ply::write(&scan, cloud).map_err(|e| e.to_string())?;
    let mut job_regions = Vec::new();
    for (r, o) in regions.iter().zip(outcomes) {
        let mut cands = Vec::new();
        for c in &o.candidates {
            let file = dir.join(format!("{}.samples.ply", c.model));
            if !file.exists() {
                let pts = samples_of(lib, &c.model).ok_or("no samples")?;
                scan2twin::io::ply::write(&file, &PointCloud::from_points([0.0; 3], pts))
                    .map_err(|e| e.to_string())?;
            }
            cands.push(serde_json::json!({"model": c.model, "samples": file}));
        }
        job_regions.push(serde_json::json!({"id": r.id, "min": r.bounds.min, "max": r.bounds.max, "candidates": cands}));
    }
    let job = dir.join("job.json");
    let text =
        serde_json::json!({"scan": scan, "voxel_m": 0.05, "seed": 1, "regions": job_regions})
            .to_string();
    std::fs::write(&job, text).map_err(|e| e.to_string())?;
    Ok(job)
}

fn run_open3d_job(
    job: &Path,
    truth: &[scan2twin::sim::truth::TruePlacement],
    lib: &Library,
    ours_secs: f64,
    ours_correct: usize,
) {
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("benches/open3d_pipeline.py");
    let out = match Command::new("python3").arg(&script).arg(job).output() {
        Ok(o) if o.status.success() => o,
        Ok(o) => {
            println!(
                "OPEN3D: skipped (python3 failed: {})",
                String::from_utf8_lossy(&o.stderr)
                    .lines()
                    .last()
                    .unwrap_or("")
            );
            return;
        }
        Err(e) => {
            println!("OPEN3D: skipped ({e})");
            return;
        }
    };
    // Open3D prints its own warnings on stdout; the result is the last line.
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text
        .lines()
        .rev()
        .find(|l| l.trim_start().starts_with('{'))
        .unwrap_or("");
    let Ok(v) = serde_json::from_str::<serde_json::Value>(last) else {
        println!("OPEN3D: skipped (unreadable output)");
        return;
    };
    let secs = v["seconds"].as_f64().unwrap_or(f64::NAN);
    let mut correct = 0;
    for (r, t) in v["regions"]
        .as_array()
        .cloned()
        .unwrap_or_default()
        .iter()
        .zip(truth)
    {
        let model = r["model"].as_str().unwrap_or("");
        let Some(rows) = r["world_from_model"].as_array() else {
            continue;
        };
        let mut m = [[0.0; 4]; 4];
        for (i, row) in rows.iter().enumerate().take(4) {
            for (j, x) in row
                .as_array()
                .cloned()
                .unwrap_or_default()
                .iter()
                .enumerate()
                .take(4)
            {
                m[i][j] = x.as_f64().unwrap_or(0.0);
            }
        }
        if model == t.model {
            let s = samples_of(lib, model).unwrap_or_default();
            let a = scan2twin::sim::eval::add_s(
                &s,
                &Pose::from_rows(&t.world_from_model).0,
                &Pose::from_rows(&m).0,
            );
            if a <= 0.02 {
                correct += 1;
            }
        }
    }
    println!(
        "OPEN3D: same 4 regions and candidates: {secs:.2} s, {correct}/{} right with ADD-S ≤ 2 cm; scan2twin warm {ours_secs:.3} s ({ours_correct} right): {:.1}× faster",
        truth.len(),
        secs / ours_secs
    );
}
