//! Issue 34 over HTTP: planned layouts in the daemon (`POST /plans`, `GET
//! /plans`, `GET /plans/{id}`, `DELETE /plans/{id}`) and the as-is layout
//! against one (`GET /layout/compare`, `GET /layout/compare.svg`), on the real
//! binary with named tokens. A plan edited from the daemon's own layout —
//! three facilities moved or turned — compares to exactly those three
//! deviations, by the edit; the daemon's own visTABLE, DXF and Plant
//! Simulation exports come back as plans that match everywhere; writing needs the editor role, removing the
//! admin's; a corrupt workbook is a 422 naming the problem.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
#[allow(dead_code)] // only the library and the first scan of the hall are used here
#[path = "daemon_alerts/hall.rs"]
mod hall;
#[path = "daemon_alerts/harness.rs"]
mod harness;

use std::path::{Path, PathBuf};

use common::browser;
use common::tokens::{self, Body};
use harness::{drop_scan, http, wait_for, Daemon};
use scan2twin::store::testing::TestDatabase;
use serde_json::{json, Value};

const VIEWER: &str = "viewer-secret-plans-1";
const EDITOR: &str = "editor-secret-plans-2";
const ADMIN: &str = "admin-secret-plans-3";
const XLSX: &str = "application/vnd.openxmlformats-officedocument.spreadsheetml.sheet";

/// (dx mm, dy mm, turn °) for the first three facilities of the layout.
const MOVES: [[f64; 3]; 3] = [[250.0, -120.0, 5.0], [-75.5, 0.0, 0.0], [0.0, 0.0, 2.5]];

/// A config with a viewer, an editor and an admin token, reads protected, plans
/// up to 1 MiB; the hall's library in; the store on `pg` when given, else `var/twin.sqlite`.
fn config(dir: &Path, library: &Path, pg: Option<&TestDatabase>) -> PathBuf {
    let data = dir.join("var");
    std::fs::create_dir_all(&data).unwrap();
    std::fs::copy(library, data.join("library.sqlite")).unwrap();
    let mut text = format!("data_dir = {:?}\n", data.display().to_string());
    if let Some(pg) = pg {
        text.push_str(&format!("[store]\nurl = {:?}\n", pg.url_text()));
    }
    text.push_str("[compare]\nmax_plan_mb = 1\n[server]\npublic_reads = false\n");
    text.push_str(&tokens::tokens_toml(&[
        ("ops-viewer", "viewer", VIEWER),
        ("planner-anna", "editor", EDITOR),
        ("lead-admin", "admin", ADMIN),
    ]));
    let cfg = dir.join("scan2twin.toml");
    std::fs::write(&cfg, text).unwrap();
    cfg
}

/// `method path` with `token` and a body of `content_type`; status and JSON (or text).
fn call(d: &Daemon, method: &str, path: &str, token: Option<&str>, body: Body) -> (u16, Value) {
    tokens::call(method, &d.url(path), token, body, &[])
}

fn get(d: &Daemon, path: &str) -> (u16, Value) {
    call(d, "GET", path, Some(VIEWER), ("", Vec::new()))
}

/// The current layout exported as `format` (for plantsim: its CSV file).
fn export(d: &Daemon, format: &str) -> Vec<u8> {
    let fetch = |query: String| {
        let r = http()
            .get(d.url(&format!("/layout/export?{query}")))
            .bearer_auth(VIEWER)
            .send()
            .unwrap();
        assert!(r.status().is_success(), "export {query}: {}", r.status());
        r.bytes().unwrap().to_vec()
    };
    if format != "plantsim" {
        return fetch(format!("format={format}"));
    }
    let list: Value = serde_json::from_slice(&fetch("format=plantsim".into())).unwrap();
    let csv = list["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["name"].as_str().unwrap())
        .find(|n| n.ends_with(".csv"))
        .unwrap_or_else(|| panic!("no CSV among {list}"));
    fetch(format!("format=plantsim&file={csv}"))
}

/// The as-is layout as a layout.json with the three facilities of [`MOVES`]
/// moved and turned (about their own origin); their ids.
fn edited_plan(layout: &Value) -> (Value, Vec<String>) {
    let mut plan = layout.clone();
    plan.as_object_mut().unwrap().remove("version");
    let placements = plan["placements"].as_array_mut().unwrap();
    assert!(placements.len() >= 3, "the hall has 3 machines: {layout}");
    let mut ids = Vec::new();
    for (p, d) in placements.iter_mut().zip(MOVES) {
        let m: Vec<Vec<f64>> = serde_json::from_value(p["world_from_model"].clone()).unwrap();
        let (s, c) = d[2].to_radians().sin_cos();
        let mut out = m.clone();
        for col in 0..3 {
            out[0][col] = c * m[0][col] - s * m[1][col];
            out[1][col] = s * m[0][col] + c * m[1][col];
        }
        out[0][3] += d[0] / 1000.0;
        out[1][3] += d[1] / 1000.0;
        p["world_from_model"] = json!(out);
        ids.push(p["facility"].as_str().unwrap().to_string());
    }
    (plan, ids)
}

/// The report holds exactly the three deviations of the edit, by the edit; the rest matched.
fn assert_the_edit(report: &Value, ids: &[String], facilities: usize) {
    let s = &report["summary"];
    assert_eq!(
        (
            s["deviates"].as_u64(),
            s["matched"].as_u64(),
            s["missing"].as_u64(),
            s["unplanned"].as_u64(),
            s["other_model"].as_u64()
        ),
        (
            Some(3),
            Some(facilities as u64 - 3),
            Some(0),
            Some(0),
            Some(0)
        ),
        "{s}"
    );
    let mut worst = (0.0f64, 0.0f64);
    for e in report["facilities"].as_array().unwrap() {
        let id = e["facility"].as_str().unwrap();
        let dev = &e["deviation"];
        match ids.iter().position(|i| i == id) {
            Some(k) => {
                assert_eq!(
                    (e["kind"].as_str(), e["matched_by"].as_str()),
                    (Some("deviates"), Some("id")),
                    "{e}"
                );
                let d = MOVES[k];
                let (err_mm, err_deg) = common::deviation::edit_error(dev, d);
                worst = (worst.0.max(err_mm), worst.1.max(err_deg));
                assert!(
                    err_mm < 1.0 && err_deg < 0.1,
                    "{id}: {dev}, the edit was {d:?}"
                );
            }
            None => assert_eq!(e["kind"], "matched", "{e}"),
        }
    }
    eprintln!(
        "3 deviations, worst {:.2e} mm / {:.2e}° from the edit",
        worst.0, worst.1
    );
}

#[test]
fn an_uploaded_plan_compares_to_exactly_its_edits_on_sqlite() {
    plans_over_http(None);
}

/// The same on PostgreSQL (`SCAN2TWIN_TEST_PG_URL`, see scan2twin::store::testing),
/// without the browser step (the page does not know the backend).
#[test]
fn an_uploaded_plan_compares_to_exactly_its_edits_on_postgres() {
    if let Some(pg) = TestDatabase::create("plans_api::postgres").expect("a test database") {
        plans_over_http(Some(&pg));
    }
}

/// Writing needs the editor, removing the admin; the comparison is exactly the edit.
fn plans_over_http(pg: Option<&TestDatabase>) {
    let dir = tempfile::tempdir().unwrap();
    let hall = hall::build(dir.path());
    let cfg = config(dir.path(), &hall.library, pg);
    let d = Daemon::start(&cfg);
    drop_scan(&hall.scan1, &dir.path().join("var/inbox"), "hall1.ply");
    let scan = wait_for(600, "scan 1 processed", || {
        let (_, scans) = get(&d, "/scans");
        let first = scans.as_array()?.first()?.clone();
        matches!(first["status"].as_str(), Some("done" | "failed")).then_some(first)
    });
    assert_eq!(scan["status"], "done", "{scan}");
    let (status, layout) = get(&d, "/layout");
    assert_eq!(status, 200, "{layout}");
    let facilities = layout["placements"].as_array().unwrap().len();
    let (plan, ids) = edited_plan(&layout);
    let body = || ("application/json", plan.to_string().into_bytes());

    // Writing: 401 without a token, 403 for a viewer, 201 for the editor.
    let post = "/plans?name=Hall%20A%202026&file=hall-a.json";
    let (status, err) = call(&d, "POST", post, None, body());
    assert_eq!(status, 401, "{err}");
    let (status, err) = call(&d, "POST", post, Some(VIEWER), body());
    assert_eq!(status, 403, "{err}");
    assert!(err["error"].as_str().unwrap().contains("editor"), "{err}");
    let (status, stored) = call(&d, "POST", post, Some(EDITOR), body());
    assert_eq!(status, 201, "{stored}");
    assert_eq!(
        (
            stored["name"].as_str(),
            stored["format"].as_str(),
            stored["by"].as_str()
        ),
        (Some("Hall A 2026"), Some("layout"), Some("planner-anna"))
    );
    assert_eq!(stored["planned"].as_array().unwrap().len(), facilities);
    let id = stored["id"].as_i64().unwrap();

    // The comparison: exactly the edit, on the current version and by number.
    let (status, report) = get(&d, &format!("/layout/compare?planned={id}"));
    assert_eq!(status, 200, "{report}");
    assert_the_edit(&report, &ids, facilities);
    assert_eq!(
        (report["plan"]["id"].as_i64(), report["version"].as_i64()),
        (Some(id), Some(1))
    );
    assert_eq!(report["planned"], "hall-a.json");
    let (_, by_number) = get(&d, &format!("/layout/compare?planned={id}&version=1"));
    assert_eq!(by_number["facilities"], report["facilities"]);
    assert_eq!(
        get(&d, &format!("/layout/compare?planned={id}&version=9")).0,
        404
    );
    assert_eq!(get(&d, "/layout/compare?planned=999").0, 404);
    let svg = http()
        .get(d.url(&format!("/layout/compare.svg?planned={id}")))
        .bearer_auth(VIEWER)
        .send()
        .unwrap();
    assert_eq!(svg.headers()["content-type"], "image/svg+xml");
    let svg = svg.text().unwrap();
    assert!(
        svg.contains("stroke-dasharray") && svg.contains(&format!(">{}<", ids[0])),
        "{svg}"
    );

    // The daemon's own exports (visTABLE XLSX, DXF, Plant Simulation CSV), sent
    // back as plans by their media type: everything matches.
    for (format, media, stored) in [
        ("vistable", XLSX, "vistable"),
        ("dxf", "image/vnd.dxf", "dxf"),
        ("plantsim", "text/csv", "plantsim"),
    ] {
        let (status, back) = call(
            &d,
            "POST",
            &format!("/plans?name=exported%20{format}"),
            Some(EDITOR),
            (media, export(&d, format)),
        );
        assert_eq!(
            (status, back["format"].as_str()),
            (201, Some(stored)),
            "{back}"
        );
        let (_, same) = get(&d, &format!("/layout/compare?planned={}", back["id"]));
        let s = &same["summary"];
        assert_eq!(
            (
                s["matched"].as_u64(),
                s["deviates"].as_u64(),
                s["unplanned"].as_u64()
            ),
            (Some(facilities as u64), Some(0), Some(0)),
            "{format}: {s}"
        );
    }

    // Bad files: a 4xx naming the problem, nothing stored.
    let broken = (XLSX, b"PK not a workbook".to_vec());
    let (status, err) = call(
        &d,
        "POST",
        "/plans?name=broken&file=broken.xlsx",
        Some(EDITOR),
        broken,
    );
    assert_eq!(status, 422, "{err}");
    let says = err["error"].as_str().unwrap();
    assert!(
        says.contains("broken.xlsx") && says.contains("XLSX"),
        "{says}"
    );
    let csv = (
        "text/csv",
        b"facility,model,x_mm,y_mm\nF-1,agv,12,abc\n".to_vec(),
    );
    let (status, err) = call(&d, "POST", "/plans?name=bad-csv", Some(EDITOR), csv);
    assert!(
        status == 422 && err["error"].as_str().unwrap().contains("line 2"),
        "{status} {err}"
    );
    let (status, err) = call(
        &d,
        "POST",
        "/plans?name=what",
        Some(EDITOR),
        ("", b"x".to_vec()),
    );
    assert_eq!(status, 415, "{err}");
    let big = ("application/json", vec![b' '; 3 << 19]);
    let (status, err) = call(&d, "POST", "/plans?name=big", Some(EDITOR), big);
    let says = err["error"].as_str().unwrap_or_default();
    assert!(
        status == 413 && says.contains("[compare] max_plan_mb"),
        "{status} {err}"
    );
    let (_, list) = get(&d, "/plans");
    let names: Vec<&str> = list
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "Hall A 2026",
            "exported vistable",
            "exported dxf",
            "exported plantsim"
        ]
    );
    let (status, one) = get(&d, &format!("/plans/{id}"));
    assert_eq!(
        (status, one["planned"].as_array().map(Vec::len)),
        (200, Some(facilities))
    );

    // The dashboard's plan view in a real browser: the plan uploaded above, then one through the page.
    let form_file = dir.path().join("form-plan.json");
    std::fs::write(&form_file, plan.to_string()).unwrap();
    let shown = pg.is_none() && the_plan_view_lists_the_deviations(&d, id, &form_file, &ids);
    let uploads = if shown { 5 } else { 4 };

    // The store is the one asked for: no twin.sqlite beside a PostgreSQL store.
    let sqlite = dir.path().join("var/twin.sqlite");
    assert_eq!(sqlite.exists(), pg.is_none(), "{}", sqlite.display());

    // Removing: the admin's; then it is gone; the uploads and the removal are audited.
    let none = ("", Vec::new());
    assert_eq!(
        call(
            &d,
            "DELETE",
            &format!("/plans/{id}"),
            Some(EDITOR),
            none.clone()
        )
        .0,
        403
    );
    assert_eq!(
        call(&d, "DELETE", &format!("/plans/{id}"), Some(ADMIN), none).0,
        200
    );
    assert_eq!(get(&d, &format!("/plans/{id}")).0, 404);
    let (_, audit) = get(&d, "/audit");
    let actions: Vec<(&str, &str)> = audit
        .as_array()
        .unwrap()
        .iter()
        .filter(|a| a["action"].as_str().unwrap().starts_with("plan_"))
        .map(|a| {
            (
                a["action"].as_str().unwrap(),
                a["by"].as_str().unwrap_or(""),
            )
        })
        .collect();
    let mut want = vec![("plan_upload", "planner-anna"); uploads];
    want.push(("plan_delete", "lead-admin"));
    assert_eq!(actions, want);
}

/// The deviation list's rows that are deviations: their facility ids, sorted.
fn deviating(view: &Value) -> Vec<String> {
    let mut ids: Vec<String> = view["rows"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r[1] == "deviates")
        .map(|r| r[0].as_str().unwrap().to_string())
        .collect();
    ids.sort();
    ids
}

/// Runs tests/browser/plans.js (headless Chromium) on the dashboard: plan `id`
/// (uploaded through the API) and `form_file` (uploaded through the page) each
/// list exactly the deviations `ids`. `SCAN2TWIN_TEST_SHOTS=DIR` keeps the
/// screenshot. False when skipped (no Chromium or playwright-core, outside CI).
fn the_plan_view_lists_the_deviations(
    d: &Daemon,
    id: i64,
    form_file: &Path,
    ids: &[String],
) -> bool {
    let Some(scripts) = browser::scripts("the browser step") else {
        return false;
    };
    let shot = form_file.with_file_name("dashboard-plans.png");
    let page = format!("http://{}/", d.addr);
    let plan_id = id.to_string();
    let plan_file = form_file.display().to_string();
    let done = browser::run(
        &scripts,
        "plans.js",
        &[page.as_ref(), shot.as_ref()],
        &[
            ("EDITOR_TOKEN", EDITOR),
            ("PLAN_ID", &plan_id),
            ("PLAN_FILE", &plan_file),
        ],
        |_| {},
    );
    browser::keep_shots(&[shot]);
    let mut want = ids.to_vec();
    want.sort();
    for view in [&done["api"], &done["form"]] {
        assert_eq!(deviating(view), want, "{done}");
        assert!(
            view["summary"].as_str().unwrap().contains(" 3 deviate "),
            "{done}"
        );
    }
    assert_ne!(
        done["chosen"],
        id.to_string(),
        "the page chose its new plan: {done}"
    );
    assert!(
        done["message"].as_str().unwrap().contains("form-plan.json"),
        "{done}"
    );
    assert_eq!(done["errors"], json!([]), "{done}");
    true
}
