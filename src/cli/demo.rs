//! `scan2twin demo [--out DIR] [--models DIR]`: the whole job a newcomer runs first.
//!
//! Builds a model library (machine models the crate generates itself, or the
//! files under `--models`), simulates a factory hall and a rescan of it with
//! known changes, registers both scans automatically (segmentation, candidate
//! models, registration), diffs the two layouts and prints a short report with
//! the files it wrote.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};

use scan2twin::io::read_cloud;
use scan2twin::layout::{diff, DiffParams, Layout, ScanRef};
use scan2twin::library::{import::sha256_file, shape::read_shape, ImportSettings, Library};
use scan2twin::mesh::{parametric, stl_write::write_stl, ModelShape};
use scan2twin::register::bank::ModelBank;
use scan2twin::register::layout::to_layout;
use scan2twin::register::pipeline::{register_segmented, RegisterParams};
use scan2twin::segment::{segment, RegionsFile, SegmentParams};
use scan2twin::sim::{self, Candidate, GroundTruth, RandomSceneParams, RescanParams};
use scan2twin::track::{track, TrackParams};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Where to write everything (default: <data dir>/demo, i.e. var/demo).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Use the models in this folder instead of the generated ones.
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Machines in the hall.
    #[arg(long, default_value_t = 8)]
    pub machines: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    std::fs::write(path, serde_json::to_string_pretty(value)? + "\n")
        .with_context(|| format!("writing {}", path.display()))
}

/// Segments and registers one scan file; returns the layout and timings (read, segment, register).
fn register_file(
    scan_path: &Path,
    bank: &ModelBank,
    extents: &[[f64; 3]],
    regions_out: &Path,
) -> Result<(Layout, [f64; 3])> {
    let t = Instant::now();
    let scan = read_cloud(scan_path)?;
    let read_secs = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let seg = segment(&scan.cloud, &SegmentParams::default());
    let segment_secs = t.elapsed().as_secs_f64();
    write_json(
        regions_out,
        &RegionsFile {
            regions: seg.regions.clone(),
        },
    )?;
    let t = Instant::now();
    let outcomes = register_segmented(&scan.cloud, &seg, bank, &RegisterParams::default());
    let register_secs = t.elapsed().as_secs_f64();
    let scan_ref = ScanRef {
        file: scan_path.display().to_string(),
        points: scan.cloud.len() as u64,
        sha256: sha256_file(scan_path)?,
    };
    Ok((
        to_layout(&outcomes, |i| extents[i], scan_ref),
        [read_secs, segment_secs, register_secs],
    ))
}

pub fn run(args: &Args, settings: &scan2twin::config::Settings) -> Result<()> {
    let started = Instant::now();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| settings.data_dir.join("demo"));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let out = std::fs::canonicalize(&out).unwrap_or(out);

    // 1. The model library.
    let models_dir = match &args.models {
        Some(dir) => dir.clone(),
        None => {
            let dir = out.join("models");
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            for m in parametric::catalogue() {
                write_stl(&dir.join(format!("{}.stl", m.name)), &m.mesh)?;
            }
            dir
        }
    };
    let lib_path = out.join("library.sqlite");
    let mut lib = Library::open(&lib_path)?;
    let imported = lib.import(
        std::slice::from_ref(&models_dir),
        &ImportSettings::default(),
        |_| {},
    );
    for o in &imported {
        if let Err(e) = &o.result {
            eprintln!("warning: {e}");
        }
    }
    let records = lib.list()?;
    let mut candidates = Vec::new();
    for r in &records {
        if let ModelShape::Mesh(mesh) = read_shape(r)? {
            candidates.push(Candidate::new(r.name.clone(), mesh));
        }
    }
    let library_secs = started.elapsed().as_secs_f64();

    // 2. A hall and a rescan of it.
    let params = RandomSceneParams {
        machines: args.machines,
        library: lib_path.display().to_string(),
        ..Default::default()
    };
    let scene =
        sim::random_scene(&candidates, &params, args.seed).context("drawing the demo hall")?;
    let scan1 = out.join("scan1.ply");
    let sim1 = sim::simulate(&scene)?;
    sim::write_outputs(
        &scan1,
        &sim1,
        &GroundTruth::of_scene(&scene, Some(&sim1)),
        None,
    )?;
    let rescan = sim::rescan(&scene, &candidates, args.seed + 1, &RescanParams::default())
        .context("generating the rescan")?;
    let scan2 = out.join("scan2.ply");
    let sim2 = sim::simulate(&rescan.scene)?;
    sim::write_outputs(
        &scan2,
        &sim2,
        &GroundTruth::of_scene(&rescan.scene, Some(&sim2)),
        Some(&rescan.changes),
    )?;
    let simulate_secs = started.elapsed().as_secs_f64() - library_secs;

    // 3. Both scans registered automatically, then diffed.
    let extents: Vec<[f64; 3]> = records
        .iter()
        .map(|r| [r.length_m, r.width_m, r.height_m])
        .collect();
    let bank = ModelBank::from_library(lib)?;
    let (layout1, t1) = register_file(&scan1, &bank, &extents, &out.join("scan1.regions.json"))?;
    // The rescan is tracked: known facilities re-registered from their last poses.
    let t = Instant::now();
    let cloud2 = read_cloud(&scan2)?.cloud;
    let read2 = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let mut tracked = track(&cloud2, &layout1, &bank, &TrackParams::default());
    tracked.layout.scan = ScanRef {
        file: scan2.display().to_string(),
        points: cloud2.len() as u64,
        sha256: sha256_file(&scan2)?,
    };
    let layout2 = tracked.layout;
    let t2 = [
        read2,
        tracked.timings.segment_secs,
        t.elapsed().as_secs_f64() - tracked.timings.segment_secs,
    ];
    write_json(&out.join("scan1.layout.json"), &layout1)?;
    write_json(&out.join("scan2.layout.json"), &layout2)?;
    let d = diff(&layout1, &layout2, &DiffParams::default());
    write_json(&out.join("diff.json"), &d)?;

    // 4. The report.
    println!("scan2twin demo — everything is in {}", out.display());
    println!(
        "library: {} models in {}",
        records.len(),
        lib_path.display()
    );
    println!(
        "hall: {} machines, scan 1: {} points, scan 2 (rescan from other stations): {} points",
        scene.objects.len(),
        sim1.cloud.len(),
        sim2.cloud.len()
    );
    for (name, layout, t) in [("scan 1", &layout1, t1), ("scan 2", &layout2, t2)] {
        println!(
            "{name}: {} facilities found (read {:.2} s, segment {:.2} s, register {:.2} s)",
            layout.placements.len(),
            t[0],
            t[1],
            t[2]
        );
        for p in &layout.placements {
            println!(
                "  {} {:<16} {:<12} at ({:7.2}, {:7.2}) m, yaw {:7.1}°, fitness {:.2}, coverage {:.2}",
                p.facility,
                p.model,
                format!("{:?}", p.status).to_lowercase(),
                p.position_mm[0] / 1000.0,
                p.position_mm[1] / 1000.0,
                p.yaw_deg,
                p.fitness,
                p.coverage
            );
        }
    }
    println!("changes found ({}):", d.changes.len());
    for c in &d.changes {
        let motion = match (c.translation_m, c.rotation_deg) {
            (Some(t), Some(r)) => format!(" by {t:.2} m, {r:.1}°"),
            _ => String::new(),
        };
        println!("  {:?} {} {}{}", c.kind, c.facility, c.model, motion);
    }
    println!(
        "true changes ({}, the simulator's own facility ids):",
        rescan.changes.changes.len()
    );
    for c in &rescan.changes.changes {
        println!("  {:?} {} {}", c.kind, c.facility, c.model);
    }
    println!(
        "timings: library {library_secs:.2} s, simulation {simulate_secs:.2} s, total {:.2} s",
        started.elapsed().as_secs_f64()
    );
    println!("files: models/ library.sqlite scan1.ply scan2.ply *.gt.json scan2.changes.json *.regions.json *.layout.json diff.json");
    Ok(())
}
