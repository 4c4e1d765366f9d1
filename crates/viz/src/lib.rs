//! Rerun logging: what the twin believes, scan by scan, in the Rerun viewer.
//!
//! Every processed scan is logged on the `scan` sequence timeline (and on
//! `time`, the scan's own time) under one entity tree:
//!
//! ```text
//! world/scan/points           the scan, thinned to `max_points`, coloured by segment, floor dimmed
//! world/scan/ceiling          the structure above the tallest machine (ceiling, upper walls),
//!                             left out of the 3-D view and the plan by the blueprint
//! world/scan/stations         where the scanner stood
//! world/regions               the regions registered (first scans), labelled boxes
//! world/models/<model>/<st>   each library model's mesh, logged once, one instance per placement
//! world/facilities            every facility's box, coloured by status, labelled "F-0001 model"
//! world/changes/moved         arrows from old to new position
//! world/changes/removed       ghost boxes at the last pose
//! world/changes/added         highlighted boxes (added and replaced)
//! plan/…                      the same, top-down (2-D, y flipped so north stays up)
//! log/changes                 one text entry per change, with its numbers
//! ```
//!
//! Logging is best effort: a viewer that is not running, a full disk or a slow
//! sink logs a WARN and never fails a scan. The daemon logs from a thread of its
//! own behind a queue of one ([`VizWorker`]), so a stalled sink costs scans
//! nothing; the CLI logs in line and flushes before it exits.
//!
//! The daemon's `serve` sink keeps the recording in a gRPC server of its own
//! ([`live`]: where it listens, which facility is which instance), and
//! [`web`] hands out the Rerun web viewer bundled in the pinned crate, which
//! the daemon serves at `/viewer` (docs/viewer.md).
//!
//! The Rerun SDK is behind the cargo feature `rerun` (on by default). Built
//! without it, [`Viz::open`] refuses any sink with [`Error::NotBuilt`], so
//! `--rerun` says so instead of being silently ignored, and [`web::asset`]
//! answers [`web::NoViewer::NotBuilt`].

#[cfg(feature = "rerun")]
mod blueprint;
pub mod live;
#[cfg(feature = "rerun")]
mod log;
#[cfg(feature = "rerun")]
mod meshes;
#[cfg(feature = "rerun")]
mod recorder;
#[cfg(feature = "rerun")]
mod scene;
mod settings;
pub mod web;
mod worker;

use std::path::PathBuf;

use scan2twin_geom::layout::Layout;
use scan2twin_twin::ScanReport;
pub use settings::{RerunSettings, RerunSink, UnknownSink};

pub use worker::VizWorker;

/// Whether this build logs to Rerun at all (cargo feature `rerun`).
pub const BUILT: bool = cfg!(feature = "rerun");

/// Why a recording could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("this scan2twin was built without Rerun support (cargo feature `rerun`); rebuild with default features to use --rerun or [rerun] sink")]
    NotBuilt,
    #[error("{}: cannot create the Rerun recording folder: {source}", path.display())]
    Folder {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: cannot open the Rerun recording: {detail}", path.display())]
    Open { path: PathBuf, detail: String },
    #[error("{url}: cannot connect the Rerun recording: {detail}")]
    Connect { url: String, detail: String },
    #[error("[rerun] grpc_listen = {listen:?}: cannot serve the recording there: {detail}")]
    Serve { listen: String, detail: String },
}

/// Where a recording goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// Nothing is logged.
    Off,
    /// One recording into this `.rrd` file (`--rerun FILE.rrd`, the rolling sink).
    File(PathBuf),
    /// One `.rrd` per scan in this folder, all of one recording id.
    PerScan(PathBuf),
    /// A running viewer over gRPC (`rerun+http://…/proxy`).
    Grpc(String),
    /// A gRPC server of the recording's own at `listen` (`IP:PORT`), keeping
    /// at most `memory_mb` MiB for viewers that connect later.
    Serve { listen: String, memory_mb: u64 },
}

/// What a [`Viz`] needs besides the scans.
#[derive(Debug, Clone)]
pub struct VizOptions {
    pub target: Target,
    /// Most scan points per scan. Default 1 000 000.
    pub max_points: usize,
    /// The model library the meshes come from (a SQLite file or PostgreSQL).
    pub library: scan2twin_library::LibraryLocation,
    /// Shared by every file of one daemon's life, so the viewer merges them.
    pub recording_id: String,
}

impl VizOptions {
    /// The daemon's options from `[rerun]`; `cli_file` (`serve --rerun F`) wins.
    pub fn from_settings(
        settings: &RerunSettings,
        data_dir: &std::path::Path,
        library: impl Into<scan2twin_library::LibraryLocation>,
        cli_file: Option<PathBuf>,
    ) -> VizOptions {
        let library = library.into();
        let recording_id = new_recording_id();
        let target = match (cli_file, settings.sink) {
            (Some(file), _) => Target::File(file),
            (None, RerunSink::Off) => Target::Off,
            (None, RerunSink::File) => Target::PerScan(
                settings
                    .path
                    .clone()
                    .unwrap_or_else(|| data_dir.join("rerun")),
            ),
            (None, RerunSink::Rolling) => {
                Target::File(settings.path.clone().unwrap_or_else(|| {
                    data_dir
                        .join("rerun")
                        .join(format!("twin-{recording_id}.rrd"))
                }))
            }
            (None, RerunSink::Grpc) => Target::Grpc(settings.url.clone()),
            (None, RerunSink::Serve) => Target::Serve {
                listen: settings.grpc_listen.clone(),
                memory_mb: settings.serve_memory_mb,
            },
        };
        VizOptions {
            target,
            max_points: settings.max_points,
            library,
            recording_id,
        }
    }

    /// One CLI run's options: `--rerun FILE.rrd` or nothing.
    pub fn for_file(
        file: Option<PathBuf>,
        max_points: usize,
        library: impl Into<scan2twin_library::LibraryLocation>,
    ) -> VizOptions {
        VizOptions {
            target: file.map_or(Target::Off, Target::File),
            max_points,
            library: library.into(),
            recording_id: new_recording_id(),
        }
    }
}

/// A recording id made of the start time, `20250101T120000Z-<pid>`: unique per
/// process and readable in the viewer's recording list.
fn new_recording_id() -> String {
    let t = time::OffsetDateTime::now_utc();
    format!(
        "{:04}{:02}{:02}T{:02}{:02}{:02}Z-{}",
        t.year(),
        u8::from(t.month()),
        t.day(),
        t.hour(),
        t.minute(),
        t.second(),
        std::process::id()
    )
}

/// One recording: scans in, entities out (module doc). Synchronous; see
/// [`VizWorker`] for the daemon's non-blocking front.
pub struct Viz {
    #[cfg(feature = "rerun")]
    inner: Option<recorder::Recorder>,
}

impl std::fmt::Debug for Viz {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Viz")
            .field("enabled", &self.is_enabled())
            .finish()
    }
}

impl Viz {
    /// A recording to `options.target`; `Target::Off` is always fine.
    pub fn open(options: &VizOptions) -> Result<Viz, Error> {
        if options.target == Target::Off {
            return Ok(Viz::off());
        }
        #[cfg(feature = "rerun")]
        {
            Ok(Viz {
                inner: Some(recorder::Recorder::open(options)?),
            })
        }
        #[cfg(not(feature = "rerun"))]
        {
            Err(Error::NotBuilt)
        }
    }

    /// [`Viz::open`] for a CLI run or a daemon: a sink that cannot be opened
    /// (unwritable folder, bad URL) is a WARN and logs nothing; only a build
    /// without Rerun support is an error, so a `--rerun` is never ignored silently.
    pub fn open_best_effort(options: &VizOptions) -> Result<Viz, Error> {
        match Viz::open(options) {
            Ok(viz) => Ok(viz),
            Err(Error::NotBuilt) => Err(Error::NotBuilt),
            Err(e) => {
                tracing::warn!(error = %e, "viz: nothing is logged to Rerun");
                Ok(Viz::off())
            }
        }
    }

    /// A recording that logs nothing.
    pub fn off() -> Viz {
        Viz {
            #[cfg(feature = "rerun")]
            inner: None,
        }
    }

    pub fn is_enabled(&self) -> bool {
        #[cfg(feature = "rerun")]
        {
            self.inner.is_some()
        }
        #[cfg(not(feature = "rerun"))]
        {
            false
        }
    }

    /// Logs one processed scan; `previous` is the layout it was tracked from.
    /// Never fails: problems are logged as WARN.
    pub fn log_scan(&mut self, report: &ScanReport, previous: Option<&Layout>) {
        #[cfg(feature = "rerun")]
        if let Some(r) = self.inner.as_mut() {
            r.log_scan(report, previous);
        }
        #[cfg(not(feature = "rerun"))]
        let _ = (report, previous);
    }

    /// Waits up to `timeout` for everything logged to reach its sink.
    pub fn flush(&self, timeout: std::time::Duration) {
        #[cfg(feature = "rerun")]
        if let Some(r) = self.inner.as_ref() {
            r.flush(timeout);
        }
        #[cfg(not(feature = "rerun"))]
        let _ = timeout;
    }
}
