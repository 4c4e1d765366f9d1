//! What the daemon tests share: the real binary started on port 0 (and killed
//! by a guard, even when a test fails), a local webhook receiver, an SSE
//! reader, a small simulated hall and its rescan.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_scan2twin"))
}

/// Polls `f` until it returns `Some` or `secs` pass (then panics with `what`).
pub fn wait_for<T>(secs: u64, what: &str, mut f: impl FnMut() -> Option<T>) -> T {
    let deadline = Instant::now() + Duration::from_secs(secs);
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(
            Instant::now() < deadline,
            "timed out after {secs} s waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// A running `scan2twin serve`; killed (SIGKILL) when dropped.
pub struct Daemon {
    child: Child,
    pub addr: SocketAddr,
    pub stdout: Arc<Mutex<Vec<String>>>,
    pub stderr_log: PathBuf,
}

impl Daemon {
    /// Starts `serve --listen 127.0.0.1:0` with `config`; waits for its URL line.
    pub fn start(config: &Path) -> Daemon {
        Daemon::start_logging(config, "info")
    }

    /// The same, logging at `level` (`SCAN2TWIN_LOG`) into `stderr_log`.
    pub fn start_logging(config: &Path, level: &str) -> Daemon {
        let n = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_nanos();
        let stderr_log = config.with_file_name(format!("daemon-{n}.stderr.log"));
        let mut child = bin()
            .arg("--config")
            .arg(config)
            .args(["serve", "--listen", "127.0.0.1:0"])
            .env("SCAN2TWIN_LOG", level)
            .env_remove("SCAN2TWIN_DATA_DIR")
            .env_remove("SCAN2TWIN_SERVER_TOKEN")
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(&stderr_log).unwrap())
            .spawn()
            .expect("start scan2twin serve");
        let out = child.stdout.take().unwrap();
        let stdout = Arc::new(Mutex::new(Vec::new()));
        let (tx, rx) = std::sync::mpsc::channel();
        let lines = stdout.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                if let Some(rest) = line.strip_prefix("scan2twin serving http://") {
                    let addr = rest.split('/').next().unwrap_or_default().to_string();
                    let _ = tx.send(addr);
                }
                lines.lock().unwrap().push(line);
            }
        });
        let mut daemon = Daemon {
            child,
            addr: "0.0.0.0:0".parse().unwrap(),
            stdout,
            stderr_log,
        };
        match rx.recv_timeout(Duration::from_secs(60)) {
            Ok(addr) => daemon.addr = addr.parse().expect("address in the serving line"),
            Err(_) => panic!("the daemon printed no serving line: {}", daemon.stderr()),
        }
        daemon
    }

    pub fn url(&self, path: &str) -> String {
        format!("http://{}/api/v1{path}", self.addr)
    }

    pub fn stderr(&self) -> String {
        std::fs::read_to_string(&self.stderr_log).unwrap_or_default()
    }

    /// `kill -9`: no shutdown, nothing flushed.
    pub fn kill9(mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// SIGTERM, then waits (at most `secs`) for the exit; returns the exit code.
    pub fn terminate(mut self, secs: u64) -> Option<i32> {
        let pid = self.child.id().to_string();
        let _ = Command::new("kill").args(["-s", "TERM", &pid]).status();
        wait_for(secs, "the daemon to stop after SIGTERM", || {
            self.child.try_wait().ok().flatten()
        })
        .code()
    }

    pub fn get_json(&self, path: &str) -> serde_json::Value {
        let r = http().get(self.url(path)).send().expect("GET");
        assert!(r.status().is_success(), "GET {path}: {}", r.status());
        serde_json::from_str(&r.text().expect("body")).expect("JSON")
    }

    /// `/metrics`, parsed (see [`parse_prometheus`]).
    pub fn metrics(&self) -> BTreeMap<String, f64> {
        let r = http()
            .get(self.url("/metrics"))
            .send()
            .expect("GET /metrics");
        parse_prometheus(&r.text().expect("body"))
    }

    /// Waits until `n` scans are done (or failed); returns the scans.
    pub fn wait_scans_finished(&self, n: usize, secs: u64) -> Vec<serde_json::Value> {
        wait_for(secs, &format!("{n} scans processed"), || {
            let scans = self.get_json("/scans");
            let list = scans.as_array()?.clone();
            let finished = list
                .iter()
                .filter(|s| s["status"] == "done" || s["status"] == "failed")
                .count();
            (finished >= n).then_some(list)
        })
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

pub fn http() -> reqwest::blocking::Client {
    reqwest::blocking::Client::builder()
        .timeout(Duration::from_secs(30))
        .build()
        .unwrap()
}

/// Copies a scan into the inbox the safe way (`NAME.part`, then rename).
pub fn drop_scan(scan: &Path, inbox: &Path, name: &str) {
    std::fs::create_dir_all(inbox).unwrap();
    let part = inbox.join(format!("{name}.part"));
    std::fs::copy(scan, &part).unwrap();
    std::fs::rename(&part, inbox.join(name)).unwrap();
}

/// One request the receiver got.
#[derive(Debug, Clone)]
pub struct Received {
    pub headers: BTreeMap<String, String>,
    pub body: Vec<u8>,
}

/// A local webhook receiver on `addr` answering 200 to every POST.
pub struct Receiver {
    pub got: Arc<Mutex<Vec<Received>>>,
}

impl Receiver {
    pub fn start(listener: TcpListener) -> Receiver {
        let got = Arc::new(Mutex::new(Vec::new()));
        let store = got.clone();
        std::thread::spawn(move || {
            for stream in listener.incoming().map_while(Result::ok) {
                let store = store.clone();
                std::thread::spawn(move || serve_one(stream, &store));
            }
        });
        Receiver { got }
    }

    pub fn received(&self) -> Vec<Received> {
        self.got.lock().unwrap().clone()
    }
}

/// Reads HTTP/1.1 requests off one connection and answers each with 200.
fn serve_one(stream: TcpStream, store: &Mutex<Vec<Received>>) {
    let _ = stream.set_read_timeout(Some(Duration::from_secs(30)));
    let mut writer = stream.try_clone().unwrap();
    let mut reader = BufReader::new(stream);
    while let Some((headers, body)) = crate::common::webhooks::read_request(&mut reader) {
        store.lock().unwrap().push(Received { headers, body });
        let _ = writer.write_all(b"HTTP/1.1 200 OK\r\ncontent-length: 0\r\n\r\n");
    }
}

/// One server-sent event.
#[derive(Debug, Clone)]
pub struct Sse {
    pub id: String,
    pub event: String,
    pub data: String,
}

/// Reads `/events` on a thread into a shared list (until the stream ends).
pub fn read_events(url: String, headers: Vec<(&'static str, String)>) -> Arc<Mutex<Vec<Sse>>> {
    let events = Arc::new(Mutex::new(Vec::new()));
    let out = events.clone();
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let client = reqwest::blocking::Client::builder()
            .timeout(Duration::from_secs(300))
            .build()
            .unwrap();
        let mut req = client.get(url);
        for (k, v) in headers {
            req = req.header(k, v);
        }
        let response = req.send().expect("GET /events");
        assert_eq!(response.status(), 200);
        let _ = ready_tx.send(());
        let (mut id, mut event, mut data) = (String::new(), String::new(), String::new());
        for line in BufReader::new(response).lines().map_while(Result::ok) {
            if line.is_empty() {
                if !data.is_empty() {
                    out.lock().unwrap().push(Sse {
                        id: id.clone(),
                        event: event.clone(),
                        data: data.clone(),
                    });
                }
                (id, event, data) = (String::new(), String::new(), String::new());
            } else if let Some(v) = line.strip_prefix("id:") {
                id = v.trim().to_string();
            } else if let Some(v) = line.strip_prefix("event:") {
                event = v.trim().to_string();
            } else if let Some(v) = line.strip_prefix("data:") {
                data.push_str(v.strip_prefix(' ').unwrap_or(v));
            }
        }
    });
    ready_rx
        .recv_timeout(Duration::from_secs(20))
        .expect("the event stream opened");
    events
}

/// A Prometheus text exposition, parsed: sample name with labels → value.
/// Panics on any line that is neither a comment nor a well-formed sample.
pub fn parse_prometheus(text: &str) -> BTreeMap<String, f64> {
    let mut samples = BTreeMap::new();
    let mut typed = BTreeMap::new();
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        if let Some(rest) = line.strip_prefix("# ") {
            let mut parts = rest.splitn(3, ' ');
            let (kind, name) = (parts.next().unwrap(), parts.next().expect("metric name"));
            assert!(valid_name(name), "bad metric name in {line:?}");
            if kind == "TYPE" {
                let t = parts.next().expect("type");
                assert!(
                    ["counter", "gauge", "histogram", "summary", "untyped"].contains(&t),
                    "{line:?}"
                );
                assert!(
                    typed.insert(name.to_string(), t.to_string()).is_none(),
                    "TYPE twice: {line:?}"
                );
            }
            continue;
        }
        let (series, value) = line
            .rsplit_once(' ')
            .unwrap_or_else(|| panic!("no value: {line:?}"));
        let value: f64 = match value {
            "+Inf" => f64::INFINITY,
            "-Inf" => f64::NEG_INFINITY,
            v => v
                .parse()
                .unwrap_or_else(|_| panic!("bad value in {line:?}")),
        };
        let name = series.split('{').next().unwrap();
        assert!(valid_name(name), "bad name in {line:?}");
        if let Some(labels) = series.strip_prefix(name) {
            if !labels.is_empty() {
                assert!(
                    labels.starts_with('{') && labels.ends_with('}'),
                    "labels in {line:?}"
                );
                for pair in labels[1..labels.len() - 1].split(',') {
                    let (k, v) = pair
                        .split_once('=')
                        .unwrap_or_else(|| panic!("label in {line:?}"));
                    assert!(
                        valid_name(k) && v.starts_with('"') && v.ends_with('"'),
                        "label {pair:?} in {line:?}"
                    );
                }
            }
        }
        let base = ["_bucket", "_sum", "_count", "_total"]
            .iter()
            .find_map(|s| name.strip_suffix(s).filter(|b| typed.contains_key(*b)))
            .unwrap_or(name);
        assert!(
            typed.contains_key(base) || typed.contains_key(name),
            "sample before its TYPE: {line:?}"
        );
        assert!(
            samples.insert(series.to_string(), value).is_none(),
            "sample twice: {line:?}"
        );
    }
    // OpenMetrics names a counter's family without `_total`: no other metric may take that name.
    for (name, t) in &typed {
        if let (Some(family), "counter") = (name.strip_suffix("_total"), t.as_str()) {
            assert!(
                !typed.contains_key(family),
                "{family} clashes with the counter {name}"
            );
        }
    }
    samples
}

fn valid_name(name: &str) -> bool {
    let mut chars = name.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_' || c == ':')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_' || c == ':')
}
