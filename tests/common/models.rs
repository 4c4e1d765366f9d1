//! A library of shared models (tests/data/models) for geometry tests, a
//! model's mesh as the library reads it, and the library's meshes as the
//! simulator's candidates ([`Catalogue`]).

use std::path::{Path, PathBuf};

use scan2twin::library::{shape::read_shape, ImportSettings, Library};
use scan2twin::mesh::{Mesh, ModelShape};

/// Eight machines of tests/data/models (paths under models/) that fill a
/// small simulated hall: the export and the tracking tests place them.
pub const HALL_MACHINES: [&str; 8] = [
    "ariac/conveyor_belt.stl",
    "ariac/assembly_table.stl",
    "ariac/kit_tray_table.stl",
    "aws_warehouse/ShelfD_01.stl",
    "aws_warehouse/DeskC_01.stl",
    "gazebo/dumpster.stl",
    "gazebo/control_console.stl",
    "gazebo/jersey_barrier.stl",
];

/// Six of [`HALL_MACHINES`] (no kit tray table, no desk): the library of
/// the daemon tests that process simulated halls.
pub const DAEMON_MACHINES: [&str; 6] = [
    "ariac/conveyor_belt.stl",
    "ariac/assembly_table.stl",
    "aws_warehouse/ShelfD_01.stl",
    "gazebo/dumpster.stl",
    "gazebo/control_console.stl",
    "gazebo/jersey_barrier.stl",
];

/// A library at `db` holding `models` (paths under models/), every import asserted.
pub fn library_of(db: &Path, models: &[&str]) -> Library {
    let mut lib = Library::open(db).expect("library");
    let files: Vec<PathBuf> = models
        .iter()
        .map(|m| super::data(&format!("models/{m}")))
        .collect();
    let out = lib.import(&files, &ImportSettings::default(), |_| {});
    assert!(out.iter().all(|o| o.result.is_ok()), "import failed");
    lib
}

/// A library of models in its own folder and its meshes as the simulator's
/// candidates: what the simulated-hall tests place and register against.
pub struct Catalogue {
    /// The library's SQLite file.
    pub db: PathBuf,
    pub candidates: Vec<scan2twin::sim::Candidate>,
}

impl Catalogue {
    /// The library of `models` (paths under models/) in `dir`, which is made
    /// afresh (anything there before is removed).
    pub fn make(dir: &Path, models: &[&str]) -> Catalogue {
        let _ = std::fs::remove_dir_all(dir);
        std::fs::create_dir_all(dir).expect("temp dir");
        let db = dir.join("lib.sqlite");
        let lib = library_of(&db, models);
        let candidates = candidates_of(&lib);
        Catalogue { db, candidates }
    }
}

/// Every mesh model of `lib` as a simulator candidate under its name (models
/// that are no mesh, or whose file does not read, are left out).
pub fn candidates_of(lib: &Library) -> Vec<scan2twin::sim::Candidate> {
    lib.list()
        .expect("list")
        .iter()
        .filter_map(|r| match read_shape(r) {
            Ok(ModelShape::Mesh(m)) => Some(scan2twin::sim::Candidate::new(r.name.clone(), m)),
            _ => None,
        })
        .collect()
}

/// The mesh of the library's model `name`, and its lowest z (model frame).
pub fn mesh_of(lib: &Library, name: &str) -> (Mesh, f64) {
    let row = lib
        .list()
        .expect("list")
        .into_iter()
        .find(|r| r.name == name)
        .expect("the model is in the library");
    let Ok(ModelShape::Mesh(mesh)) = read_shape(&row) else {
        panic!("{name} is a mesh");
    };
    let min_z = mesh
        .vertices
        .iter()
        .map(|v| v[2])
        .fold(f32::INFINITY, f32::min) as f64;
    (mesh, min_z)
}

/// Writes a closed box from `min` to `max` (model frame, m) as `<name>.stl`
/// in `dir` and imports it into `lib`, asserting the import.
pub fn import_cuboid(lib: &mut Library, dir: &Path, name: &str, min: [f64; 3], max: [f64; 3]) {
    let file = dir.join(format!("{name}.stl"));
    scan2twin::mesh::stl_write::write_stl(&file, &scan2twin::mesh::primitives::cuboid(min, max))
        .expect("write the box");
    let out = lib.import(&[file], &ImportSettings::default(), |_| {});
    assert!(out.iter().all(|o| o.result.is_ok()), "import failed");
}

/// Registers one region with only the best `top_k` candidates by size in the
/// first pass, and prints every candidate's fit (shown when a test fails).
pub fn register_top_k(
    cloud: &scan2twin::cloud::PointCloud,
    region: scan2twin::register::pipeline::RegionInput,
    bank: &scan2twin::register::bank::ModelBank,
    top_k: usize,
) -> scan2twin::register::pipeline::RegionOutcome {
    use scan2twin::register::pipeline::{register_regions, RegisterParams};
    let params = RegisterParams {
        candidates: scan2twin::register::candidates::CandidateParams {
            top_k,
            ..Default::default()
        },
        ..Default::default()
    };
    let outcome = register_regions(cloud, &[region], bank, &params).remove(0);
    for c in &outcome.candidates {
        eprintln!(
            "{} fitness {:.3} coverage {:.3}",
            c.model, c.fit.fitness, c.fit.coverage
        );
    }
    eprintln!("considered {:?}", outcome.considered);
    outcome
}
