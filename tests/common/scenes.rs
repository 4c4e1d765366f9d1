//! Scenes built by hand for the registration tests: a model's mesh placed at
//! a pose, and a hall of such machines scanned from chosen stations; and the
//! parameters of the random hall the alignment and tracking tests simulate.
#![allow(dead_code)]

use std::sync::Arc;

use nalgebra::Isometry3;
use scan2twin::mesh::Mesh;
use scan2twin::sim::pose::from_matrix;
use scan2twin::sim::scene::{Hall, PlacedModel, ScannerParams, Scene};
use scan2twin::sim::RandomSceneParams;

/// `mesh`, the library's model `model`, standing as facility `facility` at
/// `world_from_model` (no variant).
pub fn placed(
    facility: &str,
    model: &str,
    mesh: Mesh,
    world_from_model: &Isometry3<f64>,
) -> PlacedModel {
    PlacedModel {
        facility: facility.into(),
        model: model.into(),
        mesh: Arc::new(mesh),
        world_from_model: from_matrix(&world_from_model.to_homogeneous()),
        variant: None,
    }
}

/// A hall of `size_m` holding `objects`, scanned from `stations` every
/// `step_deg` with the simulator's `seed`, no transients (library `test`).
pub fn scanned_hall(
    size_m: [f64; 3],
    objects: Vec<PlacedModel>,
    stations: Vec<[f64; 3]>,
    step_deg: f64,
    seed: u64,
) -> Scene {
    Scene {
        library: "test".into(),
        hall: Hall::new(size_m),
        objects,
        stations,
        scanner: ScannerParams {
            step_deg,
            ..Default::default()
        },
        seed,
        transients: Vec::new(),
    }
}

/// The size of [`six_machine_hall`] (m).
pub const SIX_MACHINE_HALL_M: [f64; 3] = [16.0, 12.0, 5.0];

/// A random 16 × 12 m hall of six machines scanned from four stations at 0.3°.
pub fn six_machine_hall() -> RandomSceneParams {
    RandomSceneParams {
        hall: Hall::new(SIX_MACHINE_HALL_M),
        machines: 6,
        stations: 4,
        scanner: ScannerParams {
            step_deg: 0.3,
            ..Default::default()
        },
        ..Default::default()
    }
}
