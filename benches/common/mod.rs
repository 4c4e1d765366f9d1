//! What the benchmarks share: where the sample data lives, the model library
//! they all build (every machine-like STL of the sample data's models/), and
//! reading a flag's value.
#![allow(dead_code)]

pub mod rescan_judge;
pub mod scan_files;
pub mod serve;

use std::path::PathBuf;
use std::time::Instant;

use scan2twin::library::{shape::read_shape, ImportSettings, Library};
use scan2twin::mesh::ModelShape;
use scan2twin::sim::Candidate;

/// The value after the flag `name` in `args`, parsed (`None` when the flag is
/// absent, has no value or its value does not parse).
pub fn arg<T: std::str::FromStr>(args: &[String], name: &str) -> Option<T> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
}

/// Runs the scan2twin binary with `args`; panics with its stderr unless it
/// succeeds. Returns the seconds it took.
pub fn run_scan2twin<S: AsRef<std::ffi::OsStr> + std::fmt::Debug>(args: &[S]) -> f64 {
    run_command(std::process::Command::new(env!("CARGO_BIN_EXE_scan2twin")).args(args))
}

/// Runs `cmd`; panics with its stderr unless it succeeds. Returns the seconds it took.
pub fn run_command(cmd: &mut std::process::Command) -> f64 {
    let t = Instant::now();
    let out = cmd.output().expect("run scan2twin");
    assert!(
        out.status.success(),
        "{cmd:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    t.elapsed().as_secs_f64()
}

/// The sample data: `$SCAN2TWIN_BENCH_DATA`; else `../shared/data` beside the clone
/// when it is there (the full collection); else the repository's own `tests/data`,
/// which holds all of it but `scans/pcl/rs1.pcd` (only `scanned_real` reads that).
/// A `$SCAN2TWIN_BENCH_DATA` that is not a folder ends the benchmark with a message.
pub fn data() -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    if let Some(dir) = std::env::var_os("SCAN2TWIN_BENCH_DATA") {
        let dir = PathBuf::from(dir);
        if !dir.is_dir() {
            eprintln!(
                "SCAN2TWIN_BENCH_DATA={}: no such folder (it should hold scans/ and models/ laid out like tests/data)",
                dir.display()
            );
            std::process::exit(2);
        }
        return dir;
    }
    let shared = root.join("../shared/data");
    if shared.is_dir() {
        shared
    } else {
        root.join("tests/data")
    }
}

/// A file of the sample data; a missing one ends the benchmark with a message that
/// says where it was looked for and how to point at the full collection.
pub fn data_file(rel: &str) -> PathBuf {
    let path = data().join(rel);
    if !path.is_file() {
        eprintln!(
            "{}: missing. This benchmark needs the full sample-data collection \
             (tests/data/MANIFEST.md lists its sources): set SCAN2TWIN_BENCH_DATA to a folder holding {rel}",
            path.display()
        );
        std::process::exit(2);
    }
    path
}

/// The machine-like model files: the STLs of ariac, aws_warehouse and gazebo (the
/// converted twins of the DAE files, in metres) and the two assembled KUKA arms,
/// not the loose link parts. Sorted, so every run imports them in one order.
pub fn model_files() -> Vec<PathBuf> {
    let mut files = Vec::new();
    for dir in [
        "models/ariac",
        "models/aws_warehouse",
        "models/gazebo",
        "models/robots",
    ] {
        let Ok(entries) = std::fs::read_dir(data().join(dir)) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.extension().and_then(|x| x.to_str()) == Some("stl") {
                files.push(p);
            }
        }
    }
    files.sort();
    files
}

/// A model's finest stored samples (model frame), for ADD-S.
pub fn samples_of(lib: &Library, name: &str) -> Option<Vec<[f32; 3]>> {
    let s = lib.sample_spacings_m(name).ok()?;
    lib.samples(name, *s.first()?).ok().map(|s| s.points)
}

/// The library every benchmark builds in a scratch folder: all [`model_files`].
pub struct BenchLibrary {
    pub dir: PathBuf,
    pub db: PathBuf,
    pub lib: Library,
    pub records: Vec<scan2twin::library::ModelRecord>,
    /// Meshes up to 6 m long, for the simulator's random halls.
    pub candidates: Vec<Candidate>,
    pub failed: usize,
    pub import_secs: f64,
    /// Storing every model's registration preparation after the import.
    pub prepare_secs: f64,
}

impl BenchLibrary {
    /// Imports the models into `<tmp>/scan2twin-bench-<name>-<pid>/lib.sqlite`
    /// and stores their registration preparations, as `library import` does.
    pub fn build(name: &str) -> BenchLibrary {
        let dir =
            std::env::temp_dir().join(format!("scan2twin-bench-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let db = dir.join("lib.sqlite");
        let mut lib = Library::open(&db).expect("library");
        let t = Instant::now();
        let outcomes = lib.import(&model_files(), &ImportSettings::default(), |_| {});
        let import_secs = t.elapsed().as_secs_f64();
        // As `library import` does: every model's registration preparation stored.
        let t = Instant::now();
        scan2twin::twin::bank_from_library(Library::open(&db).expect("library"))
            .expect("bank")
            .store_preparations();
        let prepare_secs = t.elapsed().as_secs_f64();
        let failed = outcomes.iter().filter(|o| o.result.is_err()).count();
        let records = lib.list().expect("list");
        let candidates = records
            .iter()
            .filter(|r| r.length_m <= 6.0)
            .filter_map(|r| match read_shape(r) {
                Ok(ModelShape::Mesh(m)) => Some(Candidate::new(r.name.clone(), m)),
                _ => None,
            })
            .collect();
        BenchLibrary {
            dir,
            db,
            lib,
            records,
            candidates,
            failed,
            import_secs,
            prepare_secs,
        }
    }

    /// A fresh model bank over the same catalogue.
    pub fn bank(&self) -> scan2twin::register::bank::ModelBank {
        scan2twin::twin::bank_from_library(Library::open(&self.db).expect("library")).expect("bank")
    }
}

/// Logs to stderr when `SCAN2TWIN_LOG` is set (e.g. `scan2twin=debug` for stage timings).
pub fn init_logging() {
    if let Ok(filter) = tracing_subscriber::EnvFilter::try_from_env("SCAN2TWIN_LOG") {
        let _ = tracing_subscriber::fmt()
            .with_env_filter(filter)
            .with_writer(std::io::stderr)
            .try_init();
    }
}

/// The rescan benches' hall: 30 × 20 × 7 m with a 10 m grid of columns and
/// 8 machines (random scene settings otherwise at their defaults).
pub fn columned_hall() -> scan2twin::sim::RandomSceneParams {
    use scan2twin::sim::scene::Hall;
    let size = [30.0, 20.0, 7.0];
    scan2twin::sim::RandomSceneParams {
        hall: Hall {
            columns: Hall::grid_columns(size, [10.0, 10.0]),
            ..Hall::new(size)
        },
        machines: 8,
        ..Default::default()
    }
}

/// `--overhead-from-m M` among `args`: the segmentation's pipework step
/// (`[segment] overhead_from_m`; 0 turns it off) set in `params`, the twin's
/// first-scan and tracking segmentations alike, and said on stdout either way.
pub fn pipework_from_args(args: &[String], params: &mut scan2twin::twin::TwinParams) {
    if let Some(m) = arg::<f64>(args, "--overhead-from-m") {
        params.segment.overhead_from_m = m;
        params.track.segment.overhead_from_m = m;
    }
    let m = params.segment.overhead_from_m;
    let state = if m > 0.0 { "on" } else { "off" };
    println!("pipework step {state} ([segment] overhead_from_m {m})");
}
