//! Issue 33, "the API as its document says": the ecosystem's own fuzzer,
//! schemathesis (PyPI; `scripts/test` installs it into `target/pyenv`), runs
//! every operation of `GET /api/v1/openapi.json` against the real daemon with
//! a processed scan, a stored plan and an admin token, with the checks
//! `not_a_server_error`, `status_code_conformance`, `content_type_conformance`
//! and `response_schema_conformance`, and must find nothing. Before it, the
//! same daemon shows the HTTP layers: a list's page with its `Link` header and
//! the next page after it, a bad `limit` answered 400 `{"error": …}`, the
//! request id echoed (the caller's, or a new one), gzip when accepted, CORS
//! for a configured origin only, and an export refused without a token.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::io::Read;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::daemon::{client, drop_scan, Daemon};
use serde_json::Value;

/// The admin token schemathesis sends on every request.
const TOKEN: &str = "fuzz-admin-secret-33";
/// Examples per operation and phase: enough to reach every documented
/// status, few enough for CI (the run takes about half a minute).
const MAX_EXAMPLES: &str = "8";
/// The whole run is killed after this.
const RUN_LIMIT: Duration = Duration::from_secs(240);
/// The origin CORS is configured for.
const ORIGIN: &str = "https://planning.example.com";

fn token_env() -> String {
    let hex = common::tokens::sha256_hex(TOKEN);
    serde_json::json!([{"name": "fuzz-admin", "role": "admin", "token_sha256": hex}]).to_string()
}

/// A daemon with tokens, private reads and CORS for [`ORIGIN`], its first scan
/// processed and the layout stored as a plan too.
fn daemon(data: &std::path::Path) -> Daemon {
    let library = data.join("library.sqlite");
    common::models::library_of(
        &library,
        &[
            "ariac/assembly_table.stl",
            "gazebo/dumpster.stl",
            "gazebo/control_console.stl",
        ],
    );
    let scan = data.join("hall.ply");
    common::halls::small_hall(&library, 2, "0.6", &scan);
    let tokens = token_env();
    let origins = format!("[\"{ORIGIN}\"]");
    let daemon = Daemon::start(
        data,
        &[
            ("SCAN2TWIN_SERVER_TOKENS", tokens.as_str()),
            ("SCAN2TWIN_SERVER_PUBLIC_READS", "false"),
            ("SCAN2TWIN_SERVER_CORS_ORIGINS", origins.as_str()),
            ("SCAN2TWIN_SERVER_MIN_FREE_DISK_GB", "0"),
        ],
    );
    drop_scan(&scan, &data.join("inbox"), "hall.ply");
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let (_, scans) = authed(&daemon, "/scans");
        if scans[0]["status"] == "done" {
            break;
        }
        assert_ne!(scans[0]["status"], "failed", "{scans}");
        assert!(
            Instant::now() < deadline,
            "the scan was not processed: {scans}"
        );
        std::thread::sleep(Duration::from_millis(250));
    }
    let layout = client()
        .get(daemon.url("/layout"))
        .bearer_auth(TOKEN)
        .send()
        .unwrap()
        .text()
        .unwrap();
    let plan = client()
        .post(daemon.url("/plans?name=as-is&format=json"))
        .bearer_auth(TOKEN)
        .body(layout)
        .send()
        .unwrap();
    assert_eq!(plan.status(), 201, "{}", plan.text().unwrap());
    daemon
}

fn authed(daemon: &Daemon, path: &str) -> (u16, Value) {
    let r = client()
        .get(daemon.url(path))
        .bearer_auth(TOKEN)
        .send()
        .unwrap();
    let status = r.status().as_u16();
    (
        status,
        serde_json::from_str(&r.text().unwrap()).unwrap_or(Value::Null),
    )
}

/// Pagination, request ids, gzip, CORS and the exports' token, through the real daemon.
fn the_http_layers_answer_as_documented(daemon: &Daemon) {
    let (_, all) = authed(daemon, "/facilities");
    let all = all.as_array().unwrap().clone();
    assert!(all.len() >= 2, "two machines give two facilities: {all:?}");
    let first = client()
        .get(daemon.url("/facilities?limit=1"))
        .bearer_auth(TOKEN)
        .header("X-Request-Id", "caller-7")
        .send()
        .unwrap();
    assert_eq!(first.headers()["x-request-id"], "caller-7");
    let link = first.headers()["link"].to_str().unwrap().to_string();
    let id = all[0]["id"].as_str().unwrap();
    assert_eq!(
        link,
        format!("</api/v1/facilities?limit=1&after={id}>; rel=\"next\"")
    );
    let page: Value = serde_json::from_str(&first.text().unwrap()).unwrap();
    assert_eq!(page.as_array().unwrap(), &all[..1]);
    let (status, next) = authed(daemon, &format!("/facilities?limit=1&after={id}"));
    assert_eq!((status, &next[0]), (200, &all[1]));
    let (status, bad) = authed(daemon, "/scans?limit=0");
    assert_eq!(status, 400, "{bad}");
    assert!(bad["error"].as_str().unwrap().contains("limit"), "{bad}");

    let fresh = client()
        .get(daemon.url("/health"))
        .bearer_auth(TOKEN)
        .send()
        .unwrap();
    assert!(
        !fresh.headers()["x-request-id"].is_empty(),
        "a new request id"
    );
    let zipped = client()
        .get(daemon.url("/openapi.json"))
        .header("Accept-Encoding", "gzip")
        .send()
        .unwrap();
    assert_eq!(zipped.headers()["content-encoding"], "gzip");
    let mut text = String::new();
    gunzip(&zipped.bytes().unwrap(), &mut text);
    assert!(text.contains("\"openapi\""), "the gzipped document");

    let preflight = |origin: &str| {
        client()
            .request(reqwest::Method::OPTIONS, daemon.url("/layout"))
            .header("Origin", origin)
            .header("Access-Control-Request-Method", "GET")
            .send()
            .unwrap()
    };
    let allowed = preflight(ORIGIN);
    assert_eq!(allowed.headers()["access-control-allow-origin"], ORIGIN);
    let other = preflight("https://elsewhere.example.com");
    assert!(other.headers().get("access-control-allow-origin").is_none());

    let anonymous = client()
        .get(daemon.url("/layout/export?format=svg"))
        .send()
        .unwrap();
    assert_eq!(anonymous.status(), 401);
    let svg = client()
        .get(daemon.url("/layout/export?format=svg"))
        .bearer_auth(TOKEN)
        .send()
        .unwrap();
    assert_eq!(svg.status(), 200);
}

/// Decompresses a gzip body with the system's `gzip -d` (no crate needed for one check).
fn gunzip(bytes: &[u8], out: &mut String) {
    use std::io::Write;
    let mut child = Command::new("gzip")
        .arg("-dc")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("gzip");
    child.stdin.take().unwrap().write_all(bytes).unwrap();
    child.stdout.take().unwrap().read_to_string(out).unwrap();
    assert!(child.wait().unwrap().success(), "gzip -d");
}

/// Runs schemathesis against `daemon`; its output, and whether it passed.
fn schemathesis(daemon: &Daemon, report: &std::path::Path) -> (bool, String) {
    let tool = common::tools::venv_tool("schemathesis");
    let found = Command::new(&tool).arg("--version").output();
    assert!(
        found.is_ok_and(|o| o.status.success()),
        "{} not found: run scripts/test (it installs scripts/requirements-test.txt, schemathesis among them, into target/pyenv)",
        tool.display()
    );
    let mut child = Command::new(&tool)
        .current_dir(report)
        .args(["run", &daemon.url("/openapi.json")])
        .args(["--checks", "not_a_server_error,status_code_conformance,content_type_conformance,response_schema_conformance"])
        .args(["--header", &format!("Authorization: Bearer {TOKEN}")])
        .args(["--max-examples", MAX_EXAMPLES, "--seed", "33", "--workers", "2"])
        .args(["--request-timeout", "60", "--no-color", "--suppress-health-check", "all"])
        // The event stream never ends: it has its own test (tests/daemon_alerts.rs).
        .args(["--exclude-path", "/api/v1/events"])
        .env("SCHEMATHESIS_HOOKS", "")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start schemathesis");
    let mut stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = stdout.read_to_string(&mut text);
        text
    });
    let deadline = Instant::now() + RUN_LIMIT;
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break Some(status);
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    let mut err = String::new();
    let _ = child.stderr.take().unwrap().read_to_string(&mut err);
    let out = format!("{}{err}", reader.join().unwrap());
    match status {
        Some(s) => (s.success(), out),
        None => (
            false,
            format!("schemathesis did not finish within {RUN_LIMIT:?}\n{out}"),
        ),
    }
}

#[test]
fn schemathesis_finds_nothing_against_a_daemon_with_a_processed_scan() {
    let started = Instant::now();
    let data = tempfile::tempdir().unwrap();
    let daemon = daemon(data.path());
    the_http_layers_answer_as_documented(&daemon);
    let ready = started.elapsed();
    let (passed, out) = schemathesis(&daemon, data.path());
    eprintln!(
        "set-up {:.0} s, schemathesis {:.0} s",
        ready.as_secs_f64(),
        (started.elapsed() - ready).as_secs_f64()
    );
    let summary: String = out
        .lines()
        .skip_while(|l| !l.contains("SUMMARY"))
        .collect::<Vec<_>>()
        .join("\n");
    eprintln!("{summary}");
    assert!(passed, "schemathesis found failures:\n{out}");
    assert!(
        out.contains("Tested:"),
        "schemathesis tested nothing:\n{out}"
    );
}
