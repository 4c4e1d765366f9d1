//! Soak benchmark (issue 33; prints figures): `cargo bench --no-default-features
//! --bench soak -- --scans 200`.
//!
//! The real release binary runs `serve` on 127.0.0.1 port 0 over a library of
//! three real models. The bench feeds it `--scans N` files through the inbox,
//! keeping at most two waiting: small simulated rescans of a 10 × 8 m hall
//! (some renamed in from `NAME.part`, some copied in place), byte-identical
//! duplicates under new names, and corrupt files (a truncated PLY, random
//! bytes, an empty PCD, a text cloud without numbers). Webhooks go to a
//! receiver in the bench that is down half the time (windows of
//! `--window-secs`: up, 503, up, refusing connections). A thread times
//! `GET /api/v1/layout` and `GET /api/v1/scans` while the scans run.
//!
//! It prints, at scan 10, 50, 100, 150 and N (each taken with the queue
//! drained): resident memory, open fds, threads, database and scan-file
//! bytes; then whether every file was done or quarantined exactly once, whether
//! every event was delivered once the receiver stayed up, and the API's p50 /
//! p99 / max. `--timeout-mins` (default 60) ends a stuck run with status 1.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
#[path = "soak/plan.rs"]
mod plan;
#[path = "soak/probe.rs"]
mod probe;
#[path = "soak/receiver.rs"]
mod receiver;
#[path = "soak/report.rs"]
mod report;

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use plan::{Drop, Inputs};
use probe::Daemon;
use receiver::Receiver;
use report::Checkpoint;

/// The soak's knobs (`--name value` after `--`).
#[derive(Debug, Clone)]
pub struct Args {
    /// Files fed in all.
    pub scans: usize,
    /// Every this many a corrupt file.
    pub corrupt_every: usize,
    /// Every this many (when not corrupt) a duplicate of the last good one.
    pub duplicate_every: usize,
    /// Distinct rescans cycled through.
    pub rescans: usize,
    /// Length of one receiver window (up, 503, up, refusing), seconds.
    pub window_secs: f64,
    /// The whole run's limit, minutes.
    pub timeout_mins: f64,
}

impl Args {
    fn parse() -> Args {
        let mut a = Args {
            scans: 200,
            corrupt_every: 10,
            duplicate_every: 7,
            rescans: 6,
            window_secs: 15.0,
            timeout_mins: 60.0,
        };
        let argv: Vec<String> = std::env::args().skip(1).collect();
        let mut it = argv.iter();
        while let Some(flag) = it.next() {
            if flag == "--bench" {
                continue; // cargo bench passes it
            }
            let value = it.next().map(String::as_str).unwrap_or("");
            let bad = || -> ! {
                eprintln!("soak: {flag} {value:?}: expected --scans N, --corrupt-every N, --duplicate-every N, --rescans N, --window-secs S or --timeout-mins M");
                std::process::exit(2)
            };
            let n = || value.parse::<usize>().ok().filter(|n| *n > 0);
            let f = || value.parse::<f64>().ok().filter(|x| *x > 0.0);
            match flag.as_str() {
                "--scans" => a.scans = n().unwrap_or_else(|| bad()),
                "--corrupt-every" => a.corrupt_every = n().unwrap_or_else(|| bad()),
                "--duplicate-every" => a.duplicate_every = n().unwrap_or_else(|| bad()),
                "--rescans" => a.rescans = n().unwrap_or_else(|| bad()),
                "--window-secs" => a.window_secs = f().unwrap_or_else(|| bad()),
                "--timeout-mins" => a.timeout_mins = f().unwrap_or_else(|| bad()),
                _ => bad(),
            }
        }
        a
    }
}

/// The daemon's pid for the watchdog (0: not started).
static DAEMON_PID: AtomicU32 = AtomicU32::new(0);
/// The scratch folder, for the watchdog to remove.
static SCRATCH: std::sync::OnceLock<std::path::PathBuf> = std::sync::OnceLock::new();

/// Ends a stuck run: kills the daemon, removes the scratch folder, exits with status 1.
fn abort(why: &str) -> ! {
    eprintln!("soak: {why}; stopping");
    let pid = DAEMON_PID.load(Ordering::Relaxed);
    if pid != 0 {
        // SAFETY: kill(2) on the child this bench started.
        unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) };
    }
    if let Some(dir) = SCRATCH.get() {
        let _ = std::fs::remove_dir_all(dir);
    }
    std::process::exit(1)
}

/// Ends the whole run after `limit`.
fn watchdog(limit: Duration) {
    std::thread::spawn(move || {
        std::thread::sleep(limit);
        abort(&format!("hard timeout after {:.0} s", limit.as_secs_f64()));
    });
}

fn config(dir: &Path, receiver: &Receiver) -> std::path::PathBuf {
    let cfg = dir.join("soak.toml");
    let text = format!(
        "data_dir = {:?}\n[inbox]\nstable_ms = 200\n\
         [delivery]\nretry_base_secs = 0.2\nretry_cap_secs = 2.0\npoll_secs = 0.2\ntimeout_secs = 2\n\
         [[webhooks]]\nurl = \"http://{}/hook\"\nevents = [\"change\", \"scan_done\", \"scan_failed\"]\n",
        dir.join("var").display().to_string(),
        receiver.addr
    );
    std::fs::write(&cfg, text).expect("config");
    cfg
}

/// Waits until `until` holds for the daemon's finished count (bounded by the watchdog).
fn wait_finished(daemon: &Daemon, what: &str, until: impl Fn(u64) -> bool) {
    let start = Instant::now();
    loop {
        if let Some((done, failed)) = daemon.finished() {
            if until(done + failed) {
                return;
            }
        }
        if start.elapsed() > Duration::from_secs(900) {
            abort(&format!("{what}: not within 900 s"));
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Feeds every drop, at most two waiting; a checkpoint (queue drained) at
/// scan 10, 50, 100, 150 and the last.
fn feed(daemon: &Daemon, inbox: &Path, data: &Path, drops: &[Drop]) -> Vec<Checkpoint> {
    let n = drops.len();
    let marks: Vec<usize> = [10, 50, 100, 150, n]
        .into_iter()
        .filter(|k| *k <= n)
        .collect();
    let mut checkpoints = Vec::new();
    let start = Instant::now();
    for (k, d) in drops.iter().enumerate() {
        let fed = k as u64;
        wait_finished(daemon, "the backlog", |f| fed < f + 2);
        d.put(inbox);
        if marks.contains(&(k + 1)) && checkpoints.iter().all(|c: &Checkpoint| c.scans != k + 1) {
            wait_finished(daemon, "the queue to drain", |f| f > fed);
            std::thread::sleep(Duration::from_secs(1));
            let cp = Checkpoint::take(daemon, data, k + 1, start.elapsed().as_secs_f64());
            eprintln!("soak: {}", cp.line());
            checkpoints.push(cp);
        }
    }
    checkpoints
}

fn main() {
    let args = Args::parse();
    watchdog(Duration::from_secs_f64(args.timeout_mins * 60.0));
    let scratch = tempfile::tempdir().expect("scratch");
    let dir = scratch.path();
    let _ = SCRATCH.set(dir.to_path_buf());
    let t = Instant::now();
    let inputs = Inputs::build(dir, &args);
    let drops = inputs.drops(&args);
    eprintln!(
        "soak: inputs ready in {:.1} s: {} files to feed",
        t.elapsed().as_secs_f64(),
        drops.len()
    );
    let receiver = Receiver::start(Duration::from_secs_f64(args.window_secs));
    let cfg = config(dir, &receiver);
    let data = dir.join("var");
    let daemon = Daemon::start(&cfg, &dir.join("daemon.stderr.log"));
    DAEMON_PID.store(daemon.child.id(), Ordering::Relaxed);

    let stop = Arc::new(AtomicBool::new(false));
    let reads = probe::time_reads(
        daemon.root.clone(),
        &["/api/v1/layout", "/api/v1/scans"],
        Duration::from_millis(200),
        stop.clone(),
    );
    let t = Instant::now();
    let checkpoints = feed(&daemon, &data.join("inbox"), &data, &drops);
    let feed_secs = t.elapsed().as_secs_f64();
    stop.store(true, Ordering::Relaxed);
    let latencies = reads.join().expect("the latency thread");

    receiver.stay_up();
    let t = Instant::now();
    let drained = report::wait_outbox_drained(&daemon, Duration::from_secs(300));
    let drain_secs = t.elapsed().as_secs_f64();
    let events = probe::replay_events(
        &daemon.root,
        Duration::from_secs(3),
        Duration::from_secs(60),
    );
    let outcome = report::Outcome {
        args: &args,
        drops: &drops,
        checkpoints: &checkpoints,
        latencies: &latencies,
        feed_secs,
        drain_secs,
        drained,
        scans: daemon.scans(),
        events,
        delivered: receiver.delivered(),
        attempts: receiver.log(),
        quarantine: data.join("quarantine"),
        stdout: daemon.stdout.lock().map(|l| l.clone()).unwrap_or_default(),
        stderr_log: dir.join("daemon.stderr.log"),
        hall_bytes: probe::file_bytes(&inputs.hall),
    };
    let ok = outcome.print();
    drop(daemon);
    drop(scratch); // exit skips destructors
    std::process::exit(if ok { 0 } else { 1 });
}
