//! `scan2twin serve [--demo] [--listen ADDR] [--rerun FILE.rrd] [--worker-id ID]`: run
//! the daemon (see [`scan2twin::daemon`]); `--worker-id` names it in the store's leases
//! (`[worker] id`). With `--demo`, a generated model library is set up
//! (when none exists) and the demo's scan and rescan are dropped into the inbox
//! once the daemon listens, so a newcomer sees it work end to end. On a
//! terminal each scan's read shows as a bar (the log then leaves out the
//! per-10 % records; see `logging`).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{Context, Result};

use scan2twin::config::Settings;
use scan2twin::daemon::DataDirs;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Seed a generated model library and feed the demo's scan and rescan through the inbox.
    #[arg(long)]
    pub demo: bool,
    /// Address to listen on (overrides [server] listen; port 0 picks a free port).
    #[arg(long, value_name = "ADDR")]
    pub listen: Option<String>,
    /// Log every scan into this one Rerun file (as `[rerun] sink = "rolling"`, `path = FILE`).
    #[arg(long, value_name = "FILE.rrd")]
    pub rerun: Option<PathBuf>,
    /// This daemon's name in the store's leases and the log (overrides [worker] id and
    /// SCAN2TWIN_WORKER_ID; default host:pid). Never two running daemons with one id.
    #[arg(long, value_name = "ID")]
    pub worker_id: Option<String>,
}

/// Runs the daemon; `bars`: draw a bar per scan being read (stderr is a terminal).
pub fn run(args: &Args, settings: &Settings, bars: bool) -> Result<()> {
    let mut settings = settings.clone();
    if let Some(listen) = &args.listen {
        settings.server.listen = listen.clone();
    }
    if let Some(id) = &args.worker_id {
        settings.worker.id = Some(id.clone());
        settings
            .worker
            .check()
            .map_err(|e| super::UsageError(format!("--worker-id: {e}")))?;
    }
    if let Some(file) = &args.rerun {
        settings.rerun.sink = scan2twin::config::RerunSink::Rolling;
        settings.rerun.path = Some(file.clone());
    }
    if !scan2twin::viz::BUILT && settings.rerun.sink != scan2twin::config::RerunSink::Off {
        return Err(super::UsageError(format!(
            "--rerun / [rerun] sink: {}",
            scan2twin::viz::Error::NotBuilt
        ))
        .into());
    }
    let demo = if args.demo {
        Some(prepare_demo(&settings)?)
    } else {
        None
    };
    if bars {
        show_read_bars();
    }
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    runtime.block_on(scan2twin::daemon::serve(settings, move |addr, dirs| {
        println!(
            "scan2twin serving http://{addr}/api/v1 — data in {}, drop scans into {}",
            dirs.data.display(),
            dirs.inbox.display()
        );
        println!("dashboard: http://{addr}/ · Ctrl-C stops (the scan in progress finishes first)");
        if let Some(scans) = demo {
            let inbox = dirs.inbox.clone();
            std::thread::spawn(move || drop_into_inbox(&scans, &inbox));
        }
    }))
}

/// A bar per scan while the daemon reads it, cleared once the read is done (the
/// scan's line follows when it is processed).
fn show_read_bars() {
    let bars: Mutex<HashMap<String, indicatif::ProgressBar>> = Mutex::default();
    scan2twin_service::state::progress::watch_reads(move |id, p| {
        let Ok(mut bars) = bars.lock() else {
            return;
        };
        let bar = bars
            .entry(id.to_string())
            .or_insert_with(|| super::progress::bar(0, &format!("{id} reading")));
        if super::progress::show_read(bar, p) {
            bars.remove(id);
        }
    });
}

/// The demo's library (generated models, unless a library exists) and its two
/// simulated scans, under `<data_dir>/demo-input`.
fn prepare_demo(settings: &Settings) -> Result<Vec<PathBuf>> {
    let dirs = DataDirs::of(settings)?;
    let scan2twin::library::LibraryLocation::Sqlite(library) = &dirs.library else {
        anyhow::bail!("serve --demo seeds a SQLite library: unset [library] url (SCAN2TWIN_LIBRARY_URL) for the demo");
    };
    let input = dirs.data.join("demo-input");
    std::fs::create_dir_all(&input).with_context(|| format!("creating {}", input.display()))?;
    let input = std::fs::canonicalize(&input).unwrap_or(input);
    println!(
        "demo: generating the model library and two simulated scans in {}",
        input.display()
    );
    let candidates = super::demo::build_library(library, &input, None)?;
    let scans = super::demo::simulate_pair(&input, library, &candidates, 8, 1)?;
    println!(
        "demo: {} models, a hall with {} machines; the rescan moves, removes and adds some",
        candidates.len(),
        scans.machines
    );
    Ok(vec![scans.scan1, scans.scan2])
}

/// Copies each file into the inbox the safe way: as `NAME.part`, then renamed.
fn drop_into_inbox(files: &[PathBuf], inbox: &Path) {
    for file in files {
        let Some(name) = file.file_name() else {
            continue;
        };
        let part = inbox.join(format!("{}.part", name.to_string_lossy()));
        let done =
            std::fs::copy(file, &part).and_then(|_| std::fs::rename(&part, inbox.join(name)));
        match done {
            Ok(()) => println!("demo: dropped {} into the inbox", name.to_string_lossy()),
            Err(e) => eprintln!("error: demo: {}: {e}", part.display()),
        }
    }
}
