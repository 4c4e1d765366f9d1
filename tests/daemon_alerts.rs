//! The daemon's notifications, schedule, security and deployment (issue 11),
//! on the real binary: port 0, a temporary data directory, a local receiver.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
#[path = "daemon_alerts/hall.rs"]
mod hall;
#[path = "daemon_alerts/harness.rs"]
mod harness;

use std::collections::{BTreeMap, BTreeSet};
use std::io::{Read, Write};
use std::net::TcpListener;
use std::path::Path;
use std::time::Duration;

use harness::{drop_scan, http, parse_prometheus, read_events, wait_for, Daemon, Receiver};
use scan2twin::alerts::sign;

const SECRET: &str = "hook-secret-42";
const TOKEN: &str = "t0k-very-secret-123";

fn write_config(dir: &Path, body: &str) -> std::path::PathBuf {
    let cfg = dir.join("scan2twin.toml");
    let data = dir.join("var");
    let text = format!("data_dir = {:?}\n{body}", data.display().to_string());
    std::fs::write(&cfg, text).unwrap();
    cfg
}

#[test]
fn webhooks_arrive_signed_once_per_change_across_an_outage_and_a_kill_9() {
    let dir = tempfile::tempdir().unwrap();
    let hall = hall::build(dir.path());
    // A port for the receiver, closed while the receiver is "down".
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let cfg = write_config(
        dir.path(),
        &format!(
            "library = {lib:?}\n[inbox]\nstable_ms = 200\n\
             [delivery]\nretry_base_secs = 0.2\nretry_cap_secs = 1.0\npoll_secs = 0.2\ntimeout_secs = 2\n\
             [[webhooks]]\nurl = \"http://127.0.0.1:{port}/hook\"\nsecret = {SECRET:?}\n\
             events = [\"change\", \"scan_done\", \"scan_failed\", \"overdue\"]\n",
            lib = hall.library.display().to_string()
        ),
    );
    let inbox = dir.path().join("var/inbox");

    // 1. The first scan while the receiver is down; then kill -9.
    let first = Daemon::start(&cfg);
    drop_scan(&hall.scan1, &inbox, "hall1.ply");
    let scans = first.wait_scans_finished(1, 120);
    assert_eq!(scans[0]["status"], "done", "{scans:?}\n{}", first.stderr());
    wait_for(20, "a failed delivery attempt", || {
        let m = parse_prometheus(&http().get(first.url("/metrics")).send().ok()?.text().ok()?);
        (m.get("scan2twin_webhook_failures_total").copied()? >= 1.0).then_some(())
    });
    first.kill9();

    // 2. Restarted: the rescan, watched live on the event stream.
    let second = Daemon::start(&cfg);
    let live = read_events(second.url("/events"), vec![]);
    drop_scan(&hall.scan2, &inbox, "hall2.ply");
    let scans = second.wait_scans_finished(2, 120);
    assert!(
        scans.iter().all(|s| s["status"] == "done"),
        "{scans:?}\n{}",
        second.stderr()
    );
    let scan2 = scans[1]["id"].as_str().unwrap().to_string();
    let changes = second.get_json("/changes");
    let changes = changes.as_array().unwrap();

    // The rescan's events, in order: queued, started, done, then each change.
    let seen = wait_for(10, "the rescan's events on the stream", || {
        let seen: Vec<_> = live
            .lock()
            .unwrap()
            .iter()
            .filter(|e| e.data.contains(&scan2))
            .cloned()
            .collect();
        (seen.len() >= 3 + changes.len()).then_some(seen)
    });
    let kinds: Vec<&str> = seen.iter().map(|e| e.event.as_str()).collect();
    let mut expected = vec!["scan_queued", "scan_started", "scan_done"];
    expected.extend(std::iter::repeat_n("change", changes.len()));
    assert_eq!(kinds, expected);
    assert!(
        seen.windows(2).all(|w| w[0].id < w[1].id),
        "ids rise: {seen:?}"
    );
    for e in &seen {
        let body: serde_json::Value = serde_json::from_str(&e.data).unwrap();
        assert_eq!(body["event_id"], e.id.as_str());
        assert_eq!(body["type"], e.event.as_str());
    }

    // The true change: the AGV moved 1.5 m, nothing else.
    assert_eq!(changes.len(), 1, "{changes:?}");
    assert_eq!(changes[0]["kind"], "moved", "{changes:?}");

    // /metrics is Prometheus text and counts the scans.
    let metrics = second.metrics();
    assert_eq!(
        metrics["scan2twin_scans_processed_total"], 1.0,
        "one since the restart"
    );
    assert_eq!(metrics["scan2twin_scans{status=\"done\"}"], 2.0);
    assert_eq!(metrics["scan2twin_queue_depth"], 0.0);
    assert!(metrics["scan2twin_last_scan_timestamp_seconds"] > 1.7e9);
    let count = metrics["scan2twin_stage_duration_seconds_count{stage=\"total\"}"];
    assert_eq!(
        metrics["scan2twin_stage_duration_seconds_bucket{stage=\"total\",le=\"+Inf\"}"],
        count
    );

    // 3. Everything the outbox holds for the receiver, replayed from the start.
    let all = read_events(
        second.url("/events"),
        vec![("Last-Event-ID", "E-00000000".into())],
    );
    let wanted: BTreeMap<String, String> = wait_for(10, "the replay", || {
        let all = all.lock().unwrap();
        all.iter()
            .any(|e| e.id == seen.last().unwrap().id)
            .then(|| {
                all.iter()
                    .filter(|e| {
                        ["change", "scan_done", "scan_failed", "overdue"]
                            .contains(&e.event.as_str())
                    })
                    .map(|e| (e.id.clone(), e.data.clone()))
                    .collect()
            })
    });
    assert_eq!(wanted.len(), 3, "two scan_done, one change: {wanted:?}");

    // 4. The receiver comes up: every event arrives, signed, with its id.
    let receiver = Receiver::start(TcpListener::bind(("127.0.0.1", port)).unwrap());
    let got = wait_for(30, "every event at the receiver", || {
        let got = receiver.received();
        let ids: BTreeSet<String> = got
            .iter()
            .filter_map(|r| r.headers.get("x-scan2twin-event").cloned())
            .collect();
        wanted.keys().all(|id| ids.contains(id)).then_some(got)
    });
    for r in &got {
        let id = &r.headers["x-scan2twin-event"];
        let body = String::from_utf8(r.body.clone()).unwrap();
        assert_eq!(wanted.get(id), Some(&body), "the exact stored body of {id}");
        assert_eq!(r.headers["content-type"], "application/json");
        assert!(
            sign::verify(SECRET, &r.body, &r.headers["x-scan2twin-signature"]),
            "signature of {id}"
        );
        assert!(!sign::verify(
            "wrong",
            &r.body,
            &r.headers["x-scan2twin-signature"]
        ));
    }
    let change_deliveries: BTreeSet<&String> = got
        .iter()
        .filter(|r| String::from_utf8_lossy(&r.body).contains("\"type\":\"change\""))
        .map(|r| &r.headers["x-scan2twin-event"])
        .collect();
    assert_eq!(
        change_deliveries.len(),
        changes.len(),
        "one delivery per change"
    );
    wait_for(10, "deliveries marked", || {
        let health = second.get_json("/health");
        (health["webhooks"]["deliveries"]["delivered"] == 3).then_some(())
    });
    let metrics = second.metrics();
    assert_eq!(
        metrics["scan2twin_webhook_outbox{state=\"delivered\"}"],
        3.0
    );
    assert!(metrics["scan2twin_webhook_deliveries_total"] >= 3.0);
}

#[test]
fn a_schedule_fires_its_command_and_overdue_is_emitted() {
    let dir = tempfile::tempdir().unwrap();
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let receiver = Receiver::start(listener);
    // A receiver that takes connections and never answers: it must hold up nothing.
    let stuck = TcpListener::bind("127.0.0.1:0").unwrap();
    let stuck_port = stuck.local_addr().unwrap().port();
    // The command records each run and drops one (unreadable) scan into the inbox once.
    let command = r#"echo tick >> "$SCAN2TWIN_DATA_DIR/ticks.log"; [ -e "$SCAN2TWIN_DATA_DIR/once" ] || { touch "$SCAN2TWIN_DATA_DIR/once"; printf 'not a scan' > "$SCAN2TWIN_INBOX/scheduled.ply"; }; echo fired"#;
    let cfg = write_config(
        dir.path(),
        &format!(
            "[inbox]\nstable_ms = 200\n[schedule]\ncron = \"*/2 * * * * *\"\ncommand = {command:?}\noverdue_after = \"3s\"\n\
             [delivery]\npoll_secs = 0.2\ntimeout_secs = 2\nretry_base_secs = 0.5\n\
             [[webhooks]]\nurl = \"http://127.0.0.1:{stuck_port}/never\"\nevents = [\"overdue\", \"scan_queued\"]\n\
             [[webhooks]]\nurl = \"http://127.0.0.1:{port}/in\"\nsecret = {SECRET:?}\nevents = [\"overdue\"]\n"
        ),
    );
    let daemon = Daemon::start(&cfg);
    let ticks = dir.path().join("var/ticks.log");
    wait_for(20, "two scheduled runs", || {
        let n = std::fs::read_to_string(&ticks).ok()?.lines().count();
        (n >= 2).then_some(())
    });
    let health = wait_for(10, "the runs in /health", || {
        let h = daemon.get_json("/health");
        (h["schedule"]["runs"].as_u64()? >= 2).then_some(h)
    });
    let s = &health["schedule"];
    assert_eq!(s["enabled"], true);
    assert_eq!(s["cron"], "*/2 * * * * *");
    assert_eq!(s["last_run"]["status"], "ok", "{s}");
    assert_eq!(s["last_run"]["exit_code"], 0);
    assert!(s["next_run"].as_str().unwrap().ends_with('Z'));
    assert_eq!(s["overdue_after"], "3s");
    // The scan the command dropped arrived.
    wait_for(10, "the scheduled scan queued", || {
        let scans = daemon.get_json("/scans");
        (scans
            .as_array()?
            .iter()
            .any(|s| s["file_name"] == "scheduled.ply"))
        .then_some(())
    });

    // Nothing more arrives: overdue, through the outbox (stream and webhook).
    let events = read_events(
        daemon.url("/events"),
        vec![("Last-Event-ID", "E-00000000".into())],
    );
    let overdue = wait_for(20, "an overdue event", || {
        let all = events.lock().unwrap();
        let queued = all.iter().position(|e| e.event == "scan_queued")?;
        all.iter()
            .skip(queued)
            .find(|e| e.event == "overdue")
            .cloned()
    });
    let body: serde_json::Value = serde_json::from_str(&overdue.data).unwrap();
    assert_eq!(body["type"], "overdue");
    let delivered = wait_for(20, "the overdue webhook", || {
        receiver
            .received()
            .into_iter()
            .find(|r| r.headers.get("x-scan2twin-event") == Some(&overdue.id))
    });
    assert!(sign::verify(
        SECRET,
        &delivered.body,
        &delivered.headers["x-scan2twin-signature"]
    ));
    let h = daemon.get_json("/health");
    assert_eq!(h["schedule"]["overdue"], true, "{h}");
    assert!(h["schedule"]["overdue_events"].as_u64().unwrap() >= 1);
    assert!(
        daemon.stderr().contains("scheduled command finished"),
        "{}",
        daemon.stderr()
    );
    // The stuck receiver got nothing through, and held up neither scans nor the other receiver.
    assert!(
        h["webhooks"]["deliveries"]["pending"].as_u64().unwrap() >= 1,
        "{h}"
    );
    assert!(
        daemon.stderr().contains("webhook delivery failed"),
        "{}",
        daemon.stderr()
    );
    // SIGTERM with the scheduler, the overdue watch and a stuck receiver busy: a clean, prompt stop.
    let log = daemon.stderr_log.clone();
    assert_eq!(daemon.terminate(15), Some(0));
    let log = std::fs::read_to_string(log).unwrap();
    assert!(
        log.contains("webhook sender stopped") && log.contains("stopped"),
        "{log}"
    );
    drop(stuck);
}

/// A tiny ASCII PLY (three points): a valid upload body.
const TINY_PLY: &str = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n";

#[test]
fn the_token_guards_mutations_and_the_stream_and_is_never_logged() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_config(
        dir.path(),
        &format!("[server]\ntoken = {TOKEN:?}\nupload_idle_secs = 1\n"),
    );
    let daemon = Daemon::start_logging(&cfg, "debug");
    let c = http();
    let bearer = |t: &str| format!("Bearer {t}");
    assert_eq!(
        c.get(daemon.url("/health")).send().unwrap().status(),
        200,
        "reads need no token"
    );

    // Mutating calls: no token, a wrong one → 401; the right one → done.
    let upload = |auth: Option<String>, name: &str| {
        let mut r = c
            .post(daemon.url("/scans"))
            .query(&[("name", name)])
            .body(TINY_PLY);
        if let Some(a) = auth {
            r = r.header("Authorization", a);
        }
        r.send().unwrap()
    };
    for auth in [
        None,
        Some(bearer("wrong")),
        Some(TOKEN.to_string()),
        Some(bearer(&format!("{TOKEN}x"))),
    ] {
        let r = upload(auth.clone(), "a.ply");
        assert_eq!(r.status(), 401, "{auth:?}");
        let body: serde_json::Value = serde_json::from_str(&r.text().unwrap()).unwrap();
        assert!(body["error"].as_str().unwrap().contains("Bearer"));
    }
    let put = c
        .put(daemon.url("/facilities/F-0001"))
        .header("content-type", "application/json")
        .body(r#"{"confirm": true}"#)
        .send()
        .unwrap();
    assert_eq!(put.status(), 401);
    let filter = c
        .post(daemon.url("/models/filter"))
        .header("Authorization", bearer("nope"))
        .header("content-type", "application/json")
        .body("{}")
        .send()
        .unwrap();
    assert_eq!(filter.status(), 401);
    assert_eq!(upload(Some(bearer(TOKEN)), "a.ply").status(), 202);

    // The event stream too.
    assert_eq!(c.get(daemon.url("/events")).send().unwrap().status(), 401);
    assert_eq!(
        c.get(daemon.url("/events"))
            .header("Authorization", bearer("x"))
            .send()
            .unwrap()
            .status(),
        401
    );
    let stream = read_events(
        daemon.url("/events"),
        vec![("Authorization", bearer(TOKEN))],
    );
    drop(stream);

    // File names never reach the file system unsanitised.
    for name in [
        "../evil.ply",
        "../../evil.ply",
        "sub/evil.ply",
        "/tmp/evil.ply",
        ".evil.ply",
        "..",
        "evil.ply/",
    ] {
        let r = upload(Some(bearer(TOKEN)), name);
        assert_eq!(r.status(), 400, "{name}");
    }
    assert_eq!(upload(Some(bearer(TOKEN)), "evil.exe").status(), 415);
    let scans = daemon.get_json("/scans");
    assert_eq!(scans.as_array().unwrap().len(), 1, "{scans}");
    for place in [
        dir.path().join("evil.ply"),
        dir.path().join("var/evil.ply"),
        dir.path().join("var/scans/evil.ply"),
    ] {
        assert!(!place.exists(), "{}", place.display());
    }

    // An upload that stalls is cut off (408) instead of holding a connection.
    let mut raw = std::net::TcpStream::connect(daemon.addr).unwrap();
    raw.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(raw, "POST /api/v1/scans?name=slow.ply HTTP/1.1\r\nhost: x\r\nauthorization: Bearer {TOKEN}\r\ncontent-length: 100000\r\n\r\nply\n").unwrap();
    let mut answer = [0u8; 64];
    let n = raw.read(&mut answer).unwrap();
    assert!(
        String::from_utf8_lossy(&answer[..n]).starts_with("HTTP/1.1 408"),
        "{}",
        String::from_utf8_lossy(&answer[..n])
    );

    // The token appears in no log line and no output.
    let out = daemon.stdout.lock().unwrap().join("\n");
    let err = daemon.stderr();
    assert!(err.contains("serving"), "debug logs were written: {err}");
    assert!(
        !err.contains(TOKEN) && !out.contains(TOKEN),
        "the token leaked into the output"
    );
}

#[test]
fn a_non_loopback_address_without_a_token_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_config(dir.path(), "");
    let out = harness::bin()
        .arg("--config")
        .arg(&cfg)
        .args(["serve", "--listen", "0.0.0.0:0"])
        .env_remove("SCAN2TWIN_SERVER_TOKEN")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("refusing to listen on 0.0.0.0") && err.contains("token"),
        "{err}"
    );
    // A broken schedule is refused the same way, naming the setting.
    let cfg = write_config(dir.path(), "[schedule]\noverdue_after = \"36 hours\"\n");
    let out = harness::bin()
        .arg("--config")
        .arg(&cfg)
        .args(["serve", "--listen", "127.0.0.1:0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("overdue_after"));
}

#[test]
fn openapi_documents_every_route_the_router_serves() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_config(dir.path(), "");
    let daemon = Daemon::start(&cfg);
    let doc = daemon.get_json("/openapi.json");
    assert!(doc["openapi"].as_str().unwrap().starts_with("3."));
    let paths = doc["paths"].as_object().unwrap();
    assert!(paths.len() >= 14, "{paths:?}");
    let c = reqwest::blocking::Client::builder()
        .timeout(Duration::from_secs(5))
        .build()
        .unwrap();
    for (path, item) in paths {
        for method in item.as_object().unwrap().keys() {
            let url = format!("http://{}{}", daemon.addr, path.replace("{id}", "X-1"));
            let m = reqwest::Method::from_bytes(method.to_uppercase().as_bytes()).unwrap();
            let r = c.request(m, &url).send().unwrap();
            let status = r.status().as_u16();
            assert_ne!(status, 405, "{method} {path} is documented but not served");
            // (Only a 404's body is read: the event stream's never ends.)
            if status == 404 {
                let body = r.text().unwrap_or_default();
                assert!(
                    !body.contains("no route"),
                    "{method} {path} is documented but not served"
                );
            }
        }
    }
    // An undocumented path is not served.
    let r = c.get(daemon.url("/no-such-thing")).send().unwrap();
    assert_eq!(r.status(), 404);
}

#[test]
fn deploy_files_are_complete_and_valid() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy");
    let status = std::process::Command::new("sh")
        .arg(root.join("check.sh"))
        .env("SCAN2TWIN_BIN", env!("CARGO_BIN_EXE_scan2twin"))
        .status()
        .unwrap();
    assert!(status.success(), "deploy/check.sh failed");
}
