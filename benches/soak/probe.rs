//! The soak's view of the running daemon: the real binary started on port 0,
//! its process figures from `/proc/<pid>`, its `/metrics`, a thread timing
//! API reads while scans run, and the event log replayed over `/events`.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_scan2twin");

/// `scan2twin serve` on 127.0.0.1 port 0; killed when dropped.
pub struct Daemon {
    pub child: Child,
    /// `http://127.0.0.1:PORT`.
    pub root: String,
    /// Every line it printed on stdout after the address line.
    pub stdout: Arc<Mutex<Vec<String>>>,
}

impl Daemon {
    /// Starts the daemon on `config` (logs at `warn` into `stderr_log`).
    pub fn start(config: &Path, stderr_log: &Path) -> Daemon {
        let mut child = Command::new(BIN)
            .args(["-q", "--config"])
            .arg(config)
            .args(["serve", "--listen", "127.0.0.1:0"])
            .env("SCAN2TWIN_LOG", "warn")
            .env_remove("SCAN2TWIN_DATA_DIR")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(stderr_log).expect("daemon log"))
            .spawn()
            .expect("start scan2twin serve");
        let out = child.stdout.take().expect("stdout");
        let (tx, rx) = mpsc::channel();
        let stdout = Arc::new(Mutex::new(Vec::new()));
        let lines = stdout.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                if let Some(rest) = line.strip_prefix("scan2twin serving http://") {
                    let _ = tx.send(rest.split('/').next().unwrap_or_default().to_string());
                } else if let Ok(mut l) = lines.lock() {
                    l.push(line);
                }
            }
        });
        let addr = rx
            .recv_timeout(Duration::from_secs(120))
            .expect("the daemon said where it listens");
        Daemon {
            child,
            root: format!("http://{addr}"),
            stdout,
        }
    }

    /// Resident memory (VmRSS) and its peak (VmHWM), bytes.
    pub fn rss_bytes(&self) -> (u64, u64) {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.child.id()))
            .unwrap_or_default();
        let kib = |key: &str| -> u64 {
            status
                .lines()
                .find_map(|l| l.strip_prefix(key))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
                .unwrap_or(0)
        };
        (kib("VmRSS:") * 1024, kib("VmHWM:") * 1024)
    }

    /// Open file descriptors and threads.
    pub fn fds_and_threads(&self) -> (usize, usize) {
        let count = |dir: String| std::fs::read_dir(dir).map_or(0, |d| d.count());
        let pid = self.child.id();
        (
            count(format!("/proc/{pid}/fd")),
            count(format!("/proc/{pid}/task")),
        )
    }

    /// `/metrics` as `series → value` (series with their labels, as printed).
    pub fn metrics(&self) -> BTreeMap<String, f64> {
        let text = get_text(&format!("{}/metrics", self.root)).unwrap_or_default();
        text.lines()
            .filter(|l| !l.starts_with('#'))
            .filter_map(|l| {
                let (series, value) = l.rsplit_once(' ')?;
                Some((series.to_string(), value.parse().ok()?))
            })
            .collect()
    }

    /// Scans finished (done + failed), by the store's counts on `/metrics`.
    pub fn finished(&self) -> Option<(u64, u64)> {
        let m = self.metrics();
        let done = *m.get("scan2twin_scans{status=\"done\"}")?;
        let failed = *m.get("scan2twin_scans{status=\"failed\"}")?;
        Some((done as u64, failed as u64))
    }

    /// Every scan row, following `next` links when the list is paginated.
    pub fn scans(&self) -> Vec<serde_json::Value> {
        let mut out = Vec::new();
        let mut url = format!("{}/api/v1/scans?limit=500", self.root);
        for _ in 0..1000 {
            let Some(page) = get_text(&url).and_then(|t| serde_json::from_str(&t).ok()) else {
                break;
            };
            let page: serde_json::Value = page;
            let (items, next) = match &page {
                serde_json::Value::Array(a) => (a.clone(), None),
                o => (
                    o["items"].as_array().cloned().unwrap_or_default(),
                    o["next"].as_str().map(str::to_string),
                ),
            };
            out.extend(items);
            match next {
                Some(n) if n.starts_with("http") => url = n,
                Some(n) => url = format!("{}{}", self.root, n),
                None => break,
            }
        }
        out
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn client() -> reqwest::blocking::Client {
    reqwest::blocking::Client::builder()
        .timeout(Duration::from_secs(30))
        .build()
        .expect("http client")
}

/// A GET's body when it answered 2xx.
pub fn get_text(url: &str) -> Option<String> {
    let r = client().get(url).send().ok()?;
    r.status().is_success().then_some(())?;
    r.text().ok()
}

/// Latencies of API reads, per route, and the reads that failed by reason.
#[derive(Debug, Default, Clone)]
pub struct Latencies {
    pub secs: BTreeMap<&'static str, Vec<f64>>,
    /// "GET route: status or error" → how often.
    pub errors: BTreeMap<String, usize>,
}

/// Times `GET` of `routes` in turn, every `pause`, until `stop` is set.
pub fn time_reads(
    root: String,
    routes: &'static [&'static str],
    pause: Duration,
    stop: Arc<AtomicBool>,
) -> std::thread::JoinHandle<Latencies> {
    std::thread::spawn(move || {
        let c = client();
        let mut out = Latencies::default();
        while !stop.load(Ordering::Relaxed) {
            for route in routes {
                let t = Instant::now();
                let got = c
                    .get(format!("{root}{route}"))
                    .send()
                    .and_then(|r| r.error_for_status())
                    .and_then(|r| r.bytes());
                match got {
                    Ok(_) => out
                        .secs
                        .entry(route)
                        .or_default()
                        .push(t.elapsed().as_secs_f64()),
                    Err(e) => {
                        let why = e
                            .status()
                            .map_or_else(|| e.without_url().to_string(), |s| s.to_string());
                        *out.errors.entry(format!("GET {route}: {why}")).or_default() += 1;
                    }
                }
            }
            std::thread::sleep(pause);
        }
        out
    })
}

/// The `q` quantile (0–1) of `values` (nearest rank), seconds.
pub fn quantile(values: &[f64], q: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[rank - 1]
}

/// Every stored event (id → kind), replayed over `/events` from the start;
/// complete once nothing new came for `quiet` (at most `limit` in all).
pub fn replay_events(root: &str, quiet: Duration, limit: Duration) -> BTreeMap<String, String> {
    let events = Arc::new(Mutex::new(BTreeMap::new()));
    let out = events.clone();
    let url = format!("{root}/api/v1/events");
    std::thread::spawn(move || {
        let c = reqwest::blocking::Client::builder()
            .timeout(Duration::from_secs(3600))
            .build()
            .expect("client");
        let Ok(r) = c.get(url).header("Last-Event-ID", "E-00000000").send() else {
            return;
        };
        let (mut id, mut kind) = (String::new(), String::new());
        for line in BufReader::new(r).lines().map_while(Result::ok) {
            if let Some(v) = line.strip_prefix("id:") {
                id = v.trim().to_string();
            } else if let Some(v) = line.strip_prefix("event:") {
                kind = v.trim().to_string();
            } else if line.is_empty() && !id.is_empty() {
                if let Ok(mut e) = out.lock() {
                    e.insert(std::mem::take(&mut id), std::mem::take(&mut kind));
                }
            }
        }
    });
    let (start, mut seen, mut since) = (Instant::now(), 0, Instant::now());
    while start.elapsed() < limit {
        std::thread::sleep(Duration::from_millis(200));
        let n = events.lock().map_or(0, |e| e.len());
        if n != seen {
            (seen, since) = (n, Instant::now());
        } else if n > 0 && since.elapsed() >= quiet {
            break;
        }
    }
    let e = events.lock().map(|e| e.clone()).unwrap_or_default();
    e
}

/// The twin database's pages in use (its WAL included), bytes; 0 when unreadable.
pub fn store_bytes(db: &Path) -> u64 {
    let flags = rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY;
    let Ok(c) = rusqlite::Connection::open_with_flags(db, flags) else {
        return 0;
    };
    c.query_row(
        "SELECT page_count * page_size FROM pragma_page_count(), pragma_page_size()",
        [],
        |r| r.get::<_, i64>(0),
    )
    .map_or(0, |b| b.max(0) as u64)
}

/// Bytes of a file, 0 when it is not there.
pub fn file_bytes(path: &Path) -> u64 {
    std::fs::metadata(path).map_or(0, |m| m.len())
}

/// Bytes of every file under `dir`.
pub fn tree_bytes(dir: &Path) -> u64 {
    let mut total = 0;
    let mut stack: Vec<PathBuf> = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            match e.file_type() {
                Ok(t) if t.is_dir() => stack.push(e.path()),
                Ok(_) => total += e.metadata().map_or(0, |m| m.len()),
                Err(_) => {}
            }
        }
    }
    total
}
