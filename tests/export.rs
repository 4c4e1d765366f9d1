//! The real binary's exports read by real readers: a simulated hall of real
//! machine models is registered, exported in every format, and checked with
//! Python's openpyxl (XLSX in millimetres) and trimesh (GLB nodes, y-up); the
//! SVG floor plan is rendered to PNG; floor utilisation is held against the
//! simulator's ground truth; an aisle of 0.5 m is flagged.
//!
//! Needs `python3` with `openpyxl`, `trimesh` and `numpy` (`scripts/test` installs
//! them in `target/pyenv`): without them the test fails and says so.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::cli::{bin, run, scratch};

use std::path::Path;
use std::process::Command;

use serde_json::Value;

const MODELS: [&str; 8] = common::models::HALL_MACHINES;

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("read json")).expect("json")
}

fn export(layout: &Path, format: &str, out: &Path, extra: &[&Path]) -> Value {
    let mut cmd = bin();
    cmd.arg("export")
        .arg(layout)
        .args(["--format", format])
        .arg("--out")
        .arg(out);
    for pair in extra.chunks(2) {
        cmd.arg(pair[0]).arg(pair[1]);
    }
    serde_json::from_str(&run(&mut cmd)).expect("export prints JSON")
}

/// Fails with instructions when the Python readers are missing.
fn python_readers() {
    let probe = Command::new(common::tools::python())
        .args(["-c", "import openpyxl, trimesh, numpy"])
        .output();
    match probe {
        Ok(o) if o.status.success() => {}
        Ok(o) => panic!(
            "this test reads the exports with Python's openpyxl and trimesh: run scripts/test (it installs them in target/pyenv) or pip install openpyxl trimesh numpy ({})",
            String::from_utf8_lossy(&o.stderr).trim()
        ),
        Err(e) => panic!("this test needs python3 with openpyxl, trimesh and numpy: {e}"),
    }
}

/// PNG width and height from its IHDR chunk.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    (be(16), be(20))
}

#[test]
fn a_registered_simulated_hall_exports_to_every_format_and_the_readers_agree() {
    python_readers();
    let dir = scratch("export");
    let db = dir.join("lib.sqlite");
    let mut import = bin();
    import.args(["library", "import", "--db"]).arg(&db);
    for m in MODELS {
        import.arg(common::data(&format!("models/{m}")));
    }
    run(&mut import);
    let scan = dir.join("hall.ply");
    run(bin()
        .args(["simulate", "--random", "6", "--seed", "3", "--library"])
        .arg(&db)
        .arg("--out")
        .arg(&scan));
    let layout = dir.join("layout.json");
    run(bin()
        .arg("register")
        .arg(&scan)
        .arg("--library")
        .arg(&db)
        .arg("--out")
        .arg(&layout));
    let gt = json(&dir.join("hall.gt.json"));
    let placed = json(&layout);
    let lib: [&Path; 2] = [Path::new("--library"), &db];

    let out = dir.join("out");
    let report = export(&layout, "vistable", &out.join("plan.xlsx"), &lib);
    for (format, file) in [
        ("gltf", "plan.glb"),
        ("svg", "plan.svg"),
        ("png", "plan.png"),
        ("plantsim", "plan.csv"),
    ] {
        export(&layout, format, &out.join(file), &lib);
    }

    // Floor utilisation against the truth: Σ true footprints / the hall's floor.
    let k = &report["kpis"];
    assert_eq!(k["floor_source"]["kind"], "scan", "{k}");
    let hall = gt["hall_m"].as_array().expect("hall");
    let hall_area = hall[0].as_f64().unwrap_or(0.0) * hall[1].as_f64().unwrap_or(0.0);
    let true_area: f64 = gt["placements"]
        .as_array()
        .expect("truth")
        .iter()
        .map(|p| {
            p["extent_m"][0].as_f64().unwrap_or(0.0) * p["extent_m"][1].as_f64().unwrap_or(0.0)
        })
        .sum();
    let truth = true_area / hall_area;
    let measured = k["floor_utilisation"].as_f64().expect("utilisation");
    eprintln!(
        "floor utilisation {measured:.5} ({:.2} of {:.2} m²), truth {truth:.5} ({true_area:.2} of {hall_area:.2} m²): {:+.3} %",
        k["occupied_area_m2"], k["floor_area_m2"], 100.0 * (measured / truth - 1.0)
    );
    assert!(
        (measured / truth - 1.0).abs() < 0.01,
        "utilisation {measured} vs truth {truth}"
    );

    // XLSX and GLB through openpyxl and trimesh.
    let check = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/export_check/check.py");
    let py = Command::new(common::tools::python())
        .arg(&check)
        .arg(&layout)
        .arg(out.join("plan.xlsx"))
        .arg(out.join("plan.glb"))
        .output()
        .expect("python3");
    let said = String::from_utf8_lossy(&py.stdout);
    eprint!("{said}");
    assert!(
        py.status.success(),
        "{said}{}",
        String::from_utf8_lossy(&py.stderr)
    );

    // Plant Simulation: one CSV line per facility; the method names every type and reads the CSV.
    let csv = std::fs::read_to_string(out.join("plan.csv")).expect("csv");
    let n = placed["placements"].as_array().map(Vec::len).unwrap_or(0);
    assert_eq!(csv.lines().count(), n + 1, "{csv}");
    let method = std::fs::read_to_string(out.join("plan_import.st")).expect("SimTalk");
    assert!(method.contains("\"plan.csv\""), "{method}");
    for line in csv.lines().skip(1) {
        let kind = line.split(',').nth(2).expect("type column");
        assert!(
            method.contains(&format!("case \"{kind}\"")),
            "{kind} missing from the method"
        );
    }
    assert_eq!(
        json(&out.join("plan.json"))["facilities"]
            .as_array()
            .map(Vec::len),
        Some(n)
    );

    // The floor plan: the SVG names every facility and renders to a PNG.
    let svg = std::fs::read_to_string(out.join("plan.svg")).expect("svg");
    for p in placed["placements"].as_array().expect("placements") {
        assert!(svg.contains(&format!(">{}<", p["facility"].as_str().unwrap_or("?"))));
    }
    let (w, h) = png_size(&std::fs::read(out.join("plan.png")).expect("png"));
    assert!(w > 800 && h > 600, "{w}×{h}");

    // Same input, same bytes; a moved facility is drawn against the previous version.
    let again = dir.join("again.xlsx");
    export(&layout, "vistable", &again, &lib);
    assert_eq!(
        std::fs::read(&again).ok(),
        std::fs::read(out.join("plan.xlsx")).ok()
    );
    let mut before = placed.clone();
    before["placements"][0]["world_from_model"][0][3] = serde_json::json!(
        placed["placements"][0]["world_from_model"][0][3]
            .as_f64()
            .unwrap_or(0.0)
            - 2.0
    );
    let before_path = dir.join("before.json");
    std::fs::write(&before_path, before.to_string()).expect("write");
    export(
        &layout,
        "svg",
        &dir.join("moved.svg"),
        &[
            Path::new("--library"),
            &db,
            Path::new("--previous"),
            &before_path,
        ],
    );
    let moved = std::fs::read_to_string(dir.join("moved.svg")).expect("svg");
    assert!(
        moved.contains("moved (dashed: before, arrow): 1"),
        "no move in the legend"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn two_facilities_half_a_metre_apart_are_flagged_and_bad_input_exits_3() {
    let dir = scratch("export-clearance");
    let dummy = |id: &str, x: f64| {
        serde_json::json!({"facility": id, "model": "dummy", "status": "dummy",
            "world_from_model": [[1, 0, 0, x], [0, 1, 0, 2.0], [0, 0, 1, 0], [0, 0, 0, 1]],
            "position_mm": [x * 1000.0, 2000.0, 0.0], "yaw_deg": 0.0, "extent_m": [2.0, 1.0, 1.5]})
    };
    let layout = serde_json::json!({"units": "m", "placements": [dummy("F-0001", 3.0), dummy("F-0002", 5.5)]});
    let path = dir.join("tight.json");
    std::fs::write(&path, layout.to_string()).expect("write");
    let report = export(&path, "svg", &dir.join("tight.svg"), &[]);
    let k = &report["kpis"];
    assert_eq!(k["floor_source"]["kind"], "layout_extent");
    let flagged = k["below_min_clearance"].as_array().expect("pairs");
    assert_eq!(flagged.len(), 1, "{k}");
    assert!(
        (flagged[0]["clearance_m"].as_f64().unwrap_or(0.0) - 0.5).abs() < 1e-9,
        "{k}"
    );

    std::fs::write(dir.join("broken.json"), "{\"placements\": [").expect("write");
    for bad in ["broken.json", "missing.json"] {
        let out = bin()
            .arg("export")
            .arg(dir.join(bad))
            .args(["--format", "png", "--out"])
            .arg(dir.join("x.png"))
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(3), "{err}");
        assert!(err.contains(bad), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
