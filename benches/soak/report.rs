//! The soak's figures and verdicts: process and disk figures at checkpoints,
//! every fed file done or quarantined exactly once, every event delivered
//! exactly once after the receiver stayed up, and the API's latencies.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::plan::{Drop, Kind};
use super::probe::{self, Daemon, Latencies};
use super::receiver::Answer;
use super::Args;

const MIB: f64 = 1024.0 * 1024.0;

/// The daemon at one point of the feed, with the queue drained.
#[derive(Debug, Clone)]
pub struct Checkpoint {
    pub scans: usize,
    pub secs: f64,
    pub rss: u64,
    pub peak_rss: u64,
    pub fds: usize,
    pub threads: usize,
    /// The twin database's pages in use, and its WAL file.
    pub db: u64,
    pub db_wal: u64,
    /// Everything under scans/ and quarantine/.
    pub scan_files: u64,
}

impl Checkpoint {
    pub fn take(daemon: &Daemon, data: &Path, scans: usize, secs: f64) -> Checkpoint {
        let (rss, peak_rss) = daemon.rss_bytes();
        let (fds, threads) = daemon.fds_and_threads();
        Checkpoint {
            scans,
            secs,
            rss,
            peak_rss,
            fds,
            threads,
            db: probe::store_bytes(&data.join("twin.sqlite")),
            db_wal: probe::file_bytes(&data.join("twin.sqlite-wal")),
            scan_files: probe::tree_bytes(&data.join("scans"))
                + probe::tree_bytes(&data.join("quarantine")),
        }
    }

    pub fn line(&self) -> String {
        format!(
            "| {} | {:.0} s | {:.1} MiB | {:.1} MiB | {} | {} | {:.2} MiB | {:.2} MiB | {:.1} MiB |",
            self.scans,
            self.secs,
            self.rss as f64 / MIB,
            self.peak_rss as f64 / MIB,
            self.fds,
            self.threads,
            self.db as f64 / MIB,
            self.db_wal as f64 / MIB,
            self.scan_files as f64 / MIB
        )
    }
}

/// Waits until the outbox holds nothing pending; false when `limit` passed.
pub fn wait_outbox_drained(daemon: &Daemon, limit: Duration) -> bool {
    let start = Instant::now();
    while start.elapsed() < limit {
        let m = daemon.metrics();
        let pending = m
            .get("scan2twin_webhook_outbox{state=\"pending\"}")
            .copied();
        if m.contains_key("scan2twin_queue_depth") && pending.unwrap_or(0.0) == 0.0 {
            return true;
        }
        std::thread::sleep(Duration::from_millis(250));
    }
    false
}

/// Everything the soak saw, for the verdicts.
pub struct Outcome<'a> {
    pub args: &'a Args,
    pub drops: &'a [Drop],
    pub checkpoints: &'a [Checkpoint],
    pub latencies: &'a Latencies,
    pub feed_secs: f64,
    pub drain_secs: f64,
    pub drained: bool,
    pub scans: Vec<serde_json::Value>,
    /// Event id → kind, every stored event.
    pub events: BTreeMap<String, String>,
    /// Event id → 200 answers.
    pub delivered: BTreeMap<String, usize>,
    pub attempts: Vec<(String, Answer)>,
    pub quarantine: PathBuf,
    pub stdout: Vec<String>,
    pub stderr_log: PathBuf,
    pub hall_bytes: u64,
}

impl Outcome<'_> {
    /// Prints every figure and verdict; true when no scan and no event was
    /// lost or duplicated.
    pub fn print(&self) -> bool {
        let a = self.args;
        println!(
            "soak: {} files ({} corrupt every {}th, duplicates every {}th, {} distinct rescans), hall scan {:.1} MiB; receiver windows {} s (up, 503, up, refused)",
            self.drops.len(),
            self.count(Kind::Corrupt),
            a.corrupt_every,
            a.duplicate_every,
            a.rescans,
            self.hall_bytes as f64 / MIB,
            a.window_secs
        );
        println!(
            "fed in {:.0} s ({:.2} s a file)",
            self.feed_secs,
            self.feed_secs / self.drops.len() as f64
        );
        self.print_checkpoints();
        let scans_ok = self.print_scans();
        let events_ok = self.print_events();
        self.print_latencies();
        self.print_log();
        let ok = scans_ok && events_ok;
        println!(
            "verdict: {}",
            if ok {
                "every scan and event exactly once"
            } else {
                "LOST OR DUPLICATED (see above)"
            }
        );
        ok
    }

    fn count(&self, kind: Kind) -> usize {
        self.drops.iter().filter(|d| d.kind == kind).count()
    }

    fn print_checkpoints(&self) {
        println!(
            "| scans | at | RSS | peak RSS | open fds | threads | database (pages) | WAL file | scan files |"
        );
        println!("|---|---|---|---|---|---|---|---|---|");
        for c in self.checkpoints {
            println!("{}", c.line());
        }
        let (Some(first), Some(last)) = (self.checkpoints.first(), self.checkpoints.last()) else {
            return;
        };
        if last.scans <= first.scans {
            return;
        }
        let n = (last.scans - first.scans) as f64;
        let growth = (last.rss as f64 / first.rss.max(1) as f64 - 1.0) * 100.0;
        println!(
            "RSS scan {} → {}: {:.1} → {:.1} MiB ({growth:+.1} %, goal ≤ +10 %: {}); open fds {} → {}",
            first.scans,
            last.scans,
            first.rss as f64 / MIB,
            last.rss as f64 / MIB,
            if growth <= 10.0 { "met" } else { "NOT met" },
            first.fds,
            last.fds
        );
        println!(
            "database growth: {:.1} KiB a scan (pages in use {:.2} → {:.2} MiB; WAL file {:.2} → {:.2} MiB); scan files {:.2} MiB a scan (retention off)",
            (last.db as f64 - first.db as f64) / n / 1024.0,
            first.db as f64 / MIB,
            last.db as f64 / MIB,
            first.db_wal as f64 / MIB,
            last.db_wal as f64 / MIB,
            (last.scan_files as f64 - first.scan_files as f64) / n / MIB
        );
    }

    /// Each fed name: one scan row with the expected status, one summary line,
    /// and (corrupt ones) one file in the quarantine.
    fn print_scans(&self) -> bool {
        let mut rows: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
        for s in &self.scans {
            let name = s["file_name"].as_str().unwrap_or("?");
            rows.entry(name)
                .or_default()
                .push(s["status"].as_str().unwrap_or("?"));
        }
        let quarantined: Vec<String> = std::fs::read_dir(&self.quarantine)
            .into_iter()
            .flatten()
            .flatten()
            .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| !n.ends_with(".reason.txt"))
            .collect();
        let (mut done, mut failed, mut wrong) = (0, 0, Vec::new());
        for d in self.drops {
            let want = if d.kind == Kind::Corrupt {
                "failed"
            } else {
                "done"
            };
            let got = rows.get(d.name.as_str()).cloned().unwrap_or_default();
            let lines = self
                .stdout
                .iter()
                .filter(|l| l.starts_with("S-") && l.contains(&format!(" {}: ", d.name)))
                .count();
            let q = quarantined
                .iter()
                .filter(|n| n.ends_with(&format!("-{}", d.name)))
                .count();
            let q_want = usize::from(d.kind == Kind::Corrupt);
            match got.as_slice() {
                ["done"] => done += 1,
                ["failed"] => failed += 1,
                _ => {}
            }
            if got != [want] || lines != 1 || q != q_want {
                wrong.push(format!(
                    "{}: rows {got:?} (want [{want}]), {lines} summary lines, {q} in quarantine",
                    d.name
                ));
            }
        }
        let (good, bad) = (
            self.drops.len() - self.count(Kind::Corrupt),
            self.count(Kind::Corrupt),
        );
        println!(
            "scans: {} fed ({good} to process, of them {} duplicates; {bad} corrupt) → {} rows: {done} done, {failed} quarantined; {} files in the quarantine",
            self.drops.len(),
            self.count(Kind::Duplicate),
            self.scans.len(),
            quarantined.len()
        );
        for w in wrong.iter().take(20) {
            println!("  WRONG {w}");
        }
        if quarantined.len() != bad {
            println!("  quarantine holds: {quarantined:?}");
        }
        self.print_timings();
        let ok = wrong.is_empty() && self.scans.len() == self.drops.len();
        println!(
            "every file done or quarantined exactly once: {}",
            if ok { "yes" } else { "NO" }
        );
        ok
    }

    /// Every event the webhook takes, answered 200 exactly once.
    fn print_events(&self) -> bool {
        let kinds = ["change", "scan_done", "scan_failed"];
        let wanted: Vec<&String> = self
            .events
            .iter()
            .filter(|(_, k)| kinds.contains(&k.as_str()))
            .map(|(id, _)| id)
            .collect();
        let missing: Vec<&&String> = wanted
            .iter()
            .filter(|id| !self.delivered.contains_key(**id))
            .collect();
        let twice: Vec<(&String, &usize)> =
            self.delivered.iter().filter(|(_, n)| **n > 1).collect();
        let unknown = self
            .delivered
            .keys()
            .filter(|id| !wanted.contains(id))
            .count();
        let by = |a: Answer| self.attempts.iter().filter(|(_, x)| *x == a).count();
        let mut per_kind: BTreeMap<&str, usize> = BTreeMap::new();
        for k in self.events.values() {
            *per_kind.entry(k.as_str()).or_default() += 1;
        }
        println!(
            "events stored: {} {per_kind:?}; for the webhook: {}",
            self.events.len(),
            wanted.len()
        );
        println!(
            "receiver: {} requests: {} answered 200, {} answered 503, {} cut by a refusing window (plus connections refused); outbox drained {:.1} s after it stayed up{}",
            self.attempts.len(),
            by(Answer::Ok),
            by(Answer::Unavailable),
            by(Answer::Cut),
            self.drain_secs,
            if self.drained { "" } else { " — NOT DRAINED" }
        );
        println!(
            "delivered: {} of {} exactly once, {} missing, {} more than once, {} not in the event log",
            wanted.iter().filter(|id| self.delivered.get(**id) == Some(&1)).count(),
            wanted.len(),
            missing.len(),
            twice.len(),
            unknown
        );
        for id in missing.iter().take(10) {
            println!("  MISSING {id}");
        }
        for (id, n) in twice.iter().take(10) {
            println!("  TWICE {id}: {n} × 200");
        }
        let ok = self.drained
            && missing.is_empty()
            && twice.is_empty()
            && unknown == 0
            && !wanted.is_empty();
        println!(
            "every event delivered exactly once: {}",
            if ok { "yes" } else { "NO" }
        );
        ok
    }

    /// The done scans' stage times (the store's `timings`), mean and max.
    fn print_timings(&self) {
        let mut stages: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        for s in self.scans.iter().filter(|s| s["status"] == "done") {
            if let Some(t) = s["timings"].as_object() {
                for (k, v) in t {
                    if let Some(x) = v.as_f64() {
                        stages.entry(k.clone()).or_default().push(x);
                    }
                }
            }
        }
        let text: Vec<String> = stages
            .iter()
            .map(|(k, v)| {
                let max = v.iter().copied().fold(0.0, f64::max);
                format!(
                    "{k} {:.2} (max {max:.2})",
                    v.iter().sum::<f64>() / v.len() as f64
                )
            })
            .collect();
        println!("done scans' stage times, mean s: {}", text.join(", "));
    }

    fn print_latencies(&self) {
        println!("| API read while scans ran | requests | p50 | p99 | max |");
        println!("|---|---|---|---|---|");
        for (route, v) in &self.latencies.secs {
            println!(
                "| GET {route} | {} | {:.1} ms | {:.1} ms | {:.1} ms |",
                v.len(),
                probe::quantile(v, 0.5) * 1e3,
                probe::quantile(v, 0.99) * 1e3,
                probe::quantile(v, 1.0) * 1e3
            );
        }
        println!("failed reads: {:?}", self.latencies.errors);
    }

    /// How many WARN and ERROR records the daemon logged, and the first errors.
    fn print_log(&self) {
        let log = std::fs::read_to_string(&self.stderr_log).unwrap_or_default();
        let warn = log.lines().filter(|l| l.contains(" WARN ")).count();
        let errors: Vec<&str> = log.lines().filter(|l| l.contains("ERROR")).collect();
        println!("daemon log: {warn} WARN, {} ERROR records", errors.len());
        for e in errors.iter().take(5) {
            println!("  {e}");
        }
    }
}
