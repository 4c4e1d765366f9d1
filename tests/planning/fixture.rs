//! The hall the planner round-trip tests share: four real machine models in a
//! library and a layout of seven facilities placed by hand (one of them a
//! dummy), written as the files `register` would, and the Python checks of
//! tests/export_check run with the readers' Python (tests/common/tools.rs).

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::{json, Value};

use super::common;
use super::common::cli::{bin, run};

/// (model file under tests/data/models, library name).
pub const MODELS: [(&str, &str); 4] = [
    ("ariac/conveyor_belt.stl", "conveyor_belt"),
    ("ariac/assembly_table.stl", "assembly_table"),
    ("aws_warehouse/ShelfD_01.stl", "ShelfD_01"),
    ("gazebo/dumpster.stl", "dumpster"),
];

/// (facility, model, x m, y m, yaw °).
pub const FACILITIES: [(&str, &str, f64, f64, f64); 6] = [
    ("F-0001", "conveyor_belt", 3.0, 4.0, 0.0),
    ("F-0002", "assembly_table", 9.0, 3.0, 30.0),
    ("F-0003", "ShelfD_01", 14.0, 8.0, 90.0),
    ("F-0004", "dumpster", 5.0, 11.0, -45.0),
    ("F-0005", "conveyor_belt", 3.0, 9.0, 180.0),
    ("F-0006", "assembly_table", 11.0, 12.0, 0.0),
];

/// The files of the hall.
pub struct Hall {
    pub dir: PathBuf,
    pub library: PathBuf,
    pub layout: PathBuf,
    /// `library list --json`.
    pub models: PathBuf,
}

/// Imports the models and writes `layout.json` into `dir`.
pub fn hall(dir: &Path) -> Hall {
    let library = dir.join("lib.sqlite");
    let mut import = bin();
    import.args(["library", "import", "--db"]).arg(&library);
    for (file, _) in MODELS {
        import.arg(common::data(&format!("models/{file}")));
    }
    run(&mut import);
    let listed = run(bin()
        .args(["library", "list", "--json", "--db"])
        .arg(&library));
    let models_path = dir.join("models.json");
    std::fs::write(&models_path, &listed).expect("write models.json");
    let models: Vec<Value> = serde_json::from_str(&listed).expect("library list --json");
    let extent = |name: &str| {
        let m = models
            .iter()
            .find(|m| m["name"] == name)
            .expect("model listed");
        [m["length"].clone(), m["width"].clone(), m["height"].clone()]
    };
    let mut placements: Vec<Value> = FACILITIES
        .iter()
        .map(|(id, model, x, y, yaw)| {
            let (s, c) = yaw.to_radians().sin_cos();
            json!({"facility": id, "model": model, "status": "placed",
                "world_from_model": [[c, -s, 0.0, x], [s, c, 0.0, y], [0, 0, 1, 0], [0, 0, 0, 1]],
                "position_mm": [x * 1000.0, y * 1000.0, 0.0], "yaw_deg": yaw,
                "extent_m": extent(model), "rmse_m": 0.004, "fitness": 0.91, "coverage": 0.62})
        })
        .collect();
    placements.push(
        json!({"facility": "F-0007", "model": "dummy", "status": "dummy",
        "world_from_model": [[1, 0, 0, 16.0], [0, 1, 0, 2.0], [0, 0, 1, 0], [0, 0, 0, 1]],
        "position_mm": [16000.0, 2000.0, 0.0], "yaw_deg": 0.0, "extent_m": [1.5, 1.0, 2.0],
        "reason": "no library model fits"}),
    );
    let layout = json!({"units": "m",
        "scan": {"file": "", "points": 0, "sha256": "", "id": "S-0001", "time": "2026-12-24T04:00:00Z"},
        "placements": placements});
    let layout_path = dir.join("layout.json");
    std::fs::write(&layout_path, layout.to_string()).expect("write layout");
    Hall {
        dir: dir.to_path_buf(),
        library,
        layout: layout_path,
        models: models_path,
    }
}

/// `scan2twin export` of the hall's layout; `env` sets settings.
pub fn export(hall: &Hall, format: &str, out: &Path, env: &[(&str, &str)]) {
    let mut cmd = bin();
    cmd.arg("export")
        .arg(&hall.layout)
        .args(["--format", format, "--library"])
        .arg(&hall.library)
        .arg("--out")
        .arg(out);
    for (k, v) in env {
        cmd.env(k, v);
    }
    run(&mut cmd);
}

/// Runs `tests/export_check/SCRIPT` with the readers' Python; panics with what it said unless it passes.
pub fn python_check(script: &str, args: &[&std::ffi::OsStr]) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/export_check")
        .join(script);
    let out = Command::new(common::tools::python())
        .arg(&path)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{}: {e} (the readers' Python: scripts/test or pip install ifcopenshell ezdxf openpyxl)", common::tools::python().display()));
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    eprint!("{said}");
    assert!(out.status.success(), "{script} failed:\n{said}");
    said
}
