//! The daemon's root routes (`/livez`, `/readyz`, `/metrics`) as the health
//! tests ask them: status and JSON body, a named `/readyz` check, and waiting
//! for start-up to finish.
#![allow(dead_code)]

use std::time::{Duration, Instant};

use serde_json::Value;

use super::daemon::{client, Daemon};

/// `GET` a root path: status and body (JSON, or the text as a string).
pub fn root_get(daemon: &Daemon, path: &str) -> (u16, Value) {
    let root = daemon.base.trim_end_matches("/api/v1");
    let r = client().get(format!("{root}{path}")).send().expect("GET");
    let status = r.status().as_u16();
    let text = r.text().expect("a body");
    (
        status,
        serde_json::from_str(&text).unwrap_or(Value::String(text)),
    )
}

/// The check named `name` of a `/readyz` body.
pub fn check<'a>(body: &'a Value, name: &str) -> &'a Value {
    body["checks"]
        .as_array()
        .and_then(|c| c.iter().find(|c| c["name"] == name))
        .unwrap_or_else(|| panic!("no {name} check in {body}"))
}

/// Waits (at most 60 s) until `/livez` says the daemon is `running`.
pub fn wait_until_running(daemon: &Daemon) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while root_get(daemon, "/livez").1["phase"] != "running" {
        assert!(
            Instant::now() < deadline,
            "the daemon never finished starting"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}
