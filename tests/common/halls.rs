//! A small simulated hall and its rescans over three real models, for the
//! daemon tests that need processed scans quickly (retention, backup).
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use super::daemon::run_ok;

/// A library of three real models and a small simulated hall with two rescans.
pub struct Fixture {
    _dir: tempfile::TempDir,
    pub library: PathBuf,
    /// The hall, then its rescans (seeds 23, 24).
    pub scans: Vec<PathBuf>,
}

/// The library of the three real models at `library`: an assembly table, a
/// dumpster and a control console.
pub fn three_models(library: &Path) {
    super::models::library_of(
        library,
        &[
            "ariac/assembly_table.stl",
            "gazebo/dumpster.stl",
            "gazebo/control_console.stl",
        ],
    );
}

pub fn fixture() -> Fixture {
    let dir = tempfile::tempdir().unwrap();
    let library = dir.path().join("library.sqlite");
    three_models(&library);
    let hall = dir.path().join("hall.ply");
    small_hall(&library, 2, "0.6", &hall);
    let mut scans = vec![hall];
    for seed in ["23", "24"] {
        let out = dir.path().join(format!("rescan-{seed}.ply"));
        run_ok(&[
            "simulate".as_ref(),
            dir.path().join("hall.scene.json").as_os_str(),
            "--rescan".as_ref(),
            "--seed".as_ref(),
            seed.as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
        ]);
        scans.push(out);
    }
    Fixture {
        _dir: dir,
        library,
        scans,
    }
}

/// Simulates a random 10 × 8 × 4 m hall of `machines` models from `library`
/// (seed 5, two stations at `step_deg`) into `out` (its scene beside it).
pub fn small_hall(library: &Path, machines: usize, step_deg: &str, out: &Path) {
    small_hall_seeded(library, machines, 5, step_deg, out);
}

/// [`small_hall`] with another seed (another hall of the same size).
pub fn small_hall_seeded(library: &Path, machines: usize, seed: u64, step_deg: &str, out: &Path) {
    let (machines, seed) = (machines.to_string(), seed.to_string());
    run_ok(&[
        "simulate".as_ref(),
        "--random".as_ref(),
        machines.as_ref(),
        "--library".as_ref(),
        library.as_os_str(),
        "--seed".as_ref(),
        seed.as_ref(),
        "--hall-m".as_ref(),
        "10".as_ref(),
        "8".as_ref(),
        "4".as_ref(),
        "--stations".as_ref(),
        "2".as_ref(),
        "--step-deg".as_ref(),
        step_deg.as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
}
