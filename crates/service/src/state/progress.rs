//! The read progress of the scans this daemon has read: the worker records
//! it while a scan streams in, `GET /scans/{id}` shows it, and a watcher the
//! command line installs ([`watch_reads`]: a bar per scan on a terminal) hears it.

use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

use scan2twin_geom::ingest::{ProgressObserver, ReadProgress};

/// The read progress of the scans this daemon has read, by scan id (a few
/// dozen bytes per scan; [`read_progress`] serves `GET /scans/{id}`).
fn reads() -> &'static Mutex<HashMap<String, ReadProgress>> {
    static READS: OnceLock<Mutex<HashMap<String, ReadProgress>>> = OnceLock::new();
    READS.get_or_init(Default::default)
}

/// Told every scan's read progress with the scan's id, from the reading thread.
type ReadWatcher = Box<dyn Fn(&str, &ReadProgress) + Send + Sync>;

fn watcher() -> &'static OnceLock<ReadWatcher> {
    static WATCHER: OnceLock<ReadWatcher> = OnceLock::new();
    &WATCHER
}

/// Has `watch` told of every scan's read progress from now on (the command
/// line's progress bars). One watcher per process: false when one was already set.
pub fn watch_reads(watch: impl Fn(&str, &ReadProgress) + Send + Sync + 'static) -> bool {
    watcher().set(Box::new(watch)).is_ok()
}

/// How far the worker's read of scan `id` has come, if it has read it.
pub fn read_progress(id: &str) -> Option<ReadProgress> {
    reads().lock().ok()?.get(id).copied()
}

/// An observer that records a scan's read progress under its id.
pub fn progress_of(id: &str) -> ProgressObserver {
    let id = id.to_string();
    if let Ok(mut all) = reads().lock() {
        all.insert(id.clone(), ReadProgress::default());
    }
    ProgressObserver::new(move |p| {
        if let Ok(mut all) = reads().lock() {
            all.insert(id.clone(), *p);
        }
        if let Some(watch) = watcher().get() {
            watch(&id, p);
        }
    })
}
