//! Two sites in one daemon (issue 32), the real binary on port 0: a scan
//! dropped in each site's inbox becomes that site's layout, right and apart
//! from the other's; events carry their site; `/api/v1/sites/{site}/…`
//! addresses a site and the unprefixed routes the default one (the first
//! `[[sites]]`, given here as `SCAN2TWIN_SITES`); the dashboard in headless
//! Chromium shows both sites' overview, switches to the second site and, with
//! a token limited to it, shows only that site (tests/browser/sites.js).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::time::{Duration, Instant};

use common::daemon::{client, drop_scan, Daemon};
use serde_json::Value;

fn placements(v: &Value) -> Vec<Value> {
    v["placements"].as_array().cloned().unwrap_or_default()
}

/// Every true machine of `truth` (a `.gt.json`) has a facility of its model
/// within 2 m in `layout` (a symmetric model's origin may sit across its
/// footprint), and the layout holds no other facility.
fn matches_truth(layout: &Value, truth: &Path) -> bool {
    let truth: Value = serde_json::from_str(&std::fs::read_to_string(truth).unwrap()).unwrap();
    let (want, got) = (placements(&truth), placements(layout));
    let xy = |p: &Value| {
        let m = &p["world_from_model"];
        [
            m[0][3].as_f64().unwrap_or(f64::NAN),
            m[1][3].as_f64().unwrap_or(f64::NAN),
        ]
    };
    want.len() == got.len()
        && want.iter().all(|t| {
            got.iter().any(|g| {
                let (a, b) = (xy(t), xy(g));
                g["model"] == t["model"] && (a[0] - b[0]).hypot(a[1] - b[1]) < 2.0
            })
        })
}

/// Polls `/sites/{site}/scans` until one scan is done (at most 120 s).
fn wait_done(daemon: &Daemon, site: &str) -> Value {
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let (_, scans) = daemon.get(&format!("/sites/{site}/scans"));
        if let Some(done) = scans
            .as_array()
            .and_then(|a| a.iter().find(|s| s["status"] == "done"))
        {
            return done.clone();
        }
        assert!(Instant::now() < deadline, "{site}: no scan done: {scans:#}");
        std::thread::sleep(Duration::from_millis(250));
    }
}

/// The events `GET {path}` replays from the first one (`Last-Event-ID`),
/// read until one of type `until` came (at most 200 lines).
fn replayed_events(daemon: &Daemon, path: &str, until: &str) -> Vec<Value> {
    let response = client()
        .get(daemon.url(path))
        .bearer_auth("fleet-secret")
        .header("Last-Event-ID", "E-00000000")
        .send()
        .unwrap();
    assert_eq!(response.status(), 200);
    let mut events = Vec::new();
    for line in BufReader::new(response).lines().take(200) {
        let line = line.unwrap();
        if let Some(data) = line.strip_prefix("data:") {
            let event: Value = serde_json::from_str(data.trim()).unwrap();
            let done = event["type"] == until;
            events.push(event);
            if done {
                break;
            }
        }
    }
    events
}

#[test]
fn two_sites_each_get_their_own_layout_events_and_routes() {
    let dir = tempfile::tempdir().unwrap();
    let library = dir.path().join("library.sqlite");
    common::halls::three_models(&library);
    let (scan_a, scan_b) = (dir.path().join("a.ply"), dir.path().join("b.ply"));
    common::halls::small_hall_seeded(&library, 2, 5, "0.6", &scan_a);
    common::halls::small_hall_seeded(&library, 1, 11, "0.6", &scan_b);
    let data = dir.path().join("var");
    std::fs::create_dir_all(&data).unwrap();
    std::fs::copy(&library, data.join("library.sqlite")).unwrap();
    let inbox_a = dir.path().join("inbox-augsburg");
    // An overdue watch on each: Augsburg's is long, Pilsen's runs out at once.
    let sites = serde_json::json!([
        {"id": "augsburg-hall-3", "inbox": inbox_a, "schedule": {"overdue_after": "1h"}},
        {"id": "pilsen", "schedule": {"overdue_after": "2s"}},
    ]);
    // An editor token limited to one site, and a viewer of every site (reads stay public).
    let secret = dir.path().join("pilsen-token");
    std::fs::write(&secret, "pilsen-secret\n").unwrap();
    let fleet = dir.path().join("fleet-token");
    std::fs::write(&fleet, "fleet-secret\n").unwrap();
    let tokens = serde_json::json!([
        {"name": "pilsen-editor", "role": "editor", "token_file": secret, "sites": ["pilsen"]},
        {"name": "fleet-viewer", "role": "viewer", "token_file": fleet},
    ]);
    let env = [
        ("SCAN2TWIN_SITES", sites.to_string()),
        ("SCAN2TWIN_SERVER_TOKENS", tokens.to_string()),
    ];
    let env: Vec<(&str, &str)> = env.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let daemon = Daemon::start(&data, &env);
    drop_scan(&scan_a, &inbox_a, "a.ply");
    // A site without `inbox` watches <data_dir>/inbox/<id>.
    drop_scan(&scan_b, &data.join("inbox").join("pilsen"), "b.ply");
    let done_a = wait_done(&daemon, "augsburg-hall-3");
    let done_b = wait_done(&daemon, "pilsen");
    assert_eq!(
        (done_a["site"].as_str(), done_a["file_name"].as_str()),
        (Some("augsburg-hall-3"), Some("a.ply"))
    );
    assert_eq!(
        (done_b["site"].as_str(), done_b["file_name"].as_str()),
        (Some("pilsen"), Some("b.ply"))
    );

    // Each site's layout is its own hall's, and only its own.
    let (status, layout_a) = daemon.get("/sites/augsburg-hall-3/layout");
    assert_eq!(status, 200, "{layout_a}");
    assert!(
        matches_truth(&layout_a, &dir.path().join("a.gt.json")),
        "{layout_a:#}"
    );
    let (_, layout_b) = daemon.get("/sites/pilsen/layout");
    assert!(
        matches_truth(&layout_b, &dir.path().join("b.gt.json")),
        "{layout_b:#}"
    );
    assert_eq!(layout_b["scan"]["id"], done_b["id"]);
    let (_, facilities_b) = daemon.get("/sites/pilsen/facilities");
    assert_eq!(
        facilities_b.as_array().map(Vec::len),
        Some(1),
        "{facilities_b:#}"
    );
    let (_, versions_a) = daemon.get("/sites/augsburg-hall-3/layout/versions");
    assert_eq!(
        versions_a.as_array().map(Vec::len),
        Some(1),
        "{versions_a:#}"
    );

    // The unprefixed routes address the default site (the first listed).
    let (_, unprefixed) = daemon.get("/layout");
    assert_eq!(unprefixed["version"], layout_a["version"]);
    assert_eq!(daemon.get("/scans").1.as_array().map(Vec::len), Some(1));
    let other = format!(
        "/sites/augsburg-hall-3/scans/{}",
        done_b["id"].as_str().unwrap()
    );
    assert_eq!(
        daemon.get(&other).0,
        404,
        "another site's scan is not found"
    );

    // An unknown site is a 404 naming it; the overview lists both.
    let (status, err) = daemon.get("/sites/nowhere/layout");
    assert_eq!(status, 404);
    let text = err["error"].as_str().unwrap_or("");
    assert!(
        text.contains("\"nowhere\"") && text.contains("pilsen"),
        "{err}"
    );
    let (_, overview) = daemon.get("/sites");
    let ids: Vec<&str> = overview
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|s| s["id"].as_str())
        .collect();
    assert_eq!(ids, ["augsburg-hall-3", "pilsen"]);
    assert_eq!(overview[1]["last_scan"]["id"], done_b["id"]);
    assert_eq!(overview[0]["default"], true);

    // The limited token may edit its site only (403 naming the site elsewhere).
    let put = |path: &str| {
        let r = client()
            .put(daemon.url(path))
            .bearer_auth("pilsen-secret")
            .header("content-type", "application/json")
            .body(r#"{"confirm": true}"#)
            .send()
            .unwrap();
        (r.status().as_u16(), r.text().unwrap())
    };
    let (status, text) = put("/sites/augsburg-hall-3/facilities/F-0001");
    assert_eq!(status, 403, "{text}");
    assert!(
        text.contains("augsburg-hall-3") && text.contains("pilsen-editor"),
        "{text}"
    );
    assert_eq!(
        put("/facilities/F-0001").0,
        403,
        "unprefixed is the default site"
    );
    let (status, text) = put("/sites/pilsen/facilities/F-0001");
    assert_eq!(status, 200, "{text}");

    // Events carry their site, and a site's stream holds only its own.
    let events = replayed_events(&daemon, "/sites/pilsen/events", "scan_done");
    assert!(
        events.iter().any(|e| e["type"] == "scan_done"),
        "{events:#?}"
    );
    for e in &events {
        assert_eq!(e["site"], "pilsen", "{e}");
        assert!(e["scan"].is_null() || e["scan"] == done_b["id"], "{e}");
    }
    let events = replayed_events(&daemon, "/events", "scan_done");
    assert!(
        events.iter().all(|e| e["site"] == "augsburg-hall-3"),
        "{events:#?}"
    );
    dashboard_steps(&daemon, dir.path());
}

/// The facility ids of `site`'s current layout and its version number.
fn current(daemon: &Daemon, site: &str) -> (Vec<String>, i64) {
    let (status, layout) = daemon.get(&format!("/sites/{site}/layout"));
    assert_eq!(status, 200, "{layout}");
    let mut ids: Vec<String> = placements(&layout)
        .iter()
        .filter_map(|p| p["facility"].as_str().map(String::from))
        .collect();
    ids.sort();
    (ids, layout["version"]["version"].as_i64().unwrap())
}

/// The dashboard's sites in headless Chromium (tests/browser/sites.js):
/// skipped (outside CI) without Chromium.
fn dashboard_steps(daemon: &Daemon, dir: &Path) {
    let Some(scripts) = common::browser::scripts("the dashboard's sites") else {
        return;
    };
    // Pilsen's 2 s watch has run out since its scan (bounded: 10 s).
    let deadline = Instant::now() + Duration::from_secs(10);
    while daemon.get("/sites/pilsen").1["overdue"] != true {
        assert!(Instant::now() < deadline, "pilsen never overdue");
        std::thread::sleep(Duration::from_millis(200));
    }
    let (_, api) = daemon.get("/sites");
    let shots = [dir.join("sites.png"), dir.join("sites-second.png")];
    let page = daemon.base.trim_end_matches("/api/v1").to_string() + "/";
    let t = Instant::now();
    let done = common::browser::run(
        &scripts,
        "sites.js",
        &[page.as_ref(), shots[0].as_ref(), shots[1].as_ref()],
        &[
            ("FLEET_TOKEN", "fleet-secret"),
            ("SITE_TOKEN", "pilsen-secret"),
        ],
        |_| {},
    );
    eprintln!("the dashboard's sites: {:.1} s", t.elapsed().as_secs_f64());
    common::browser::keep_shots(&shots);
    assert_eq!(done["errors"], serde_json::json!([]), "{done}");
    assert_eq!(
        done["fleet"], "signed in as fleet-viewer (viewer)",
        "{done}"
    );
    overview_is_the_apis(&done, &api);
    let (ids_a, version_a) = current(daemon, "augsburg-hall-3");
    let (ids_b, version_b) = current(daemon, "pilsen");
    assert_ne!(ids_a, ids_b, "the two halls differ");
    // First the default site, then the one clicked: its URL, layout and plan.
    let sorted = |v: &Value| {
        let mut ids: Vec<String> = serde_json::from_value(v.clone()).unwrap_or_default();
        ids.sort();
        ids
    };
    let shows = |panels: &Value, ids: &[String], version: i64| {
        assert_eq!(sorted(&panels["facilities"]), ids, "the table: {panels}");
        assert_eq!(sorted(&panels["plan"]), ids, "the plan: {panels}");
        let text = panels["version"].as_str().unwrap_or("");
        assert!(text.starts_with(&format!("v{version} ")), "{panels}");
    };
    for key in ["first", "back"] {
        shows(&done[key], &ids_a, version_a);
        assert_eq!(done[key]["picker"], "augsburg-hall-3", "{key}: {done}");
    }
    assert_eq!(
        done["back"]["search"], "",
        "back to the page as it opened: {done}"
    );
    // The header's figures are the site's own (GET /health counts the fleet's).
    let summary_of = |panels: &Value| {
        let summary = panels["summary"].as_str().unwrap_or("").to_string();
        assert!(summary.starts_with("pilsen: layout v"), "{panels}");
    };
    for key in ["second", "forward", "reloaded"] {
        let panels = &done[key];
        shows(panels, &ids_b, version_b);
        summary_of(panels);
        assert_eq!(panels["search"], "?site=pilsen", "{key}: {panels}");
        assert_eq!(panels["picker"], "pilsen", "{key}: {panels}");
    }
    assert_eq!(done["current"], serde_json::json!(["pilsen"]), "{done}");
    // The limited token: its site only, no overview, no picker; a link to another site says why.
    assert_eq!(done["limited"], "signed in as pilsen-editor (editor)");
    for key in ["limited_panels", "refused"] {
        let panels = &done[key];
        shows(panels, &ids_b, version_b);
        summary_of(panels);
        assert_eq!(panels["overview"], false, "{key}: {panels}");
        assert_eq!(panels["picker"], Value::Null, "{key}: {panels}");
    }
    let refused = done["refused"]["message"].as_str().unwrap_or("");
    assert!(
        refused.contains("\"augsburg-hall-3\"") && refused.contains("pilsen-editor"),
        "{done}"
    );
    assert_eq!(done["refused"]["search"], "?site=pilsen", "{done}");
    assert_eq!(done["limited_panels"]["message"], Value::Null, "{done}");
}

/// The overview's rows say what `GET /sites` says.
fn overview_is_the_apis(done: &Value, api: &Value) {
    let rows = done["sites"].as_array().unwrap();
    let api = api.as_array().unwrap();
    assert_eq!(rows.len(), api.len(), "{done}");
    assert_eq!(
        done["picker"],
        serde_json::json!(["augsburg-hall-3", "pilsen"])
    );
    for (row, site) in rows.iter().zip(api) {
        assert_eq!(row["site"], site["id"], "{row}");
        assert_eq!(row["last_scan"], site["last_scan"]["id"], "{row}");
        assert_eq!(row["status"], "done", "{row}");
        assert_eq!(row["layout"], format!("v{}", site["version"]), "{row}");
        assert_eq!(row["facilities"], site["facilities"], "{row}");
        assert_eq!(row["changes_this_week"], site["changes_this_week"], "{row}");
    }
    assert!(
        rows[0]["watch"]
            .as_str()
            .unwrap()
            .starts_with("on time (1h)"),
        "{done}"
    );
    assert!(
        rows[1]["watch"]
            .as_str()
            .unwrap()
            .starts_with("overdue (2s)"),
        "{done}"
    );
    assert_eq!(
        rows[0]["current"], true,
        "the default site opens first: {done}"
    );
}
