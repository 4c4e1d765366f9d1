//! The open recording: the Rerun stream (or one per scan), and what was logged
//! into it already (meshes, the blueprint, the viewer frame's origin). A
//! `serve` recording is published in [`super::live`] while it is open.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rerun::{RecordingStream, RecordingStreamBuilder};

use super::live::{self, Served};
use super::log::{log_scan, Logged};
use super::meshes::MeshCache;
use super::scene::Frame;
use super::{Error, Target, VizOptions};
use scan2twin_geom::layout::Layout;
use scan2twin_twin::ScanReport;

/// The application id every scan2twin recording carries.
const APPLICATION_ID: &str = "scan2twin";

pub struct Recorder {
    target: Target,
    recording_id: String,
    max_points: usize,
    /// `None` for `Target::PerScan` between scans.
    stream: Option<RecordingStream>,
    logged: Logged,
    meshes: MeshCache,
    frame: Option<Frame>,
    /// The `scan` timeline's next value for scans without an `S-…` id.
    next_seq: i64,
}

impl Recorder {
    pub fn open(options: &VizOptions) -> Result<Recorder, Error> {
        let stream = match &options.target {
            Target::Off | Target::PerScan(_) => None,
            Target::File(path) => Some(open_file(path, &options.recording_id)?),
            Target::Grpc(url) => Some(open_grpc(url, &options.recording_id)?),
            Target::Serve { listen, memory_mb } => {
                Some(open_serve(listen, *memory_mb, &options.recording_id)?)
            }
        };
        if let Target::PerScan(dir) = &options.target {
            create_dir(dir)?;
        }
        Ok(Recorder {
            target: options.target.clone(),
            recording_id: options.recording_id.clone(),
            max_points: options.max_points,
            stream,
            logged: Logged::default(),
            meshes: MeshCache::new(options.library.clone()),
            frame: None,
            next_seq: 0,
        })
    }

    /// Logs one scan (module doc of `viz`); problems are WARNs.
    pub fn log_scan(&mut self, report: &ScanReport, previous: Option<&Layout>) {
        let started = Instant::now();
        let scan_id = report.layout.scan.id.clone();
        let seq = scan_id
            .as_deref()
            .and_then(|id| id.strip_prefix("S-"))
            .and_then(|n| n.parse::<i64>().ok())
            .unwrap_or(self.next_seq);
        self.next_seq = seq + 1;
        if let Target::PerScan(dir) = &self.target {
            let name = scan_id.clone().unwrap_or_else(|| format!("scan-{seq:06}"));
            let path = dir.join(format!("{name}.rrd"));
            match open_file(&path, &self.recording_id) {
                Ok(s) => {
                    self.stream = Some(s);
                    self.logged = Logged::default();
                }
                Err(e) => {
                    tracing::warn!(error = %e, "viz: scan not logged");
                    return;
                }
            }
        }
        let Some(stream) = self.stream.as_ref() else {
            return;
        };
        let frame = *self.frame.get_or_insert(Frame {
            viz_origin: report.points.cloud.origin,
        });
        let time_ns = scan_time_ns(report.layout.scan.time.as_deref());
        let ctx = super::log::Context {
            stream,
            frame: &frame,
            max_points: self.max_points,
            seq,
            time_ns,
        };
        if let Err(e) = log_scan(&ctx, report, previous, &mut self.meshes, &mut self.logged) {
            tracing::warn!(scan = scan_id.as_deref().unwrap_or("-"), error = %e, "viz: logging the scan failed; the scan itself is not affected");
        }
        if matches!(self.target, Target::Serve { .. }) {
            let ids = report.layout.placements.iter();
            live::set_facilities(ids.map(|p| p.facility.clone()).collect());
        }
        if matches!(self.target, Target::PerScan(_)) {
            // One file per scan: close it, so it is complete on disk.
            if let Some(s) = self.stream.take() {
                finish(&s, Duration::from_secs(10));
            }
        }
        tracing::info!(
            scan = scan_id.as_deref().unwrap_or("-"),
            seq,
            secs = started.elapsed().as_secs_f64(),
            "viz: scan logged"
        );
    }

    pub fn flush(&self, timeout: Duration) {
        if let Some(s) = &self.stream {
            finish(s, timeout);
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if matches!(self.target, Target::Serve { .. }) {
            live::withdraw();
        }
    }
}

fn finish(stream: &RecordingStream, timeout: Duration) {
    if let Err(e) = stream.flush_with_timeout(timeout) {
        tracing::warn!(error = %e, "viz: the Rerun sink did not take everything in time");
    }
}

fn create_dir(dir: &Path) -> Result<(), Error> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Folder {
        path: dir.to_path_buf(),
        source,
    })
}

fn builder(recording_id: &str) -> RecordingStreamBuilder {
    RecordingStreamBuilder::new(APPLICATION_ID)
        .recording_id(recording_id)
        .default_enabled(true)
}

fn open_file(path: &PathBuf, recording_id: &str) -> Result<RecordingStream, Error> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        create_dir(dir)?;
    }
    builder(recording_id).save(path).map_err(|e| Error::Open {
        path: path.clone(),
        detail: e.to_string(),
    })
}

fn open_grpc(url: &str, recording_id: &str) -> Result<RecordingStream, Error> {
    builder(recording_id)
        .connect_grpc_opts(url)
        .map_err(|e| Error::Connect {
            url: url.to_string(),
            detail: e.to_string(),
        })
}

/// A gRPC server of the recording's own at `listen` (port 0: a free one,
/// found by binding it here first; a port that is taken is refused here, since
/// Rerun's server thread would only log it). Published in [`live`].
fn open_serve(listen: &str, memory_mb: u64, recording_id: &str) -> Result<RecordingStream, Error> {
    let refuse = |detail: String| Error::Serve {
        listen: listen.to_string(),
        detail,
    };
    let wanted: std::net::SocketAddr = listen
        .parse()
        .map_err(|e| refuse(format!("not an IP:PORT ({e})")))?;
    let addr = std::net::TcpListener::bind(wanted)
        .and_then(|l| l.local_addr())
        .map_err(|e| refuse(e.to_string()))?;
    let options = rerun::ServerOptions {
        memory_limit: rerun::MemoryLimit::from_bytes(memory_mb.saturating_mul(1 << 20)),
        ..Default::default()
    };
    let stream = builder(recording_id)
        .serve_grpc_opts(addr.ip().to_string(), addr.port(), options)
        .map_err(|e| refuse(e.to_string()))?;
    wait_listening(addr);
    live::publish(Served {
        addr,
        recording_id: recording_id.to_string(),
    });
    tracing::info!(%addr, recording = recording_id, "viz: serving the live recording over gRPC (the web viewer is at /viewer)");
    Ok(stream)
}

/// Waits (at most 5 s) until the server thread accepts connections, so a
/// viewer opened right after the start finds it; a WARN when it never does.
fn wait_listening(addr: std::net::SocketAddr) {
    let to = if addr.ip().is_unspecified() {
        std::net::SocketAddr::from(([127, 0, 0, 1], addr.port()))
    } else {
        addr
    };
    for _ in 0..50 {
        if std::net::TcpStream::connect_timeout(&to, Duration::from_millis(100)).is_ok() {
            return;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    tracing::warn!(%addr, "viz: the recording's gRPC server does not answer yet");
}

/// The scan's time (RFC 3339) in ns since the epoch; now when it has none.
fn scan_time_ns(time: Option<&str>) -> i64 {
    let at = time
        .and_then(|t| {
            time::OffsetDateTime::parse(t, &time::format_description::well_known::Rfc3339).ok()
        })
        .unwrap_or_else(time::OffsetDateTime::now_utc);
    i64::try_from(at.unix_timestamp_nanos()).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scan_times_parse_and_a_missing_one_is_now() {
        assert_eq!(scan_time_ns(Some("1970-01-01T00:00:01Z")), 1_000_000_000);
        assert!(scan_time_ns(None) > 1_600_000_000_000_000_000);
        assert!(scan_time_ns(Some("not a time")) > 1_600_000_000_000_000_000);
    }
}
