//! Named tokens with roles, protected reads and the audit trail (issue 31), on
//! the real binary: every route class answered 401 without a known token, 403
//! with a role too low and 2xx with the right one; tokens given by digest and
//! by file; `by` recorded; no token or digest in any log line.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
#[allow(dead_code)] // only the library of the hall is used here
#[path = "daemon_alerts/hall.rs"]
mod hall;
#[path = "daemon_alerts/harness.rs"]
mod harness;

use std::path::{Path, PathBuf};

use common::tokens;
use harness::{http, Daemon};
use serde_json::Value;

const VIEWER: &str = "viewer-secret-3141";
const EDITOR: &str = "editor-secret-2718";
const ADMIN: &str = "admin-secret-1618";
const LEGACY: &str = "legacy-secret-1414";
/// A tiny ASCII PLY (three points): a valid upload body.
const TINY_PLY: &str = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n";

/// A config with the three named tokens (the editor's in a file) and the
/// legacy token, reads public or not; the library of the small hall copied in.
fn config(dir: &Path, public_reads: bool) -> PathBuf {
    let hall = hall::build(dir);
    let data = dir.join("var");
    std::fs::create_dir_all(&data).unwrap();
    std::fs::copy(&hall.library, data.join("library.sqlite")).unwrap();
    let editor_file = dir.join("editor.token");
    std::fs::write(&editor_file, format!("{EDITOR}\n")).unwrap();
    let mut text = format!(
        r#"data_dir = {data:?}
[server]
token = {LEGACY:?}
public_reads = {public_reads}
[[server.tokens]]
name = "planner-anna"
role = "editor"
token_file = {editor_file:?}
"#,
        data = data.display().to_string(),
        editor_file = editor_file.display().to_string(),
    );
    text.push_str(&tokens::tokens_toml(&[
        ("ops-viewer", "viewer", VIEWER),
        ("lead-admin", "admin", ADMIN),
    ]));
    let cfg = dir.join("scan2twin.toml");
    std::fs::write(&cfg, text).unwrap();
    cfg
}

/// `method path` with `token` (if any) and `body` (sent as JSON when it
/// starts with `{`); the status and the JSON (or text).
fn call(d: &Daemon, method: &str, path: &str, token: Option<&str>, body: &str) -> (u16, Value) {
    let content_type = if body.starts_with('{') {
        "application/json"
    } else {
        ""
    };
    let body = (content_type, body.as_bytes().to_vec());
    tokens::call(method, &d.url(path), token, body, &[])
}

/// Only the status of a streaming GET (its body never ends).
fn stream_status(d: &Daemon, token: Option<&str>) -> u16 {
    let mut r = http().get(d.url("/events"));
    if let Some(t) = token {
        r = r.header("Authorization", format!("Bearer {t}"));
    }
    r.send().unwrap().status().as_u16()
}

#[test]
fn every_route_class_answers_401_403_or_2xx_by_role_and_records_who() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), false);
    let d = Daemon::start_logging(&cfg, "debug");
    let none = None;
    let (v, e, a, l) = (Some(VIEWER), Some(EDITOR), Some(ADMIN), Some(LEGACY));

    // Open: the dashboard page, the document, who am I.
    let page = http().get(format!("http://{}/", d.addr)).send().unwrap();
    assert_eq!(page.status(), 200);
    assert_eq!(call(&d, "GET", "/openapi.json", none, "").0, 200);
    let (status, me) = call(&d, "GET", "/whoami", e, "");
    assert_eq!(
        (status, me["name"].as_str(), me["role"].as_str()),
        (200, Some("planner-anna"), Some("editor"))
    );
    assert_eq!(me["public_reads"], false);

    // Reads (public_reads = false): viewer and up.
    let (status, body) = call(&d, "GET", "/scans", none, "");
    assert_eq!(status, 401, "{body}");
    let msg = body["error"].as_str().unwrap();
    assert!(
        msg.contains("viewer role") && msg.contains("Bearer"),
        "{msg}"
    );
    assert_eq!(call(&d, "GET", "/scans", Some("not-a-token"), "").0, 401);
    for t in [v, e, a, l] {
        assert_eq!(call(&d, "GET", "/scans", t, "").0, 200, "{t:?}");
        assert_eq!(call(&d, "GET", "/models", t, "").0, 200, "{t:?}");
    }
    // The stream: viewer and up.
    assert_eq!(stream_status(&d, none), 401);
    assert_eq!(stream_status(&d, v), 200);

    // Edits and uploads: editor and up.
    let models = call(&d, "GET", "/models", v, "").1;
    let names: Vec<String> = models
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap().to_string())
        .collect();
    let attrs = r#"{"attributes": {"layer": "Logistics"}}"#;
    let path = format!("/models/{}", names[0]);
    assert_eq!(call(&d, "PUT", &path, none, attrs).0, 401);
    let (status, body) = call(&d, "PUT", &path, v, attrs);
    assert_eq!(status, 403, "{body}");
    let msg = body["error"].as_str().unwrap();
    assert!(
        msg.contains("needs the editor role")
            && msg.contains("ops-viewer")
            && msg.contains("viewer role"),
        "{msg}"
    );
    assert_eq!(call(&d, "PUT", &path, e, attrs).0, 200);
    assert_eq!(call(&d, "POST", "/scans?name=a.ply", v, TINY_PLY).0, 403);
    let (status, scan) = call(&d, "POST", "/scans?name=a.ply", e, TINY_PLY);
    assert_eq!(status, 202, "{scan}");
    assert_eq!(call(&d, "POST", "/models/filter", none, "{}").0, 401);
    assert_eq!(call(&d, "POST", "/models/filter", v, "{}").0, 200);

    // Removals: admin (the legacy token is one).
    let gone = format!("/models/{}", names[2]);
    assert_eq!(call(&d, "DELETE", &gone, none, "").0, 401);
    let (status, body) = call(&d, "DELETE", &gone, e, "");
    assert_eq!(status, 403, "{body}");
    assert!(
        body["error"]
            .as_str()
            .unwrap()
            .contains("needs the admin role"),
        "{body}"
    );
    let (status, body) = call(&d, "DELETE", &gone, a, "");
    assert_eq!(status, 200, "{body}");
    assert_eq!(
        call(&d, "DELETE", &format!("/models/{}", names[1]), l, "").0,
        200
    );

    // Who did what.
    let (status, audit) = call(&d, "GET", "/audit", v, "");
    assert_eq!(status, 200, "{audit}");
    let rows: Vec<(String, String, String)> = audit
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let s = |k: &str| r[k].as_str().unwrap_or("").to_string();
            (s("action"), s("target"), s("by"))
        })
        .collect();
    let expect = [
        ("model_attributes", names[0].as_str(), "planner-anna"),
        ("scan_upload", scan["id"].as_str().unwrap(), "planner-anna"),
        ("model_delete", names[2].as_str(), "lead-admin"),
        ("model_delete", names[1].as_str(), "server-token"),
    ];
    let got: Vec<(&str, &str, &str)> = rows
        .iter()
        .map(|(a, t, b)| (a.as_str(), t.as_str(), b.as_str()))
        .collect();
    assert_eq!(got, expect);
    assert_eq!(
        call(&d, "GET", "/audit?since=2999-01-01T00:00:00Z", v, "").1,
        serde_json::json!([])
    );

    // No secret and no digest in any output, at debug level.
    let out = d.stdout.lock().unwrap().join("\n");
    let err = d.stderr();
    assert!(err.contains("serving"), "debug logs were written: {err}");
    for secret in [VIEWER, EDITOR, ADMIN, LEGACY] {
        for leak in [secret.to_string(), tokens::sha256_hex(secret)] {
            assert!(
                !err.contains(&leak) && !out.contains(&leak),
                "{leak} leaked into the output"
            );
        }
    }
}

#[test]
fn with_public_reads_reads_are_open_and_changes_still_need_a_role() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), true);
    let d = Daemon::start(&cfg);
    assert_eq!(call(&d, "GET", "/scans", None, "").0, 200);
    assert_eq!(call(&d, "GET", "/audit", None, "").0, 200);
    assert_eq!(
        stream_status(&d, None),
        401,
        "the stream needs a token as before"
    );
    let (status, body) = call(
        &d,
        "PUT",
        "/facilities/F-0001",
        None,
        r#"{"confirm": true}"#,
    );
    assert_eq!(status, 401, "{body}");
    assert!(
        body["error"].as_str().unwrap().contains("editor role"),
        "{body}"
    );
    assert_eq!(
        call(
            &d,
            "PUT",
            "/facilities/F-0001",
            Some(VIEWER),
            r#"{"confirm": true}"#
        )
        .0,
        403
    );
    // The editor gets through to the handler: no layout yet.
    assert_eq!(
        call(
            &d,
            "PUT",
            "/facilities/F-0001",
            Some(EDITOR),
            r#"{"confirm": true}"#
        )
        .0,
        404
    );
}

#[test]
fn a_token_file_that_is_missing_stops_the_daemon_with_its_name() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("scan2twin.toml");
    std::fs::write(
        &cfg,
        format!(
            "data_dir = {:?}\n[[server.tokens]]\nname = \"anna\"\nrole = \"editor\"\ntoken_file = \"/nonexistent/anna.token\"\n",
            dir.path().join("var").display().to_string()
        ),
    )
    .unwrap();
    let out = harness::bin()
        .arg("--config")
        .arg(&cfg)
        .args(["serve", "--listen", "127.0.0.1:0"])
        .env_remove("SCAN2TWIN_SERVER_TOKEN")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("anna") && err.contains("/nonexistent/anna.token"),
        "{err}"
    );
    // A secret written in plain text is refused as an unknown key.
    std::fs::write(
        &cfg,
        "[[server.tokens]]\nname = \"anna\"\nrole = \"editor\"\ntoken = \"plain\"\n",
    )
    .unwrap();
    let out = harness::bin()
        .arg("--config")
        .arg(&cfg)
        .args(["serve"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("token_sha256") && err.contains("token_file"),
        "{err}"
    );
}
