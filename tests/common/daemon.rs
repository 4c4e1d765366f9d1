//! Helpers for tests of the real daemon: start `scan2twin serve` on port 0 in
//! a data folder, read its address from stdout, talk HTTP, kill it on drop.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// A running daemon; killed (SIGKILL) when dropped, so a failing test leaves nothing behind.
pub struct Daemon {
    pub child: Child,
    pub base: String,
    pub data: PathBuf,
    /// Lines the daemon printed on stdout after the address line.
    pub lines: mpsc::Receiver<String>,
}

impl Daemon {
    /// Starts `serve --listen 127.0.0.1:0` with `data` as the data folder and
    /// the given extra environment; waits (at most 60 s) for it to listen.
    pub fn start(data: &Path, env: &[(&str, &str)]) -> Daemon {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_scan2twin"));
        cmd.args(["serve", "--listen", "127.0.0.1:0"])
            .env("SCAN2TWIN_DATA_DIR", data)
            .env("SCAN2TWIN_INBOX_STABLE_MS", "200")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit());
        for (k, v) in env {
            cmd.env(k, v);
        }
        let mut child = cmd.spawn().expect("start scan2twin serve");
        let stdout = child.stdout.take().expect("stdout");
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                eprintln!("[daemon] {line}");
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let deadline = Instant::now() + Duration::from_secs(60);
        let base = loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let line = rx
                .recv_timeout(left)
                .expect("the daemon did not say where it listens");
            if let Some(rest) = line.strip_prefix("scan2twin serving http://") {
                let addr = rest.split('/').next().expect("address");
                break format!("http://{addr}/api/v1");
            }
        };
        Daemon {
            child,
            base,
            data: data.to_path_buf(),
            lines: rx,
        }
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    pub fn get(&self, path: &str) -> (u16, serde_json::Value) {
        let r = client().get(self.url(path)).send().expect("GET");
        let status = r.status().as_u16();
        let text = r.text().expect("body");
        (
            status,
            serde_json::from_str(&text).unwrap_or(serde_json::Value::String(text)),
        )
    }

    pub fn send(
        &self,
        method: &str,
        path: &str,
        body: &str,
        content_type: &str,
    ) -> (u16, serde_json::Value) {
        let method = reqwest::Method::from_bytes(method.as_bytes()).expect("method");
        let r = client()
            .request(method, self.url(path))
            .header("content-type", content_type)
            .body(body.to_string())
            .send()
            .expect("request");
        let status = r.status().as_u16();
        let text = r.text().expect("body");
        (
            status,
            serde_json::from_str(&text).unwrap_or(serde_json::Value::String(text)),
        )
    }

    /// Polls `GET /scans` until `n` scans are done or failed (at most `secs`).
    pub fn wait_for_scans(&self, n: usize, secs: u64) -> Vec<serde_json::Value> {
        let deadline = Instant::now() + Duration::from_secs(secs);
        loop {
            let (_, scans) = self.get("/scans");
            let scans = scans.as_array().cloned().unwrap_or_default();
            let finished = scans
                .iter()
                .filter(|s| matches!(s["status"].as_str(), Some("done" | "failed")))
                .count();
            if finished >= n {
                return scans;
            }
            assert!(
                Instant::now() < deadline,
                "only {finished} of {n} scans finished in {secs} s: {scans:#?}"
            );
            std::thread::sleep(Duration::from_millis(250));
        }
    }

    /// The daemon's peak resident memory so far (VmHWM), KiB.
    pub fn peak_rss_kib(&self) -> u64 {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.child.id()))
            .unwrap_or_default();
        status
            .lines()
            .find_map(|l| l.strip_prefix("VmHWM:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
            .unwrap_or(0)
    }

    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// SIGTERM, then waits (at most 60 s) for a clean exit; returns its status code.
    pub fn terminate(&mut self) -> Option<i32> {
        let _ = Command::new("kill")
            .arg("-TERM")
            .arg(self.child.id().to_string())
            .status();
        let deadline = Instant::now() + Duration::from_secs(60);
        while Instant::now() < deadline {
            if let Ok(Some(status)) = self.child.try_wait() {
                return status.code();
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        self.kill();
        None
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        self.kill();
    }
}

pub fn client() -> reqwest::blocking::Client {
    reqwest::blocking::Client::builder()
        .timeout(Duration::from_secs(60))
        .build()
        .expect("http client")
}

/// Copies `file` into `inbox` the safe way: as `NAME.part`, then renamed.
pub fn drop_scan(file: &Path, inbox: &Path, name: &str) {
    std::fs::create_dir_all(inbox).expect("inbox");
    let part = inbox.join(format!("{name}.part"));
    std::fs::copy(file, &part).expect("copy into the inbox");
    std::fs::rename(&part, inbox.join(name)).expect("rename in the inbox");
}

/// Runs the binary; panics with its stderr unless it succeeds.
pub fn run_ok(args: &[&std::ffi::OsStr]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_scan2twin"))
        .args(args)
        .output()
        .expect("run scan2twin");
    assert!(
        out.status.success(),
        "scan2twin {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}
