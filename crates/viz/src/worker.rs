//! The daemon's front of [`Viz`]: a thread of its own behind a queue of one.
//!
//! [`VizWorker::submit`] never waits: when the thread is still busy with the
//! last scan (a slow disk, a gRPC sink whose viewer is not running and whose
//! buffer is full) the new scan is not logged, with a WARN, and the twin goes
//! on at full speed.

use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::Mutex;
use std::thread::JoinHandle;
use std::time::Duration;

use super::Viz;
use scan2twin_geom::layout::Layout;
use scan2twin_twin::ScanReport;

/// How long [`VizWorker::stop`] waits for the sink to take what was logged
/// (a gRPC sink with no viewer then spends a few more seconds giving up).
const FLUSH_SECS: u64 = 5;

struct Job {
    report: ScanReport,
    previous: Option<Layout>,
}

/// A [`Viz`] running on its own thread (module doc).
pub struct VizWorker {
    tx: Option<SyncSender<Job>>,
    /// Told when the thread has flushed (in a mutex only to make the worker `Sync`).
    stopped: Option<Mutex<Receiver<()>>>,
    thread: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for VizWorker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VizWorker")
            .field("running", &self.tx.is_some())
            .finish()
    }
}

impl VizWorker {
    /// Starts the thread; a disabled `viz` starts none and takes nothing.
    pub fn start(mut viz: Viz) -> VizWorker {
        if !viz.is_enabled() {
            return VizWorker::off();
        }
        let (tx, rx) = mpsc::sync_channel::<Job>(1);
        let (done_tx, done_rx) = mpsc::sync_channel::<()>(1);
        let spawned = std::thread::Builder::new()
            .name("viz".into())
            .spawn(move || {
                while let Ok(job) = rx.recv() {
                    viz.log_scan(&job.report, job.previous.as_ref());
                }
                viz.flush(Duration::from_secs(FLUSH_SECS));
                // With the rerun feature this closes the recording before the
                // worker says it stopped; without it `Viz` holds nothing to drop.
                #[allow(clippy::drop_non_drop)]
                drop(viz);
                let _ = done_tx.send(());
            });
        match spawned {
            Ok(thread) => VizWorker {
                tx: Some(tx),
                stopped: Some(Mutex::new(done_rx)),
                thread: Some(thread),
            },
            Err(e) => {
                tracing::warn!(error = %e, "viz: cannot start the logging thread; nothing is logged");
                VizWorker::off()
            }
        }
    }

    /// A worker that logs nothing.
    pub fn off() -> VizWorker {
        VizWorker {
            tx: None,
            stopped: None,
            thread: None,
        }
    }

    pub fn is_enabled(&self) -> bool {
        self.tx.is_some()
    }

    /// Hands a processed scan to the thread without waiting (module doc).
    pub fn submit(&self, report: ScanReport, previous: Option<Layout>) {
        let Some(tx) = &self.tx else { return };
        let scan = report.layout.scan.id.clone().unwrap_or_default();
        match tx.try_send(Job { report, previous }) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => {
                tracing::warn!(scan, "viz: still logging the last scan (slow sink or no viewer); this scan is not logged")
            }
            Err(TrySendError::Disconnected(_)) => {
                tracing::warn!(
                    scan,
                    "viz: the logging thread stopped; this scan is not logged"
                )
            }
        }
    }

    /// Lets the thread log what it holds and flush, waiting at most a little
    /// longer than the flush timeout; a sink that hangs is left behind.
    pub fn stop(mut self) {
        self.tx = None;
        let Some(stopped) = self.stopped.take() else {
            return;
        };
        let Ok(stopped) = stopped.into_inner() else {
            return;
        };
        match stopped.recv_timeout(Duration::from_secs(FLUSH_SECS + 3)) {
            Ok(()) | Err(RecvTimeoutError::Disconnected) => {
                if let Some(t) = self.thread.take() {
                    let _ = t.join();
                }
            }
            Err(RecvTimeoutError::Timeout) => {
                tracing::warn!(
                    "viz: the Rerun sink did not finish in time; what it still held is lost"
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_disabled_worker_takes_scans_and_stops_at_once() {
        let w = VizWorker::start(Viz::off());
        assert!(!w.is_enabled());
        w.stop();
    }
}
