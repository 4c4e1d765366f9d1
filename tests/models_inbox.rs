#![allow(clippy::unwrap_used, clippy::expect_used)]
//! The model library as a service, through the real daemon: CAD files dropped
//! into the models inbox (with sidecars) are imported and found by the filter
//! with their attributes, a corrupt one is quarantined with a reason, models
//! go out as their original file, STL and GLB (read back with Python trimesh)
//! and a rendered thumbnail, the exports take the planner attributes, and a
//! changed file of a model the current layout uses becomes a new version while
//! the old layout still resolves its model.
//!
//! Needs `python3` with `trimesh`, `numpy` and `openpyxl` (`scripts/test` installs them in `target/pyenv`).

mod common;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use common::daemon::{client, drop_scan, run_ok, Daemon};

fn model(rel: &str) -> PathBuf {
    common::data(&format!("models/{rel}"))
}

/// Polls `GET path` until `done` holds (at most `secs`).
fn wait_until(d: &Daemon, path: &str, secs: u64, done: impl Fn(&Value) -> bool) -> Value {
    let deadline = Instant::now() + Duration::from_secs(secs);
    loop {
        let (_, v) = d.get(path);
        if done(&v) {
            return v;
        }
        assert!(
            Instant::now() < deadline,
            "GET {path} never got there: {v:#}"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

fn names(models: &Value) -> Vec<String> {
    models
        .as_array()
        .map(|a| {
            a.iter()
                .map(|m| m["name"].as_str().unwrap().to_string())
                .collect()
        })
        .unwrap_or_default()
}

fn bytes(d: &Daemon, path: &str) -> (u16, Vec<u8>, String) {
    let r = client().get(d.url(path)).send().unwrap();
    let status = r.status().as_u16();
    let media = r
        .headers()
        .get("content-type")
        .map(|v| v.to_str().unwrap().to_string())
        .unwrap_or_default();
    (status, r.bytes().unwrap().to_vec(), media)
}

fn python(script: &str, args: &[&Path]) -> String {
    let out = Command::new(common::tools::python())
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .expect("this test needs python3 with trimesh, numpy and openpyxl");
    assert!(
        out.status.success(),
        "python failed (pip install trimesh numpy openpyxl): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The whole event log so far (SSE replay from the start), as text.
fn events_text(d: &Daemon, until: &[&str]) -> String {
    let mut r = client()
        .get(d.url("/events"))
        .header("Last-Event-ID", "E-none")
        .send()
        .unwrap();
    let mut text = String::new();
    let mut buf = [0u8; 4096];
    while !until.iter().all(|u| text.contains(u)) {
        let n = r.read(&mut buf).unwrap();
        assert!(n > 0, "event stream ended: {text}");
        text.push_str(&String::from_utf8_lossy(&buf[..n]));
    }
    text
}

#[test]
fn stl_step_and_dae_dropped_into_the_models_inbox_are_found_with_their_attributes() {
    let data = tempfile::tempdir().unwrap();
    let d = Daemon::start(data.path(), &[]);
    let inbox = data.path().join("models-inbox");
    std::fs::write(inbox.join("_import.toml"), "tags = [\"hall-7\"]\n").unwrap();
    std::fs::write(
        inbox.join("conveyor_belt.toml"),
        "[attributes]\ntype = \"conveyor\"\ndisplay_name = \"Belt conveyor 9 m\"\nlayer = \"Logistics\"\ncolour = \"#F58518\"\nsurface_type = \"Conveyor\"\nvendor = \"ARIAC\"\n",
    )
    .unwrap();
    std::fs::write(
        inbox.join("warehouse_robot.toml"),
        "tags = [\"agv\"]\n[attributes]\ntype = \"agv\"\n",
    )
    .unwrap();
    drop_scan(
        &model("ariac/conveyor_belt.stl"),
        &inbox,
        "conveyor_belt.stl",
    );
    drop_scan(&model("step/abc-0035.step"), &inbox, "abc-0035.step");
    drop_scan(
        &model("gazebo/warehouse_robot.dae"),
        &inbox,
        "warehouse_robot.dae",
    );
    std::fs::write(
        inbox.join("broken.stl.part"),
        b"solid broken\nfacet normal 0 0 banana\n",
    )
    .unwrap();
    std::fs::rename(inbox.join("broken.stl.part"), inbox.join("broken.stl")).unwrap();

    let models = wait_until(&d, "/models", 120, |v| names(v).len() == 3);
    assert_eq!(
        names(&models),
        ["abc-0035", "conveyor_belt", "warehouse_robot"]
    );
    let reason_file = data.path().join("quarantine/models/broken.stl.reason.txt");
    let deadline = Instant::now() + Duration::from_secs(30);
    while !reason_file.exists() {
        assert!(Instant::now() < deadline, "broken.stl was not quarantined");
        std::thread::sleep(Duration::from_millis(200));
    }
    let reason = std::fs::read_to_string(&reason_file).unwrap();
    assert!(
        reason.contains("broken.stl") && reason.len() > 20,
        "{reason}"
    );
    assert!(data.path().join("quarantine/models/broken.stl").is_file());
    for f in [
        "conveyor_belt.stl",
        "abc-0035.step",
        "warehouse_robot.dae",
        "conveyor_belt.toml",
        "broken.stl",
    ] {
        assert!(!inbox.join(f).exists(), "{f} is still in the inbox");
    }
    assert!(
        inbox.join("_import.toml").exists(),
        "the folder's sidecar stays"
    );

    // The filter finds them by attributes, with the computed metadata.
    let (status, found) = d.send(
        "POST",
        "/models/filter",
        r#"{"attributes": {"type": "conveyor"}}"#,
        "application/json",
    );
    assert_eq!(status, 200, "{found}");
    assert_eq!(names(&found), ["conveyor_belt"]);
    let belt = &found[0];
    assert!(
        (belt["length"].as_f64().unwrap() - 9.0).abs() < 0.05,
        "{belt}"
    );
    assert_eq!(belt["attributes"]["layer"], "Logistics");
    assert_eq!(belt["attributes"]["colour"], "#F58518");
    assert_eq!(belt["attributes"]["vendor"], "ARIAC");
    assert_eq!(belt["tags"], json!(["hall-7"]));
    let store = std::fs::canonicalize(data.path().join("models")).unwrap();
    assert!(
        Path::new(belt["path"].as_str().unwrap()).starts_with(&store),
        "{belt}"
    );
    // The DAE was in millimetres: its height is metres after import (MANIFEST: 1.41 m).
    let (_, agv) = d.send(
        "POST",
        "/models/filter",
        r#"{"filters": [{"criterion": "height", "value": 1.41, "tolerance": 0.02}], "attributes": {"type": "agv"}, "tags": ["agv", "hall-7"]}"#,
        "application/json",
    );
    assert_eq!(names(&agv), ["warehouse_robot"], "{agv}");
    let (_, step) = d.get("/models/abc-0035");
    assert!(step["format"].as_str().unwrap().contains("STEP"), "{step}");
    assert!(step["triangles"].as_u64().unwrap() > 100, "{step}");

    // Attributes through the API and the CLI.
    let (status, put) = d.send(
        "PUT",
        "/models/conveyor_belt",
        r#"{"attributes": {"layer": "Line 3", "vendor": null}}"#,
        "application/json",
    );
    assert_eq!(status, 200, "{put}");
    assert_eq!(put["attributes"]["layer"], "Line 3");
    assert!(put["attributes"].get("vendor").is_none(), "{put}");
    let (status, bad) = d.send(
        "PUT",
        "/models/conveyor_belt",
        r#"{"attributes": {"colour": "orange"}}"#,
        "application/json",
    );
    assert_eq!(status, 400, "{bad}");
    assert!(bad["error"].as_str().unwrap().contains("#RRGGBB"), "{bad}");
    let db = data.path().join("library.sqlite");
    run_ok(&[
        "library".as_ref(),
        "set".as_ref(),
        "--db".as_ref(),
        db.as_os_str(),
        "abc-0035".as_ref(),
        "type=machine_tool".as_ref(),
        "layer=Machining".as_ref(),
    ]);
    let (_, tools) = d.send(
        "POST",
        "/models/filter",
        r#"{"attributes": {"type": "machine_tool"}}"#,
        "application/json",
    );
    assert_eq!(names(&tools), ["abc-0035"]);

    // Models out: the original, STL (z up) and GLB (y up) in metres.
    let (status, original, _) = bytes(&d, "/models/abc-0035/file");
    assert_eq!(status, 200);
    assert_eq!(
        original,
        std::fs::read(model("step/abc-0035.step")).unwrap()
    );
    let out = tempfile::tempdir().unwrap();
    let (status, glb, media) = bytes(&d, "/models/warehouse_robot/file?format=glb");
    assert_eq!((status, media.as_str()), (200, "model/gltf-binary"));
    let glb_path = out.path().join("robot.glb");
    std::fs::write(&glb_path, &glb).unwrap();
    let (_, stl, _) = bytes(&d, "/models/warehouse_robot/file?format=stl");
    let stl_path = out.path().join("robot.stl");
    std::fs::write(&stl_path, &stl).unwrap();
    let extents = python(
        "import sys, trimesh\nfor p in sys.argv[1:]:\n    m = trimesh.load(p, force='mesh')\n    print(' '.join('%.4f' % e for e in m.extents), len(m.faces))",
        &[&glb_path, &stl_path],
    );
    let rows: Vec<Vec<f64>> = extents
        .lines()
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    let (_, robot) = d.get("/models/warehouse_robot");
    let b = &robot["bounds"];
    let ext: Vec<f64> = (0..3)
        .map(|k| b["max"][k].as_f64().unwrap() - b["min"][k].as_f64().unwrap())
        .collect();
    // GLB is y up: (x, y, z) ↦ (x, z, −y); STL keeps z up.
    for (got, want) in rows[0].iter().zip([ext[0], ext[2], ext[1]]) {
        assert!(
            (got - want).abs() < 2e-3,
            "GLB extents {:?} vs model {ext:?}",
            rows[0]
        );
    }
    for (got, want) in rows[1].iter().zip(&ext) {
        assert!(
            (got - want).abs() < 2e-3,
            "STL extents {:?} vs model {ext:?}",
            rows[1]
        );
    }
    assert!(
        (rows[0][1] - 1.41).abs() < 0.01,
        "the robot is 1.41 m tall along GLB's y: {:?}",
        rows[0]
    );
    assert_eq!(rows[0][3] as u64, robot["triangles"].as_u64().unwrap());
    let (status, err) = d.get("/models/warehouse_robot/file?format=obj");
    assert_eq!(status, 400, "{err}");

    // Thumbnails: real renders, 256 px, the model in colour on a plain background.
    for name in ["conveyor_belt", "abc-0035", "warehouse_robot"] {
        let (status, png, media) = bytes(&d, &format!("/models/{name}/thumbnail"));
        assert_eq!((status, media.as_str()), (200, "image/png"), "{name}");
        let keep = std::env::temp_dir().join(format!("scan2twin-thumbnail-{name}.png"));
        std::fs::write(&keep, &png).unwrap();
        let pixmap = resvg::tiny_skia::Pixmap::decode_png(&png).unwrap();
        assert_eq!((pixmap.width(), pixmap.height()), (256, 256));
        let px = pixmap.pixels();
        let background = px[0];
        let drawn = px.iter().filter(|p| **p != background).count();
        assert!(
            drawn > 2000 && drawn < 60_000,
            "{name}: {drawn} pixels drawn"
        );
        let mut shades: Vec<u8> = px.iter().map(|p| p.blue()).collect();
        shades.sort();
        shades.dedup();
        assert!(
            shades.len() > 20,
            "{name}: only {} shades: not a shaded render",
            shades.len()
        );
    }

    // The import and the quarantine went out on the event stream.
    let log = events_text(&d, &["\"model_failed\"", "\"name\":\"warehouse_robot\""]);
    assert_eq!(
        log.matches("\"type\":\"model_imported\"").count(),
        3,
        "{log}"
    );
    assert!(log.contains("broken.stl"), "{log}");
}

#[test]
fn a_changed_file_of_a_model_in_use_becomes_a_new_version_and_the_old_layout_still_resolves() {
    let data = tempfile::tempdir().unwrap();
    let d = Daemon::start(data.path(), &[]);
    let inbox = data.path().join("models-inbox");
    std::fs::write(
        inbox.join("_import.toml"),
        "[attributes]\ntype = \"store\"\ndisplay_name = \"Waste container\"\nlayer = \"Disposal\"\ncolour = \"#54A24B\"\nsurface_type = \"Logistics area\"\nplantsim_class = \".UserObjects.Container\"\n",
    )
    .unwrap();
    drop_scan(&model("gazebo/dumpster.stl"), &inbox, "dumpster.stl");
    wait_until(&d, "/models", 60, |v| names(v) == ["dumpster"]);

    // A scan of a hall with that model, processed by the daemon.
    let work = tempfile::tempdir().unwrap();
    let scan = work.path().join("hall.ply");
    let db = data.path().join("library.sqlite");
    common::halls::small_hall(&db, 1, "0.5", &scan);
    drop_scan(&scan, &data.path().join("inbox"), "hall.ply");
    let scans = d.wait_for_scans(1, 300);
    assert_eq!(scans[0]["status"], "done", "{scans:#?}");
    let (_, layout) = d.get("/layout");
    let placed: Vec<&Value> = layout["placements"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["model"] == "dumpster")
        .collect();
    assert_eq!(placed.len(), 1, "{layout:#}");
    let facility = placed[0]["facility"].as_str().unwrap().to_string();

    // The exports take name, layer, colour, surface type and class from the attributes.
    let (status, csv, _) = bytes(&d, "/layout/export?format=plantsim&file=layout.csv");
    assert_eq!(status, 200);
    let csv = String::from_utf8(csv).unwrap();
    let row = csv.lines().find(|l| l.starts_with(&facility)).unwrap();
    assert!(
        row.starts_with(&format!(
            "{facility},dumpster,store,.UserObjects.Container,"
        )),
        "{csv}"
    );
    assert!(row.ends_with(",Waste container"), "{csv}");
    let (status, xlsx, _) = bytes(&d, "/layout/export?format=vistable");
    assert_eq!(status, 200);
    let xlsx_path = work.path().join("layout.xlsx");
    std::fs::write(&xlsx_path, xlsx).unwrap();
    let cells = python(
        "import sys, openpyxl\nws = openpyxl.load_workbook(sys.argv[1])['Layout']\nh = [c.value for c in ws[1]]\nfor r in ws.iter_rows(min_row=2, values_only=True):\n    print('|'.join(str(r[h.index(k)]) for k in ['ID', 'Name', 'Surface type', 'Layer', 'Colour']))",
        &[&xlsx_path],
    );
    assert!(
        cells
            .lines()
            .any(|l| l == format!("{facility}|Waste container|Logistics area|Disposal|#54A24B")),
        "{cells}"
    );

    // A changed file under the same name: a new version, the old one kept.
    drop_scan(&model("gazebo/trash_can.stl"), &inbox, "dumpster.stl");
    let models = wait_until(&d, "/models", 60, |v| names(v) == ["dumpster@2"]);
    assert_eq!(models[0]["version"], 2);
    assert_eq!(
        models[0]["attributes"]["layer"], "Disposal",
        "attributes carry over"
    );
    assert!(
        (models[0]["height"].as_f64().unwrap() - 0.737).abs() < 0.01,
        "{models}"
    );
    let (status, old) = d.get("/models/dumpster");
    assert_eq!(status, 200);
    assert_eq!(old["retired"], true);
    assert_eq!(old["superseded_by"], "dumpster@2");
    assert!(
        (old["height"].as_f64().unwrap() - 1.77).abs() < 0.02,
        "{old}"
    );
    // The layout and the history still name the version they used, and it resolves.
    let (_, layout) = d.get("/layout");
    assert!(layout["placements"]
        .as_array()
        .unwrap()
        .iter()
        .any(|p| p["model"] == "dumpster"));
    let (_, history) = d.get(&format!("/facilities/{facility}/history"));
    let used = history["history"][0]["placement"]["model"]
        .as_str()
        .unwrap_or_else(|| panic!("{history:#}"))
        .to_string();
    assert_eq!(used, "dumpster", "{history:#}");
    let (status, stl, _) = bytes(&d, &format!("/models/{used}/file?format=stl"));
    assert_eq!(status, 200);
    assert_eq!(
        stl.len(),
        84 + 50 * old["triangles"].as_u64().unwrap() as usize
    );
    let (status, _, _) = bytes(&d, "/layout/export?format=vistable");
    assert_eq!(status, 200);
    // A rescan still tracks the facility with the retired version it was placed
    // with (kept in the model bank, never proposed for new regions).
    drop_scan(&scan, &data.path().join("inbox"), "hall-again.ply");
    let scans = d.wait_for_scans(2, 300);
    assert!(scans.iter().all(|s| s["status"] == "done"), "{scans:#?}");
    let (_, layout) = d.get("/layout");
    let kept = layout["placements"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["facility"] == facility.as_str())
        .unwrap_or_else(|| panic!("{layout:#}"));
    assert_eq!(
        (kept["model"].as_str(), kept["status"].as_str()),
        (Some("dumpster"), Some("placed")),
        "{kept:#}"
    );

    // Removing: refused for the model the current layout places, naming the facility.
    let (status, refused) = d.send("DELETE", "/models/dumpster", "", "application/json");
    assert_eq!(status, 409, "{refused}");
    assert!(
        refused["error"].as_str().unwrap().contains(&facility),
        "{refused}"
    );
    let (status, removed) = d.send("DELETE", "/models/dumpster@2", "", "application/json");
    assert_eq!(status, 200, "{removed}");
    assert_eq!(removed["outcome"], "removed");
    let (status, _) = d.get("/models/dumpster@2");
    assert_eq!(status, 404);
}
