//! `scan2twin demo [--out DIR] [--models DIR]`: the whole job a newcomer runs first.
//!
//! Builds a model library (machine models the crate generates itself, or the
//! files under `--models`), simulates a factory hall and a rescan of it with
//! known changes, registers both scans automatically (segmentation, candidate
//! models, registration), diffs the two layouts and prints a short report with
//! the files it wrote — and scores itself: every true change found or missed,
//! every false one.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};

use scan2twin::layout::{Diff, Layout};
use scan2twin::library::{shape::read_shape, ImportSettings, Library};
use scan2twin::mesh::{parametric, stl_write::write_stl, ModelShape};
use scan2twin::segment::RegionsFile;
use scan2twin::sim::score::{score_rescan, IdMap};
use scan2twin::sim::{self, Candidate, GroundTruth, RandomSceneParams, RescanParams};
use scan2twin::twin::{ScanReport, Twin};
use scan2twin::viz::Viz;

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
    /// Seed of the generated hall, its models and the rescan: the same seed gives the same demo.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub seed: u64,
    /// Where to write the Rerun recording of both scans (default: <out>/demo.rrd
    /// when built with Rerun support).
    #[arg(long, value_name = "FILE.rrd")]
    pub rerun: Option<PathBuf>,
}

fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    std::fs::write(path, serde_json::to_string_pretty(value)? + "\n")
        .with_context(|| format!("writing {}", path.display()))
}

/// The demo's model library at `lib_path`: the files under `models`, or the
/// machine models the crate generates (written as STL under `out/models`).
/// Returns the library's meshes, for the simulator.
pub fn build_library(lib_path: &Path, out: &Path, models: Option<&Path>) -> Result<Vec<Candidate>> {
    let models_dir = match models {
        Some(dir) => dir.to_path_buf(),
        None => {
            let dir = out.join("models");
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            for m in parametric::catalogue() {
                write_stl(&dir.join(format!("{}.stl", m.name)), &m.mesh)?;
            }
            dir
        }
    };
    let mut lib = Library::open(lib_path)?;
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
    let mut candidates = Vec::new();
    for r in &lib.list()? {
        if let ModelShape::Mesh(mesh) = read_shape(r)? {
            candidates.push(Candidate::new(r.name.clone(), mesh));
        }
    }
    Ok(candidates)
}

/// The demo's two scans: a random hall and a rescan of it with known changes.
pub struct DemoScans {
    pub scan1: PathBuf,
    pub scan2: PathBuf,
    pub machines: usize,
    pub points: [usize; 2],
    pub true_changes: Vec<scan2twin::sim::truth::TrueChange>,
    /// The ground truth of each scan.
    pub truth: [GroundTruth; 2],
}

/// Simulates the demo hall (`out/scan1.ply`) and its rescan (`out/scan2.ply`).
pub fn simulate_pair(
    out: &Path,
    lib_path: &Path,
    candidates: &[Candidate],
    machines: usize,
    seed: u64,
) -> Result<DemoScans> {
    let params = RandomSceneParams {
        machines,
        library: lib_path.display().to_string(),
        ..Default::default()
    };
    let scene = sim::random_scene(candidates, &params, seed).context("drawing the demo hall")?;
    let scan1 = out.join("scan1.ply");
    let sim1 = sim::simulate(&scene)?;
    let truth1 = GroundTruth::of_scene(&scene, Some(&sim1));
    sim::write_outputs(&scan1, &sim1, &truth1, None)?;
    let rescan = sim::rescan(&scene, candidates, seed + 1, &RescanParams::default())
        .context("generating the rescan")?;
    let scan2 = out.join("scan2.ply");
    let sim2 = sim::simulate(&rescan.scene)?;
    let truth2 = GroundTruth::of_scene(&rescan.scene, Some(&sim2));
    sim::write_outputs(&scan2, &sim2, &truth2, Some(&rescan.changes))?;
    Ok(DemoScans {
        scan1,
        scan2,
        machines: scene.objects.len(),
        points: [sim1.cloud.len(), sim2.cloud.len()],
        true_changes: rescan.changes.changes,
        truth: [truth1, truth2],
    })
}

pub fn run(args: &Args, settings: &scan2twin::config::Settings) -> Result<()> {
    let started = Instant::now();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| settings.data_dir.join("demo"));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let out = std::fs::canonicalize(&out).unwrap_or(out);

    // 1. The model library. 2. A hall and a rescan of it.
    let lib_path = out.join("library.sqlite");
    let candidates = build_library(&lib_path, &out, args.models.as_deref())?;
    let records_len = candidates.len();
    let library_secs = started.elapsed().as_secs_f64();
    let data = simulate_pair(&out, &lib_path, &candidates, args.machines, args.seed)?;
    let simulate_secs = started.elapsed().as_secs_f64() - library_secs;

    // 3. Both scans through the twin: the first registered automatically, the
    // rescan tracked from the first layout's poses, then diffed.
    let rrd = args
        .rerun
        .clone()
        .or_else(|| cfg!(feature = "rerun").then(|| out.join("demo.rrd")));
    let mut viz = super::register::open_viz(rrd.clone(), settings, &lib_path)?;
    let twin = Twin::open(&lib_path, settings.twin_params())?;
    let [first, second] = process_pair(&twin, &mut viz, &out, &data)?;
    let d = second.diff.clone().unwrap_or_default();
    write_json(&out.join("diff.json"), &d)?;

    // 4. The report.
    println!("scan2twin demo — everything is in {}", out.display());
    println!("library: {records_len} models in {}", lib_path.display());
    println!(
        "hall: {} machines, scan 1: {} points, scan 2 (rescan from other stations): {} points",
        data.machines, data.points[0], data.points[1]
    );
    print_layouts(&first, &second);
    println!("changes found ({}):", d.changes.len());
    for c in &d.changes {
        println!("  {}", describe(c));
    }
    // 5. The demo scores itself.
    print_score(&twin, &d, [&first.layout, &second.layout], &data);
    println!(
        "timings: library {library_secs:.2} s, simulation {simulate_secs:.2} s, total {:.2} s",
        started.elapsed().as_secs_f64()
    );
    println!("files: models/ library.sqlite scan1.ply scan2.ply *.gt.json scan2.changes.json *.regions.json *.layout.json diff.json");
    if let Some(rrd) = rrd.filter(|_| viz.is_enabled()) {
        println!(
            "rerun: {} (look at it with `rerun {}`)",
            rrd.display(),
            rrd.display()
        );
    }
    Ok(())
}

/// Both scans through the twin (the rescan tracked from the first layout),
/// logged to the viewer; writes the regions of the first and both layouts.
fn process_pair(
    twin: &Twin,
    viz: &mut Viz,
    out: &Path,
    data: &DemoScans,
) -> Result<[ScanReport; 2]> {
    let first = twin.process(&super::register::scan_input(&data.scan1, None), None)?;
    viz.log_scan(&first, None);
    write_json(
        &out.join("scan1.regions.json"),
        &RegionsFile {
            regions: first.regions.clone(),
        },
    )?;
    let second = twin.process(
        &super::register::scan_input(&data.scan2, Some(&first.layout)),
        Some(&first.layout),
    )?;
    viz.log_scan(&second, Some(&first.layout));
    viz.flush(std::time::Duration::from_secs(30));
    write_json(&out.join("scan1.layout.json"), &first.layout)?;
    write_json(&out.join("scan2.layout.json"), &second.layout)?;
    Ok([first, second])
}

/// Each scan's facilities with their model, status, pose and fit.
fn print_layouts(first: &ScanReport, second: &ScanReport) {
    for (name, report) in [("scan 1", first), ("scan 2", second)] {
        let (layout, t) = (&report.layout, report.timings);
        println!(
            "{name}: {} facilities found (read {:.2} s, segment {:.2} s, register {:.2} s)",
            layout.placements.len(),
            t.read_secs,
            t.segment_secs,
            t.register_secs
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
}

/// The diff judged against the simulator's true changes, the twin's ids mapped
/// to the simulator's.
fn print_score(twin: &Twin, d: &Diff, [layout1, layout2]: [&Layout; 2], data: &DemoScans) {
    let centre = |p: &scan2twin::layout::Placement| twin.footprint_centre(p);
    let ids = IdMap::by_footprint(layout1, &data.truth[0], &centre, 1.0);
    let score = score_rescan(
        d,
        layout2,
        &ids,
        &data.true_changes,
        &data.truth[1],
        &centre,
        0.5,
    );
    println!(
        "against the simulator's truth ({} true changes; its ids in brackets):",
        data.true_changes.len()
    );
    for (c, facility) in &score.found {
        println!(
            "  found  {:?} {facility} [{}] {}",
            c.kind, c.facility, c.model
        );
    }
    for (c, by) in &score.equivalent {
        println!(
            "  found  {:?} [{}] {} — as {by}: identical machines, the scan cannot tell which one",
            c.kind, c.facility, c.model
        );
    }
    for c in &score.missed {
        println!("  MISSED {:?} [{}] {}", c.kind, c.facility, c.model);
    }
    for c in &score.false_changes {
        println!("  FALSE  {}", describe(c));
    }
    println!(
        "score: {}/{} true changes found, {} false",
        score.found.len() + score.equivalent.len(),
        data.true_changes.len(),
        score.false_changes.len()
    );
}

/// One reported change as a line: kind, facility, model and motion.
fn describe(c: &scan2twin::layout::Change) -> String {
    let motion = match (c.translation_m, c.rotation_deg) {
        (Some(t), Some(r)) => format!(" by {t:.2} m, {r:.1}°"),
        _ => String::new(),
    };
    format!("{:?} {} {}{}", c.kind, c.facility, c.model, motion)
}
