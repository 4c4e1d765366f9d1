//! Library-size benchmark (issue 14 item 5; prints figures): does registration
//! stay as fast and as right with 1 000 models as with the 27 shared ones?
//!
//! 1. The 27-model library ([`common::BenchLibrary`]: the machine-like STLs of
//!    the sample data's models/) and a 1 000-model one: the same 27 plus generated
//!    variants written as real STL files into a scratch folder and imported the
//!    way `library import` does (catalogue, samples, thumbnails, then every
//!    model's stored registration preparation): every model scaled by
//!    ±5–30 %, stretched by ±10–30 % along x, y or z, and parametric look-alikes
//!    (conveyor, rack, workbench, machine tool and robot cell families in many
//!    lengths and heights). The import time of the 1 000 is printed.
//! 2. Per seed, a simulated 30 × 20 m hall with 10 machines drawn from the
//!    27 original models, rough regions 5–30 cm too big on each side (as
//!    benches/register.rs), registered with a fresh bank over each library
//!    (preparations stored at import, so every model read is "warm").
//! 3. Per library: time per region (wall time of the hall / regions, and the
//!    mean of each region's own time) with its split — preselection, reading
//!    or preparing the candidates' models, the region's own pyramid, coarse,
//!    fine — and accuracy (right model and ADD-S ≤ 2 cm), and the ratio.
//!
//! Arguments: `--seeds N` (default 3), `--scratch DIR` (default
//! `<tmp>/scan2twin-library-scale`; an existing 1 000-model library there is
//! reused and its reuse said), `--fresh` (wipe the scratch folder first),
//! `--models N` (library size, default 1000; a model costs ~20 MB of
//! catalogue, and the bench refuses a size the disk cannot hold twice over),
//! `--build-only` (import the libraries and stop).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::time::Instant;

use scan2twin::library::{shape::read_shape, ImportSettings, Library, ModelRecord};
use scan2twin::mesh::{parametric, stl_write::write_stl, Mesh, ModelShape};
use scan2twin::register::bank::ModelBank;
use scan2twin::register::pipeline::{register_regions, RegionOutcome, RegisterParams};
use scan2twin::sim::eval::{evaluate, rough_regions};
use scan2twin::sim::{self, GroundTruth, RandomSceneParams};

mod common;
use common::{arg, init_logging, model_files, samples_of, BenchLibrary};

fn main() {
    init_logging();
    let args: Vec<String> = std::env::args().collect();
    let seeds: u64 = arg(&args, "--seeds").unwrap_or(3);
    let size: usize = arg(&args, "--models").unwrap_or(1000);
    let only_build = args.iter().any(|a| a == "--build-only");
    let scratch: PathBuf = arg::<String>(&args, "--scratch")
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("scan2twin-library-scale"));
    if args.iter().any(|a| a == "--fresh") {
        let _ = std::fs::remove_dir_all(&scratch);
    }

    let small = BenchLibrary::build("library-scale");
    println!(
        "27-model library: {} models imported in {:.1} s ({} failed), preparations stored in {:.1} s",
        small.records.len(),
        small.import_secs,
        small.failed,
        small.prepare_secs
    );
    let big_db = build_big(&scratch, &small, size);
    if only_build {
        let _ = std::fs::remove_dir_all(&small.dir);
        return;
    }

    // `--params JSON`: registration settings as in the config's [register]
    // section, e.g. '{"candidates": {"shape_weight": 0}}' (size-only ranking).
    let params: RegisterParams = arg::<String>(&args, "--params")
        .map(|j| serde_json::from_str(&j).expect("--params: RegisterParams as JSON"))
        .unwrap_or_default();
    println!("candidates: {:?}", params.candidates);
    let mut totals = [Totals::default(), Totals::default()];
    for seed in 1..=seeds {
        let scene_params = RandomSceneParams {
            machines: 10,
            ..Default::default()
        };
        let scene = sim::random_scene(&small.candidates, &scene_params, seed).expect("scene");
        let scan = sim::simulate(&scene).expect("simulate");
        let gt = GroundTruth::of_scene(&scene, Some(&scan));
        let regions = rough_regions(&gt.placements, [0.05, 0.30], seed);
        for (k, db) in [&small.db, &big_db].into_iter().enumerate() {
            let lib = Library::open(db).expect("library");
            let t = Instant::now();
            let bank = scan2twin::twin::bank_from_library(Library::open(db).expect("library"))
                .expect("bank");
            let bank_secs = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let out = register_regions(
                &scan.cloud,
                &regions,
                &bank,
                &RegisterParams { seed, ..params },
            );
            let wall_secs = t.elapsed().as_secs_f64();
            let ev = evaluate(&out, &gt.placements, 0.02, |m| samples_of(&lib, m));
            let label = if k == 0 { "27" } else { "big" };
            println!(
                "seed {seed} {label:>3}: {}/{} right with ADD-S ≤ 2 cm; bank opened in {bank_secs:.3} s over {} models; registration {wall_secs:.2} s ({:.3} s per region); {}",
                ev.correct,
                ev.machines.len(),
                bank.entries().len(),
                wall_secs / regions.len().max(1) as f64,
                split(&out).line()
            );
            for (m, o) in ev.machines.iter().zip(&out).filter(|(m, _)| !m.correct) {
                let fits: Vec<String> = o
                    .candidates
                    .iter()
                    .map(|c| {
                        format!(
                            "{} {:.3}·{:.3}={:.3} rmse {:.1} mm",
                            c.model,
                            c.fit.fitness,
                            c.fit.coverage,
                            c.fit.score(),
                            c.fit.rmse_m * 1e3
                        )
                    })
                    .collect();
                println!(
                    "   miss {} true {} chose {:?} ({:?}) ADD-S {:?}; considered {:?}; fitness·coverage {fits:?}",
                    m.facility, m.true_model, m.chosen_model, o.verdict, m.add_s_m, o.considered
                );
            }
            totals[k].add(&out, wall_secs, bank_secs, ev.correct, ev.machines.len());
            if k == 1 {
                preselect_at_1000(&scan.cloud, &regions, &bank, &params);
            }
        }
    }
    let [a, b] = &totals;
    println!("LIBRARY 27: {}", a.line());
    println!("LIBRARY {}: {}", size, b.line());
    println!(
        "RATIO: time per region (wall) {:.2}×, mean region time {:.2}×; accuracy {}/{} vs {}/{} (debug/dev build unless built with --release)",
        b.wall_secs / b.regions.max(1) as f64 / (a.wall_secs / a.regions.max(1) as f64),
        b.stages.total() / a.stages.total(),
        a.correct,
        a.machines,
        b.correct,
        b.machines
    );
    let _ = std::fs::remove_dir_all(&small.dir);
}

/// The O(library) part of a region alone at 1 000 entries, whatever the big
/// library's size: preselection and set-aside over the bank's entries
/// repeated up to 1 000 (their descriptors with them).
fn preselect_at_1000(
    cloud: &scan2twin::cloud::PointCloud,
    regions: &[scan2twin::register::pipeline::RegionInput],
    bank: &ModelBank,
    params: &RegisterParams,
) {
    use scan2twin::library::descriptor::ShapeDescriptor;
    use scan2twin::register::candidates::{preselect, set_aside, Shapes};
    let n = bank.entries().len().max(1);
    let entries: Vec<_> = (0..1000).map(|i| bank.entries()[i % n].clone()).collect();
    let shapes: Vec<_> = (0..1000).map(|i| bank.shapes()[i % n]).collect();
    let (mut secs, mut count) = (0.0, 0);
    for r in regions {
        let Some(rc) =
            scan2twin::register::region::prepare_region(cloud, &r.bounds, &params.region)
        else {
            continue;
        };
        let t = Instant::now();
        let view = ShapeDescriptor::of_points(&rc.points, rc.floor_z);
        let sh = Some(Shapes {
            region: &view,
            models: &shapes,
        });
        let ext = r.bounds.extent();
        let chosen = preselect(&rc.descriptor, ext, &entries, sh, &params.candidates);
        let aside = set_aside(
            &rc.descriptor,
            ext,
            &entries,
            sh,
            &params.candidates,
            &chosen,
            params.max_set_aside,
        );
        secs += t.elapsed().as_secs_f64();
        count += 1;
        std::hint::black_box(aside);
    }
    println!(
        "   preselection over 1 000 entries ({n} repeated): {:.2} ms per region (region descriptor included)",
        1000.0 * secs / count.max(1) as f64
    );
}

/// Per-region stage times, summed over regions (s).
#[derive(Debug, Default, Clone, Copy)]
struct Stages {
    regions: usize,
    preselect: f64,
    models: f64,
    region: f64,
    coarse: f64,
    fine: f64,
    seconds: f64,
    considered: usize,
}

impl Stages {
    fn total(&self) -> f64 {
        self.seconds / self.regions.max(1) as f64
    }

    fn line(&self) -> String {
        let n = self.regions.max(1) as f64;
        format!(
            "mean region {:.3} s = preselection {:.4} + models {:.3} + region {:.3} + coarse {:.3} + fine {:.3} (+ crop); {:.1} candidates per region",
            self.seconds / n,
            self.preselect / n,
            self.models / n,
            self.region / n,
            self.coarse / n,
            self.fine / n,
            self.considered as f64 / n
        )
    }
}

fn split(out: &[RegionOutcome]) -> Stages {
    let mut s = Stages::default();
    for o in out {
        s.regions += 1;
        s.preselect += o.stage_secs.preselect;
        s.models += o.stage_secs.models;
        s.region += o.stage_secs.region;
        s.coarse += o.stage_secs.coarse;
        s.fine += o.stage_secs.fine;
        s.seconds += o.seconds;
        s.considered += o.considered.len();
    }
    s
}

#[derive(Debug, Default)]
struct Totals {
    stages: Stages,
    wall_secs: f64,
    bank_secs: f64,
    regions: usize,
    correct: usize,
    machines: usize,
    halls: usize,
}

impl Totals {
    fn add(
        &mut self,
        out: &[RegionOutcome],
        wall: f64,
        bank: f64,
        correct: usize,
        machines: usize,
    ) {
        let s = split(out);
        let t = &mut self.stages;
        t.regions += s.regions;
        t.preselect += s.preselect;
        t.models += s.models;
        t.region += s.region;
        t.coarse += s.coarse;
        t.fine += s.fine;
        t.seconds += s.seconds;
        t.considered += s.considered;
        self.wall_secs += wall;
        self.bank_secs += bank;
        self.regions += out.len();
        self.correct += correct;
        self.machines += machines;
        self.halls += 1;
    }

    fn line(&self) -> String {
        format!(
            "{}/{} = {:.1} % right with ADD-S ≤ 2 cm over {} halls; time per region (hall wall time / regions) {:.3} s; {}; bank opened in {:.3} s per hall",
            self.correct,
            self.machines,
            100.0 * self.correct as f64 / self.machines.max(1) as f64,
            self.halls,
            self.wall_secs / self.regions.max(1) as f64,
            self.stages.line(),
            self.bank_secs / self.halls.max(1) as f64
        )
    }
}

/// The 1 000-model library in `scratch` (reused when it already holds `size`
/// models): the shared files plus the variants of [`variants`], imported and
/// prepared. Returns its catalogue file.
fn build_big(scratch: &Path, small: &BenchLibrary, size: usize) -> PathBuf {
    let originals = &small.records;
    let db = scratch.join("lib.sqlite");
    let meshes = scratch.join("variants");
    if let Ok(lib) = Library::open(&db) {
        if lib.list().map(|l| l.len()).unwrap_or(0) == size {
            // Only what is missing or stale is prepared again.
            let t = Instant::now();
            let bank = scan2twin::twin::bank_from_library(lib).expect("bank");
            let stored = bank.store_preparations();
            println!(
                "{size}-model library: reused from {} (run with --fresh to time the import); preparations of {stored} models checked in {:.1} s, {} built",
                scratch.display(),
                t.elapsed().as_secs_f64(),
                bank.preparation_counts().computed
            );
            return db;
        }
    }
    let _ = std::fs::remove_dir_all(scratch);
    std::fs::create_dir_all(&meshes).expect("scratch folder");
    // A model costs ~20 MB of catalogue (samples + three stored preparation
    // levels) at the default settings: refuse a library the disk cannot hold
    // with room to spare, rather than fill a shared machine's disk.
    let per_model = per_model_bytes(small);
    let free = free_bytes(scratch);
    let need = per_model * size as u64;
    println!(
        "{size}-model library: ~{:.1} MB per model (as the 27-model library stores them) → ~{:.1} GB; {:.1} GB free",
        per_model as f64 / 1e6,
        need as f64 / 1e9,
        free as f64 / 1e9
    );
    assert!(
        need.saturating_mul(2) < free,
        "not enough disk for a {size}-model library (~{:.1} GB needed, {:.1} GB free; keep half free): run with a smaller --models",
        need as f64 / 1e9,
        free as f64 / 1e9
    );
    let t = Instant::now();
    let want = size.saturating_sub(originals.len());
    let mut written = 0;
    for (name, mesh) in variants(originals).into_iter().take(want) {
        write_stl(&meshes.join(format!("{name}.stl")), &mesh).expect("variant STL");
        written += 1;
    }
    let write_secs = t.elapsed().as_secs_f64();
    let mut lib = Library::open(&db).expect("library");
    let mut files = model_files();
    files.push(meshes.clone());
    let t = Instant::now();
    let outcomes = lib.import(&files, &ImportSettings::default(), |_| {});
    let import_secs = t.elapsed().as_secs_f64();
    let failed = outcomes.iter().filter(|o| o.result.is_err()).count();
    let t = Instant::now();
    let bank =
        scan2twin::twin::bank_from_library(Library::open(&db).expect("library")).expect("bank");
    let stored = bank.store_preparations();
    let prepare_secs = t.elapsed().as_secs_f64();
    let n = lib.list().expect("list").len();
    println!(
        "{n}-model library: {written} variant STLs written in {write_secs:.1} s; imported in {import_secs:.1} s ({failed} failed), preparations of {stored} models stored in {prepare_secs:.1} s: {:.1} s in all, {:.0} ms per model",
        import_secs + prepare_secs,
        1000.0 * (import_secs + prepare_secs) / n.max(1) as f64
    );
    db
}

/// Near-duplicates of the originals (scaled, stretched) and parametric
/// families, in a fixed order, named after what they are.
fn variants(originals: &[ModelRecord]) -> Vec<(String, Mesh)> {
    let mut out = Vec::new();
    let bases: Vec<(String, Mesh)> = originals
        .iter()
        .filter_map(|r| match read_shape(r) {
            Ok(ModelShape::Mesh(m)) => Some((r.name.clone(), m)),
            _ => None,
        })
        .collect();
    let percents = [-30, -25, -20, -15, -10, -5, 5, 10, 15, 20, 25, 30];
    for (name, mesh) in &bases {
        for p in percents {
            let s = 1.0 + p as f64 / 100.0;
            out.push((format!("{name}_scaled{p:+}"), scaled(mesh, [s, s, s])));
        }
    }
    for (name, mesh) in &bases {
        for (axis, label) in ["x", "y", "z"].iter().enumerate() {
            for p in [-30, -20, -10, 10, 20, 30] {
                let mut f = [1.0; 3];
                f[axis] = 1.0 + p as f64 / 100.0;
                out.push((format!("{name}_stretch{label}{p:+}"), scaled(mesh, f)));
            }
        }
    }
    // Parametric families: lengths 0.5×–2.5× and heights 0.7×–1.3× of each model.
    let families = [
        ("conveyor", parametric::conveyor()),
        ("rack", parametric::rack()),
        ("workbench", parametric::workbench()),
        ("machine_tool", parametric::machine_tool()),
        ("robot_cell", parametric::robot_cell()),
    ];
    for step in 0..40 {
        for (family, mesh) in &families {
            let length = 0.5 + 0.05 * step as f64;
            let height: f64 = [0.8, 1.0, 1.2][step % 3];
            out.push((
                format!(
                    "param_{family}_l{:03}_h{:03}",
                    (length * 100.0).round(),
                    (height * 100.0).round()
                ),
                scaled(mesh, [length, 1.0, height]),
            ));
        }
    }
    // Any prefix (a smaller --models) mixes every kind of variant and model.
    out.sort_by_key(|(name, _)| fnv1a(name));
    out
}

fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Catalogue bytes per model of the 27-model library (its file over its models).
fn per_model_bytes(small: &BenchLibrary) -> u64 {
    let db = &small.dir;
    let bytes: u64 = ["lib.sqlite", "lib.sqlite-wal"]
        .iter()
        .filter_map(|f| std::fs::metadata(db.join(f)).ok())
        .map(|m| m.len())
        .sum();
    bytes / small.records.len().max(1) as u64
}

/// Free bytes on the file system holding `dir`.
fn free_bytes(dir: &Path) -> u64 {
    use std::os::unix::ffi::OsStrExt;
    let Ok(path) = std::ffi::CString::new(dir.as_os_str().as_bytes()) else {
        return 0;
    };
    // SAFETY: statvfs only writes the struct it is given; `path` is NUL-terminated.
    let mut s: libc::statvfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::statvfs(path.as_ptr(), &mut s) } != 0 {
        return 0;
    }
    s.f_bavail as u64 * s.f_frsize as u64
}

fn scaled(mesh: &Mesh, f: [f64; 3]) -> Mesh {
    let mut m = mesh.clone();
    m.map_vertices(|p| [p[0] * f[0], p[1] * f[1], p[2] * f[2]]);
    m
}
