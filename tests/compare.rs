//! Issue 34, the planners' round trip: a layout exported to a planner's format,
//! edited there with that format's own library (openpyxl, ezdxf, plain JSON) —
//! three facilities moved or turned, one deleted — and `compare`d against the
//! layout: exactly those three deviate, by the edit (within 1 mm / 0.1°), the
//! deleted one is unplanned, nothing else. Also: the Plant Simulation CSV comes
//! back unchanged, and a plan that cannot be read exits 3 naming the file.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
#[path = "planning/fixture.rs"]
mod fixture;

use std::ffi::OsStr;
use std::path::Path;

use common::cli::{bin, run, scratch};
use serde_json::{json, Value};

/// F-0002 moved and turned, F-0003 moved, F-0004 turned (mm, mm, °); F-0006 deleted.
const MOVES: [(&str, [f64; 3]); 3] = [
    ("F-0002", [250.0, -120.0, 5.0]),
    ("F-0003", [-75.5, 0.0, 0.0]),
    ("F-0004", [0.0, 0.0, 2.5]),
];
const DELETED: &str = "F-0006";

fn compare(planned: &Path, hall: &fixture::Hall, extra: &[&OsStr]) -> Value {
    let mut cmd = bin();
    cmd.arg("compare")
        .arg(planned)
        .arg(&hall.layout)
        .arg("--library")
        .arg(&hall.library)
        .args(extra);
    serde_json::from_str(&run(&mut cmd)).expect("compare prints its report")
}

/// Exports the hall as `file`, edits it, compares, and holds the report to the edit.
fn round_trip(name: &str, format: &str, file: &str) {
    let dir = scratch(name);
    let hall = fixture::hall(&dir);
    let exported = dir.join(file);
    if format == "layout" {
        std::fs::copy(&hall.layout, &exported).expect("copy layout");
    } else {
        fixture::export(&hall, format, &exported, &[]);
    }
    let edits = json!({"move": MOVES.iter().map(|(id, d)| (id.to_string(), json!(d))).collect::<serde_json::Map<_, _>>(),
        "delete": [DELETED]});
    let edits_path = dir.join("edits.json");
    std::fs::write(&edits_path, edits.to_string()).expect("write edits");
    let edited = dir.join(format!("edited-{file}"));
    fixture::python_check(
        "edit_plan.py",
        &[
            exported.as_os_str(),
            edited.as_os_str(),
            edits_path.as_os_str(),
        ],
    );
    let svg = dir.join("overlay.svg");
    let report = compare(&edited, &hall, &[OsStr::new("--svg"), svg.as_os_str()]);
    let s = &report["summary"];
    let n = fixture::FACILITIES.len() + 1;
    assert_eq!(
        (
            s["deviates"].as_u64(),
            s["unplanned"].as_u64(),
            s["missing"].as_u64(),
            s["other_model"].as_u64(),
            s["matched"].as_u64()
        ),
        (Some(3), Some(1), Some(0), Some(0), Some(n as u64 - 4)),
        "{name}: {s}"
    );
    let entries = report["facilities"].as_array().expect("facilities");
    let mut worst = (0.0f64, 0.0f64);
    for e in entries {
        let id = e["facility"].as_str().unwrap_or("?");
        match e["kind"].as_str() {
            Some("deviates") => {
                let (_, d) = MOVES
                    .iter()
                    .find(|(m, _)| *m == id)
                    .unwrap_or_else(|| panic!("{name}: {id} deviates, not edited"));
                let dev = &e["deviation"];
                let (err_mm, err_deg) = common::deviation::edit_error(dev, *d);
                worst = (worst.0.max(err_mm), worst.1.max(err_deg));
                assert!(
                    err_mm < 1.0 && err_deg < 0.1,
                    "{name}: {id} deviates by {dev}, the edit was {d:?}"
                );
                assert_eq!(e["matched_by"], "id", "{name}: {e}");
            }
            Some("unplanned") => assert_eq!(id, DELETED, "{name}: {e}"),
            Some("matched") => {
                let dev = &e["deviation"];
                assert!(
                    dev["translation_mm"].as_f64().unwrap() < 1.0
                        && dev["rotation_deg"].as_f64().unwrap() < 0.01,
                    "{name}: {e}"
                );
            }
            other => panic!("{name}: unexpected {other:?}: {e}"),
        }
    }
    eprintln!(
        "{name}: 3 deviations, worst {:.2e} mm / {:.2e}° from the edit; 1 unplanned; {} matched",
        worst.0,
        worst.1,
        n - 4
    );
    let overlay = std::fs::read_to_string(&svg).expect("overlay svg");
    assert!(
        overlay.contains("stroke-dasharray=\"8 5\"") && overlay.contains(">F-0002<"),
        "{name}: overlay"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_edited_vistable_sheet_compares_to_exactly_its_edits() {
    round_trip("compare-xlsx", "vistable", "plan.xlsx");
}

#[test]
fn an_edited_dxf_compares_to_exactly_its_edits() {
    round_trip("compare-dxf", "dxf", "plan.dxf");
}

#[test]
fn an_edited_layout_json_compares_to_exactly_its_edits() {
    round_trip("compare-json", "layout", "plan.json");
}

#[test]
fn the_plantsim_csv_comes_back_unchanged_and_bad_plans_exit_3() {
    let dir = scratch("compare-csv");
    let hall = fixture::hall(&dir);
    let csv = dir.join("plant.csv");
    fixture::export(&hall, "plantsim", &csv, &[]);
    let png = dir.join("overlay.png");
    let report = compare(&csv, &hall, &[OsStr::new("--png"), png.as_os_str()]);
    assert_eq!(
        report["summary"]["matched"].as_u64(),
        Some(fixture::FACILITIES.len() as u64 + 1),
        "{}",
        report["summary"]
    );
    assert_eq!(report["plan_format"], "plantsim");
    assert!(std::fs::read(&png).expect("png").starts_with(b"\x89PNG"));
    // A plan shifted by a site origin comes back in place.
    let shifted = compare(
        &csv,
        &hall,
        &[OsStr::new("--site-origin-mm"), OsStr::new("0,0,0")],
    );
    assert_eq!(shifted["summary"], report["summary"]);

    std::fs::write(dir.join("broken.xlsx"), b"PK not a workbook").expect("write");
    std::fs::write(
        dir.join("broken.csv"),
        "facility,model,x_mm,y_mm\nF-1,press,12,abc\n",
    )
    .expect("write");
    std::fs::write(dir.join("plan.txt"), "x").expect("write");
    for (bad, says) in [
        ("broken.xlsx", "XLSX"),
        ("broken.csv", "line 2"),
        ("plan.txt", "unknown plan format"),
        ("missing.dxf", "missing.dxf"),
    ] {
        let out = bin()
            .arg("compare")
            .arg(dir.join(bad))
            .arg(&hall.layout)
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(3), "{bad}: {err}");
        assert!(err.contains(bad) && err.contains(says), "{bad}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
