//! Issue 35, the planner's workbench, on the real daemon with named tokens and
//! one simulated scan: a hall of five machines in which the segmentation
//! misses the low kit tray table (`[segment] min_height_m = 0.95` drops
//! everything lower as clutter).
//!
//! - `POST /regions` around the missed table ranks `kit_tray_table` first, at
//!   its true place; a viewer is refused, a stale `If-Match` is a 412; the
//!   accepted candidate is a new facility in a `manual` version by the editor.
//! - `POST /facilities/{id}/register` gets a pose spoiled by a `PUT` back
//!   within 2 cm; accepting it through `PUT` commits it.
//! - The deviation map of a shelf swapped for its look-alike by a `PUT` shows
//!   larger distances than with its own model.
//! - In a browser (tests/browser/workbench.js, when Chromium and
//!   playwright-core are there): the region drawn on the plan, the candidate
//!   accepted, the spoiled pose re-registered and accepted, a facility dragged
//!   — each step then checked here through the API. `SCAN2TWIN_TEST_SHOTS=DIR`
//!   keeps the screenshots.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
#[path = "daemon_alerts/harness.rs"]
mod harness;

use std::path::{Path, PathBuf};
use std::time::Instant;

use common::browser;
use common::tokens;
use harness::{bin, drop_scan, Daemon};
use serde_json::{json, Value};

const VIEWER: &str = "viewer-secret-workbench-1";
const EDITOR: &str = "editor-secret-workbench-2";
const MODELS: [&str; 6] = [
    "ariac/agv.stl",
    "ariac/kit_tray_table.stl",
    "ariac/assembly_table.stl",
    "aws_warehouse/ShelfD_01.stl",
    "aws_warehouse/ShelfE_01.stl",
    "gazebo/dumpster.stl",
];
/// Where the table the segmentation misses stands (m), and a box around it.
const TABLE_XY: [f64; 2] = [10.5, 2.5];
const TABLE_BOX: [[f64; 3]; 2] = [[9.8, 1.5, -0.1], [11.3, 3.5, 2.5]];

/// The library and the scan of the hall, under `dir/input`.
fn hall(dir: &Path) -> (PathBuf, PathBuf) {
    let input = dir.join("input");
    std::fs::create_dir_all(&input).unwrap();
    let library = input.join("library.sqlite");
    drop(common::models::library_of(&library, &MODELS));
    let at = |x: f64, y: f64, turned: bool| {
        let (c, s) = if turned { (0.0, 1.0) } else { (1.0, 0.0) };
        json!([[c, -s, 0, x], [s, c, 0, y], [0, 0, 1, 0], [0, 0, 0, 1]])
    };
    let scene = json!({
        "library": library, "hall_m": [14, 10, 4],
        "placements": [
            {"model": "ShelfD_01", "world_from_model": at(4.5, 8.0, false)},
            {"model": "dumpster", "world_from_model": at(11.0, 7.0, true)},
            {"model": "agv", "world_from_model": at(3.0, 3.0, false)},
            {"model": "kit_tray_table", "world_from_model": at(TABLE_XY[0], TABLE_XY[1], true)},
            {"model": "assembly_table", "world_from_model": at(7.0, 4.5, false)}
        ],
        "stations": [[2, 5.5, 1.6], [12, 5, 1.6], [7, 1.2, 1.6], [7, 8.8, 1.6]],
        "step_deg": 0.4, "range_noise_m": 0.003, "max_range_m": 30, "seed": 3
    });
    let scene_path = input.join("scene.json");
    std::fs::write(&scene_path, scene.to_string()).unwrap();
    let scan = input.join("hall.ply");
    common::cli::run(
        bin()
            .arg("simulate")
            .arg(&scene_path)
            .arg("--out")
            .arg(&scan),
    );
    (library, scan)
}

fn config(dir: &Path, library: &Path) -> PathBuf {
    let data = dir.join("var");
    std::fs::create_dir_all(&data).unwrap();
    std::fs::copy(library, data.join("library.sqlite")).unwrap();
    let mut text = format!("data_dir = {:?}\n", data.display().to_string());
    text.push_str("[segment]\nmin_height_m = 0.95\n");
    text.push_str(&tokens::tokens_toml(&[
        ("ops-viewer", "viewer", VIEWER),
        ("planner-anna", "editor", EDITOR),
    ]));
    let cfg = dir.join("scan2twin.toml");
    std::fs::write(&cfg, text).unwrap();
    cfg
}

/// `method path` as the bearer of `token`, with a JSON body and `If-Match`
/// when given; the status and the JSON (or text).
fn call(
    d: &Daemon,
    method: &str,
    path: &str,
    token: &str,
    body: Option<Value>,
    if_match: Option<&str>,
) -> (u16, Value) {
    let body = body.map_or_else(tokens::empty, |b| tokens::json(&b));
    let headers: Vec<(&str, &str)> = if_match.map(|tag| ("If-Match", tag)).into_iter().collect();
    tokens::call(method, &d.url(path), Some(token), body, &headers)
}

fn get(d: &Daemon, path: &str) -> Value {
    let (status, v) = call(d, "GET", path, VIEWER, None, None);
    assert_eq!(status, 200, "GET {path}: {v}");
    v
}

fn xy(rows: &Value) -> [f64; 2] {
    [rows[0][3].as_f64().unwrap(), rows[1][3].as_f64().unwrap()]
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// The facility of `layout` placed with `model`.
/// The placement of `layout` whose `key` (`model`, `facility`) is `value`.
fn placement(layout: &Value, key: &str, value: &str) -> Value {
    layout["placements"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p[key] == value)
        .unwrap_or_else(|| panic!("no {key} {value} in {layout}"))
        .clone()
}

fn facility_of(layout: &Value, model: &str) -> Value {
    placement(layout, "model", model)
}

#[test]
fn a_planner_adds_a_missed_machine_re_registers_a_spoiled_one_and_sees_where_a_model_deviates() {
    let started = Instant::now();
    let dir = tempfile::tempdir().unwrap();
    let (library, scan) = hall(dir.path());
    let d = Daemon::start(&config(dir.path(), &library));
    drop_scan(&scan, &dir.path().join("var/inbox"), "hall.ply");
    let scans = d.wait_scans_finished(1, 600);
    assert_eq!(scans[0]["status"], "done", "{scans:?}");
    let layout = get(&d, "/layout");
    let models: Vec<&str> = layout["placements"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["model"].as_str().unwrap())
        .collect();
    eprintln!(
        "first scan: {models:?} ({:.1} s)",
        started.elapsed().as_secs_f64()
    );
    assert!(
        !models.contains(&"kit_tray_table"),
        "the table was to be missed: {models:?}"
    );
    assert!(
        models.contains(&"agv") && models.contains(&"ShelfD_01"),
        "{models:?}"
    );

    let region = json!({"min": TABLE_BOX[0], "max": TABLE_BOX[1]});
    the_drawn_region_ranks_the_missed_table_first(&d, &region);
    let agv = facility_of(&layout, "agv");
    let agv_id = agv["facility"].as_str().unwrap().to_string();
    let true_agv = xy(&agv["world_from_model"]);
    spoil(&d, &agv);
    let t = Instant::now();
    let (status, again) = call(
        &d,
        "POST",
        &format!("/facilities/{agv_id}/register"),
        EDITOR,
        Some(json!({})),
        None,
    );
    assert_eq!(status, 200, "{again}");
    let best = &again["candidates"][0];
    let off_cm = 100.0 * dist(xy(&best["world_from_model"]), true_agv);
    eprintln!("re-registered {agv_id}: {} first, {off_cm:.2} cm from its pose before the spoiling PUT ({:.1} s)",
        best["model"], t.elapsed().as_secs_f64());
    assert_eq!(best["model"], "agv", "{again}");
    assert!(off_cm < 2.0, "{off_cm} cm: {again}");
    a_swapped_look_alike_deviates_more(&d, &facility_of(&layout, "ShelfD_01"));

    // The browser does the committing steps; without it, the API does them.
    let browsed = browser_steps(&d, &agv_id, dir.path());
    if !browsed {
        let (status, added) = call(
            &d,
            "POST",
            "/regions/accept",
            EDITOR,
            Some(json!({
            "min": TABLE_BOX[0], "max": TABLE_BOX[1], "model": "kit_tray_table",
            "world_from_model": candidates(&d, &region)["candidates"][0]["world_from_model"]})),
            None,
        );
        assert_eq!(status, 201, "{added}");
        put_facility(
            &d,
            &agv_id,
            json!({"model": "agv", "world_from_model": best["world_from_model"]}),
        );
    }
    the_api_holds_every_step(&d, &agv_id, true_agv, browsed);
    a_pose_let_go_near_its_machine_is_re_fitted(&d, &facility_of(&layout, "dumpster"));
    eprintln!(
        "workbench test: {:.1} s in all",
        started.elapsed().as_secs_f64()
    );
}

fn candidates(d: &Daemon, region: &Value) -> Value {
    let (status, reply) = call(d, "POST", "/regions", EDITOR, Some(region.clone()), None);
    assert_eq!(status, 200, "{reply}");
    reply
}

/// Ranks, pose, roles, stale versions, filters: nothing stored.
fn the_drawn_region_ranks_the_missed_table_first(d: &Daemon, region: &Value) {
    let (status, err) = call(d, "POST", "/regions", VIEWER, Some(region.clone()), None);
    assert_eq!(status, 403, "{err}");
    let t = Instant::now();
    let reply = candidates(d, region);
    let ranked: Vec<String> = reply["candidates"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            format!(
                "{} {:.3}",
                c["model"].as_str().unwrap(),
                c["score"].as_f64().unwrap()
            )
        })
        .collect();
    eprintln!(
        "POST /regions: {ranked:?}, verdict {} ({:.1} s)",
        reply["verdict"],
        t.elapsed().as_secs_f64()
    );
    let best = &reply["candidates"][0];
    assert_eq!(best["model"], "kit_tray_table", "{reply}");
    assert_eq!(best["rank"], 1);
    let off_cm = 100.0 * dist(xy(&best["world_from_model"]), TABLE_XY);
    eprintln!("the table's candidate stands {off_cm:.2} cm from the truth");
    assert!(off_cm < 2.0, "{off_cm} cm: {reply}");
    // A filter of tags nobody has is a 400 naming it; a broken box too.
    let mut tagged = region.clone();
    tagged["filter"] = json!({"tags": ["no-such-tag"]});
    let (status, err) = call(d, "POST", "/regions", EDITOR, Some(tagged), None);
    assert_eq!(
        (status, err["error"].as_str().unwrap().contains("filter")),
        (400, true),
        "{err}"
    );
    let (status, err) = call(
        d,
        "POST",
        "/regions",
        EDITOR,
        Some(json!({"min": [1, 1, 0], "max": [2, 2, 0]})),
        None,
    );
    assert_eq!(status, 400, "{err}");
    // Accepting on a stale version changes nothing.
    let accept = json!({"min": TABLE_BOX[0], "max": TABLE_BOX[1], "model": "kit_tray_table",
        "world_from_model": best["world_from_model"]});
    let (status, err) = call(
        d,
        "POST",
        "/regions/accept",
        EDITOR,
        Some(accept),
        Some("\"v0\""),
    );
    assert_eq!(status, 412, "{err}");
}

/// `PUT /facilities/{id}` with `body` as the editor; the new layout (asserted 200).
fn put_facility(d: &Daemon, id: &str, body: Value) -> Value {
    let (status, put) = call(
        d,
        "PUT",
        &format!("/facilities/{id}"),
        EDITOR,
        Some(body),
        None,
    );
    assert_eq!(status, 200, "{put}");
    put
}

/// Moves `facility` 25 cm and turns it 12° by a `PUT` (keeping its model).
fn spoil(d: &Daemon, facility: &Value) {
    let id = facility["facility"].as_str().unwrap();
    let [x, y] = xy(&facility["world_from_model"]);
    let yaw = facility["yaw_deg"].as_f64().unwrap() + 12.0;
    let body = json!({"position_mm": [1000.0 * (x + 0.2), 1000.0 * (y - 0.15), facility["position_mm"][2]], "yaw_deg": yaw});
    put_facility(d, id, body);
}

fn a_swapped_look_alike_deviates_more(d: &Daemon, shelf: &Value) {
    let id = shelf["facility"].as_str().unwrap();
    let right = get(d, &format!("/facilities/{id}/deviation"));
    put_facility(d, id, json!({"model": "ShelfE_01"}));
    let swapped = get(d, &format!("/facilities/{id}/deviation"));
    eprintln!("deviation of {id}: ShelfD_01 mean {:.1} mm p95 {:.1} mm over {} points; look-alike ShelfE_01 mean {:.1} mm p95 {:.1} mm",
        1000.0 * right["mean_m"].as_f64().unwrap(), 1000.0 * right["p95_m"].as_f64().unwrap(), right["points"],
        1000.0 * swapped["mean_m"].as_f64().unwrap(), 1000.0 * swapped["p95_m"].as_f64().unwrap());
    assert_eq!(swapped["model"], "ShelfE_01");
    assert!(
        right["cols"].as_u64().unwrap() > 3
            && right["cells"].as_array().unwrap().iter().any(Value::is_f64)
    );
    assert!(
        swapped["mean_m"].as_f64().unwrap() > 1.5 * right["mean_m"].as_f64().unwrap(),
        "{right}\n{swapped}"
    );
    put_facility(d, id, json!({"model": "ShelfD_01"}));
}

/// After the steps (browser or API): the table is a facility by the editor,
/// the agv is back, and (browser) a `manual` move of a dragged facility.
fn the_api_holds_every_step(d: &Daemon, agv_id: &str, true_agv: [f64; 2], browsed: bool) {
    let layout = get(d, "/layout");
    let table = facility_of(&layout, "kit_tray_table");
    let off_cm = 100.0 * dist(xy(&table["world_from_model"]), TABLE_XY);
    assert!(off_cm < 2.0, "the added table is {off_cm} cm off: {table}");
    assert!(
        table["region"].as_str().unwrap().starts_with('W'),
        "{table}"
    );
    let agv = placement(&layout, "facility", agv_id);
    let back_cm = 100.0 * dist(xy(&agv["world_from_model"]), true_agv);
    eprintln!("committed: the table {off_cm:.2} cm from the truth, {agv_id} {back_cm:.2} cm from its first pose");
    assert!(back_cm < 2.0, "{back_cm} cm: {agv}");
    let versions = get(d, "/layout/versions");
    let manual: Vec<&Value> = versions
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| v["kind"] == "manual")
        .collect();
    assert!(
        manual.iter().all(|v| v["by"] == "planner-anna"),
        "{versions}"
    );
    let changes = get(d, "/changes");
    let added = changes
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["facility"] == table["facility"] && c["kind"] == "manual")
        .unwrap_or_else(|| panic!("no manual change adds {}: {changes}", table["facility"]));
    assert_eq!(added["by"], "planner-anna", "{added}");
    if browsed {
        let last = changes.as_array().unwrap().last().unwrap();
        assert_eq!(last["kind"], "manual", "the drag: {last}");
        assert!(
            last["translation_m"].as_f64().unwrap() > 0.1,
            "the drag moved it: {last}"
        );
    }
    let plan = get(d, "/layout/plan");
    assert!(
        plan["facilities"]
            .as_array()
            .unwrap()
            .iter()
            .any(|f| f["facility"] == table["facility"]),
        "{plan}"
    );
}

/// Runs tests/browser/workbench.js on the dashboard; false when skipped (no
/// Chromium or playwright-core, outside CI).
fn browser_steps(d: &Daemon, agv_id: &str, dir: &Path) -> bool {
    let Some(scripts) = browser::scripts("the browser steps") else {
        return false;
    };
    let page = format!("http://{}/", d.addr);
    let region = json!(TABLE_BOX).to_string();
    let done = browser::run_shooting(
        &scripts,
        "workbench.js",
        &page,
        &[
            ("EDITOR_TOKEN", EDITOR),
            ("REGION", &region),
            ("SPOILED", agv_id),
        ],
        dir,
    );
    assert_eq!(done["errors"], json!([]), "{done}");
    assert_eq!(done["first"], "kit_tray_table", "{done}");
    assert!(
        done["table_row"].as_bool().unwrap() && done["table_on_plan"].as_bool().unwrap(),
        "{done}"
    );
    assert!(
        done["dragged"].as_str().unwrap().contains("manual"),
        "{done}"
    );
    true
}

/// What the page sends when a drag is let go without "keep my pose": the
/// model again with the pose let go, which the edit re-fits by ICP.
fn a_pose_let_go_near_its_machine_is_re_fitted(d: &Daemon, facility: &Value) {
    let id = facility["facility"].as_str().unwrap();
    let truth = xy(&facility["world_from_model"]);
    let mut let_go = facility["world_from_model"].clone();
    let_go[0][3] = json!(truth[0] + 0.08);
    let_go[1][3] = json!(truth[1] - 0.05);
    let body = json!({"model": facility["model"], "world_from_model": let_go});
    let put = put_facility(d, id, body);
    let now = placement(&put, "facility", id);
    let off_cm = 100.0 * dist(xy(&now["world_from_model"]), truth);
    eprintln!("{id} let go 9.4 cm off, re-fitted to {off_cm:.2} cm from its place");
    assert!(off_cm < 2.0, "{off_cm} cm: {now}");
}
