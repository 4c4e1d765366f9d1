//! A library of shared models (../shared/data/models) for geometry tests, and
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
