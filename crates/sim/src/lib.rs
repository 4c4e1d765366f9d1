//! The terrestrial-laser-scan simulator: scanner stations in a hall of placed
//! models, with the ground truth beside every scan.
//!
//! This is the project's own test and benchmark data generator (DESIGN.md,
//! "simulate: SCENE.json"). It is pure: it takes scenes with meshes already in
//! memory ([`scene::Scene::resolve`] asks a closure for each model), so it does not
//! depend on the model library or the mesh readers. Only [`write_outputs`] touches
//! files, and it leaves the scan formats to `io`.
//!
//! - [`scene`]: the scene file and the resolved scene (hall, columns, placements, stations).
//! - `scene_error`: what is wrong with a scene file or a mesh (below `scene` and `scanner_params`).
//! - [`scanner_params`]: the scanner's angular step, range, noise and their defaults.
//! - [`scanner`]: ray casting of the spherical pattern, noise, strays, occlusion → [`SimScan`].
//! - [`layout`]: random non-overlapping upright layouts and station positions
//!   (`outline`: a model's floor outline for trial placements, re-exported by `layout`).
//! - [`rescan`]: a changed scene and the list of true changes.
//! - [`truth`]: `gt.json` and `changes.json`.
//! - [`score`]: a rescan's diff judged against the true changes.
//! - [`eval`]: registration judged against the truth (rough regions, ADD-S).
//! - [`shapes`]: generated boxes and machines for tests and benchmarks.
//! - [`footprint`], [`pose`]: floor outlines and rigid poses.
//! - `placed`: placed models (with their scanned [`variant`]) and transients.
//! - [`drift`]: SLAM drift of a mobile scanner's stations along its path.
//! - [`transients`]: people and carts in a rescan's aisles (scanned, no facilities).
//! - [`coverage`]: a rescan whose stations cover half the hall.
//! - [`variant`]: approximate models (the scanned mesh is a variant of the placed one).
//! - [`walls`]: machines slid against the walls (dense halls).

pub mod coverage;
pub mod drift;
pub mod eval;
pub mod footprint;
pub mod layout;
mod outline;
mod placed;
pub mod pose;
pub mod rescan;
pub mod scanner;
pub mod scanner_params;
pub mod scene;
mod scene_error;
pub mod score;
pub mod shapes;
pub mod transients;
pub mod truth;
pub mod variant;
pub mod walls;

use std::path::{Path, PathBuf};

pub use layout::{random_scene, Candidate, LayoutParams, RandomSceneParams};
pub use rescan::{rescan, Rescan, RescanParams};
pub use scanner::{simulate, SimScan, LABEL_STRAY, LABEL_STRUCTURE, LABEL_TRANSIENT};
pub use scene::{Scene, SceneFile};
pub use truth::{Changes, GroundTruth};

/// Why the outputs of a simulation could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error(transparent)]
    Scan(#[from] scan2twin_geom::io::Error),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: could not serialise: {source}", path.display())]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("{}: {detail}", path.display())]
    Unsupported { path: PathBuf, detail: String },
}

/// The files written beside `scan` (`hall.ply` → `hall.gt.json`, `hall.changes.json`).
pub fn sidecar_paths(scan: &Path) -> (PathBuf, PathBuf) {
    let stem = scan
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let dir = scan.parent().unwrap_or(Path::new(""));
    (
        dir.join(format!("{stem}.gt.json")),
        dir.join(format!("{stem}.changes.json")),
    )
}

/// Writes the scan (format by extension: `.ply`, or `.e57` with one scan per station),
/// then `name.gt.json` and, for a rescan, `name.changes.json` beside it.
/// Returns the paths written, scan first.
pub fn write_outputs(
    scan_path: &Path,
    scan: &SimScan,
    gt: &GroundTruth,
    changes: Option<&Changes>,
) -> Result<Vec<PathBuf>, OutputError> {
    let ext = scan_path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("ply") => scan2twin_geom::io::ply::write(scan_path, &scan.cloud)?,
        Some("e57") => scan2twin_geom::io::e57::write(scan_path, &scan.cloud)?,
        _ => {
            return Err(OutputError::Unsupported {
                path: scan_path.to_path_buf(),
                detail: "unknown scan extension for a simulated scan (expected .ply or .e57)"
                    .into(),
            })
        }
    }
    let mut written = vec![scan_path.to_path_buf()];
    let (gt_path, changes_path) = sidecar_paths(scan_path);
    write_json(&gt_path, gt)?;
    written.push(gt_path);
    if let Some(changes) = changes {
        write_json(&changes_path, changes)?;
        written.push(changes_path);
    }
    Ok(written)
}

/// Writes `value` as pretty JSON (same value, same bytes).
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), OutputError> {
    let text = truth::to_json(value).map_err(|source| OutputError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    std::fs::write(path, text).map_err(|source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    })
}
