//! A library of shared models (tests/data/models) for geometry tests, and
//! a model's mesh as the library reads it.

use std::path::{Path, PathBuf};

use scan2twin::library::{shape::read_shape, ImportSettings, Library};
use scan2twin::mesh::{Mesh, ModelShape};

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
