//! A machine without CAD through the real binary (issue 17): registered as a
//! dummy, turned into a scanned model with `library import-from-scan
//! --facility`, then tracked through a rescan in which it moved; and the
//! refusals (a taken name, an empty box) that leave nothing behind.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::cli::{bin, run, scratch};

use std::path::{Path, PathBuf};

use serde_json::{json, Value};

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("read")).expect("json")
}

fn import(db: &Path, models: &[&str]) {
    let mut cmd = bin();
    cmd.args(["library", "import", "-q", "--db"]).arg(db);
    for m in models {
        cmd.arg(common::data(&format!("models/{m}")));
    }
    run(&mut cmd);
}

/// Simulates `placements` (model, x, y, yaw in degrees) from four stations.
fn simulate(dir: &Path, db: &Path, name: &str, placements: &[(&str, f64, f64, f64)]) -> PathBuf {
    let placements: Vec<Value> = placements
        .iter()
        .map(|(m, x, y, yaw)| {
            let (s, c) = yaw.to_radians().sin_cos();
            json!({"model": m, "world_from_model": [[c, -s, 0, x], [s, c, 0, y], [0, 0, 1, 0], [0, 0, 0, 1]]})
        })
        .collect();
    let scene = json!({
        "library": db, "hall_m": [12, 10, 4], "placements": placements,
        "stations": [[1.5, 5, 1.6], [10.5, 5, 1.6], [6, 1.2, 1.6], [6, 8.8, 1.6]],
        "step_deg": 0.25, "range_noise_m": 0.003, "max_range_m": 30, "seed": 5
    });
    let scene_path = dir.join(format!("{name}.scene.json"));
    std::fs::write(&scene_path, scene.to_string()).unwrap();
    let scan = dir.join(format!("{name}.ply"));
    run(bin()
        .arg("simulate")
        .arg(&scene_path)
        .arg("--out")
        .arg(&scan));
    scan
}

#[test]
fn a_dummy_becomes_a_scanned_model_and_is_tracked_through_a_move() {
    let dir = scratch("scanned");
    // The simulator knows every model; the site's library lacks the disposal bin.
    let (all, site) = (dir.join("all.sqlite"), dir.join("site.sqlite"));
    import(
        &all,
        &[
            "ariac/kit_tray_table.stl",
            "ariac/disposal_bin.stl",
            "ariac/parts_bin.stl",
        ],
    );
    import(&site, &["ariac/kit_tray_table.stl", "ariac/parts_bin.stl"]);
    let before = [
        ("kit_tray_table", 3.0, 3.0, 0.0),
        ("disposal_bin", 7.5, 6.5, 20.0),
        ("parts_bin", 8.5, 3.0, 0.0),
    ];
    let scan1 = simulate(&dir, &all, "first", &before);
    let layout_path = dir.join("layout.json");
    run(bin()
        .arg("register")
        .arg(&scan1)
        .arg("--library")
        .arg(&site)
        .arg("--out")
        .arg(&layout_path));
    let layout = read_json(&layout_path);
    let placements = layout["placements"].as_array().unwrap();
    assert_eq!(placements.len(), 3, "{layout}");
    let near = |p: &Value, x: f64, y: f64| {
        let mm = p["position_mm"].as_array().unwrap();
        (mm[0].as_f64().unwrap() / 1000.0 - x).hypot(mm[1].as_f64().unwrap() / 1000.0 - y) < 0.8
    };
    let dummy = placements
        .iter()
        .find(|p| near(p, 7.5, 6.5))
        .expect("the bin's facility");
    assert_eq!(dummy["model"], "dummy", "{dummy}");
    let facility = dummy["facility"].as_str().unwrap().to_string();

    // Its points become model `bin_scanned`; the layout switches to it.
    let out: Value = serde_json::from_str(&run(bin()
        .args(["library", "import-from-scan"])
        .arg(&scan1)
        .arg("--db")
        .arg(&site)
        .args(["--facility", &facility, "--layout"])
        .arg(&layout_path)
        .args(["--name", "bin_scanned"])))
    .unwrap();
    assert!(out["points"].as_u64().unwrap() > 500, "{out}");
    assert!(out["removed"]["floor"].as_u64().unwrap() > 0, "{out}");
    let file = PathBuf::from(out["file"].as_str().unwrap());
    assert!(file.is_file() && file.starts_with(&dir), "{out}");
    // The bin is 0.87 × 0.73 × 0.48 m; four stations saw most of it.
    let (l, w, h) = (
        out["model"]["length"].as_f64().unwrap(),
        out["model"]["width"].as_f64().unwrap(),
        out["model"]["height"].as_f64().unwrap(),
    );
    assert!(
        (l - 0.87).abs() < 0.1 && (w - 0.73).abs() < 0.1 && (h - 0.48).abs() < 0.05,
        "{out}"
    );
    let listed: Value = serde_json::from_str(&run(bin()
        .args(["library", "list", "--json", "--db"])
        .arg(&site)))
    .unwrap();
    let model = listed
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["name"] == "bin_scanned")
        .expect("listed");
    assert_eq!(model["tags"], json!(["scanned"]), "{model}");
    let switched = read_json(&layout_path);
    let p = switched["placements"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["facility"] == facility.as_str())
        .unwrap();
    assert_eq!(
        (&p["model"], &p["status"], &p["confirmed"]),
        (&json!("bin_scanned"), &json!("placed"), &json!(true)),
        "{p}"
    );

    // The same name again is refused, and so is a box with nothing in it;
    // neither leaves a file behind.
    for extra in [
        vec!["--facility", facility.as_str(), "--name", "bin_scanned"],
        vec!["--region", "EMPTY", "--name", "nothing_here"],
    ] {
        let regions = dir.join("empty.json");
        std::fs::write(
            &regions,
            json!({"regions": [{"id": "R1", "min": [10.5, 0.2, 1.0], "max": [11.5, 1.0, 2.0]}]})
                .to_string(),
        )
        .unwrap();
        let mut cmd = bin();
        cmd.args(["library", "import-from-scan"])
            .arg(&scan1)
            .arg("--db")
            .arg(&site);
        for a in &extra {
            if *a == "EMPTY" {
                cmd.arg(&regions);
            } else {
                cmd.arg(a);
            }
        }
        if extra[0] == "--facility" {
            cmd.arg("--layout").arg(&layout_path);
        }
        let o = cmd.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(3), "{err}");
        assert!(
            err.contains("already in the library") || err.contains("no scan points inside the box"),
            "{err}"
        );
    }
    assert!(!dir.join("scanned/nothing_here.ply").exists());

    // The bin moves 2.5 m and turns; the rescan is registered from the layout.
    let mut after = before;
    after[1] = ("disposal_bin", 5.0, 7.0, 75.0);
    let scan2 = simulate(&dir, &all, "second", &after);
    let next_path = dir.join("next.json");
    run(bin()
        .arg("register")
        .arg(&scan2)
        .arg("--library")
        .arg(&site)
        .arg("--initial")
        .arg(&layout_path)
        .arg("--out")
        .arg(&next_path));
    let next = read_json(&next_path);
    let p = next["placements"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["facility"] == facility.as_str())
        .expect("the same facility");
    assert_eq!(p["model"], "bin_scanned", "{next}");
    assert!(near(p, 5.0, 7.0), "{p}");
    let diff: Value =
        serde_json::from_str(&run(bin().arg("diff").arg(&layout_path).arg(&next_path))).unwrap();
    let changes = diff["changes"].as_array().unwrap();
    assert_eq!(changes.len(), 1, "{diff}");
    assert_eq!(
        (&changes[0]["kind"], &changes[0]["facility"]),
        (&json!("moved"), &json!(facility)),
        "{diff}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
