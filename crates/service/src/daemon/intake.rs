//! The inbox: a scan counts as arrived only when it is complete, then it gets a
//! scan row, moves to its own folder (`scans/S-…/`) and joins the queue. Each
//! site (`[[sites]]`) has its inbox and its own watcher; a scan from a site's
//! inbox is that site's scan.
//!
//! Complete means: renamed into the inbox (the `NAME.part` → `NAME` idiom) or
//! closed after writing, and then its size and modification time stayed the same
//! for `stable_ms`. A file seen only by the periodic sweep (files present at
//! start-up, or an event the watcher missed) must stay unchanged three times as
//! long, since no close was seen. `*.part` files and hidden files are ignored
//! until renamed. The move out of the inbox is what makes a restart never take
//! a scan twice; a crash between the row and the move is finished at start-up.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};

use notify::{EventKind, RecursiveMode, Watcher};
use tokio::sync::{mpsc, watch};

use crate::state::dirs::move_file;
use crate::state::queue::accept;
use crate::state::Hub;

/// How often the inbox is listed even without events, as a safety net.
const SWEEP_EVERY: Duration = Duration::from_secs(3);
/// How often pending files are looked at.
const TICK: Duration = Duration::from_millis(200);

/// A file waiting to become stable.
#[derive(Debug, Clone)]
pub(super) struct Pending {
    size: u64,
    modified: Option<SystemTime>,
    /// When size or time last changed (or the file was first seen).
    since: Instant,
    /// When the file was first seen.
    first_seen: Instant,
    /// A close-after-write or a rename into the inbox was seen.
    closed: bool,
    /// Order of first sight, so simultaneous arrivals keep their order.
    order: u64,
}

/// Whether a name in the inbox is a scan candidate.
pub(super) fn is_candidate(path: &Path) -> bool {
    let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
        return false;
    };
    !(name.starts_with('.') || name.ends_with(".part") || name.ends_with(".tmp"))
}

/// Finishes what a crash interrupted: rows left `receiving` are queued when
/// their file reached its folder, moved when it is still in the inbox, and
/// forgotten when the file is gone.
pub async fn recover(hub: &Arc<Hub>) -> anyhow::Result<()> {
    let receiving = hub.db(|s| s.receiving()).await?;
    for scan in receiving {
        let target = PathBuf::from(&scan.path);
        let inbox = hub.sites.get(&scan.site).map(|s| s.site.inbox.clone());
        let in_inbox = inbox.map(|dir| dir.join(&scan.file_name));
        if let Some(in_inbox) = in_inbox.filter(|f| !target.exists() && f.exists()) {
            move_file(&in_inbox, &target)?;
        }
        let id = scan.id.clone();
        if target.exists() {
            hub.db(move |s| s.mark_queued(&id)).await?;
            tracing::info!(scan = %scan.id, "recovered a scan received before the restart");
        } else {
            hub.db(move |s| s.delete_receiving(&id)).await?;
            tracing::warn!(scan = %scan.id, file = %scan.file_name, "a scan row whose file vanished before the restart was dropped");
        }
    }
    let requeued = hub.db(|s| s.requeue_interrupted()).await?;
    if requeued > 0 {
        tracing::warn!(requeued, "scans interrupted by a stop are queued again");
    }
    Ok(())
}

/// The inbox watch, registered before the daemon says it is ready, so a scan
/// dropped right after that is seen by its events (not only by a later sweep).
pub struct InboxWatch {
    pub(super) watcher: notify::RecommendedWatcher,
    pub(super) events: mpsc::Receiver<(PathBuf, bool)>,
}

impl InboxWatch {
    /// Watches one folder (not recursively) for created, closed and renamed files.
    pub fn watch(inbox: &Path) -> anyhow::Result<InboxWatch> {
        let inbox = inbox.to_path_buf();
        let (tx, events) = mpsc::channel::<(PathBuf, bool)>(1024);
        let mut watcher =
            notify::recommended_watcher(move |res: notify::Result<notify::Event>| {
                let Ok(event) = res else { return };
                let closed = matches!(
                    event.kind,
                    EventKind::Access(notify::event::AccessKind::Close(
                        notify::event::AccessMode::Write
                    )) | EventKind::Modify(notify::event::ModifyKind::Name(_))
                );
                for path in event.paths {
                    // A full channel only delays the file to the next sweep.
                    let _ = tx.try_send((path, closed));
                }
            })?;
        watcher.watch(&inbox, RecursiveMode::NonRecursive)?;
        tracing::info!(inbox = %inbox.display(), "watching the inbox");
        Ok(InboxWatch { watcher, events })
    }
}

/// Takes complete files from one site's inbox (`site`: its id and folder)
/// until `shutdown` turns true; each becomes a scan of that site.
pub async fn run(
    hub: Arc<Hub>,
    site: (String, PathBuf),
    watch: InboxWatch,
    shutdown: watch::Receiver<bool>,
) -> anyhow::Result<()> {
    let stable = Duration::from_millis(hub.settings.inbox.stable_ms);
    let (site, inbox) = site;
    drain(&inbox, watch, stable, is_candidate, shutdown, |path| {
        let hub = hub.clone();
        let site = site.clone();
        async move {
            // Below the disk guard the file stays; a later sweep offers it again.
            if !super::disk_guard::admits(&hub) {
                return;
            }
            if let Err(e) = accept(&hub, &site, &path, None, "inbox").await {
                tracing::error!(file = %path.display(), error = %e, "could not take a scan from the inbox; it stays there");
            }
        }
    })
    .await;
    Ok(())
}

/// The loop every watched folder runs until `shutdown` turns true: watcher
/// events and a periodic sweep note the files `is_candidate` accepts, and each
/// one that has stayed complete for `stable` is handed to `take`, oldest first.
pub(super) async fn drain<F, Fut>(
    inbox: &Path,
    watch: InboxWatch,
    stable: Duration,
    is_candidate: fn(&Path) -> bool,
    mut shutdown: watch::Receiver<bool>,
    mut take: F,
) where
    F: FnMut(PathBuf) -> Fut,
    Fut: std::future::Future<Output = ()>,
{
    let InboxWatch {
        watcher,
        events: mut rx,
    } = watch;
    let mut pending: BTreeMap<PathBuf, Pending> = BTreeMap::new();
    let mut order = 0u64;
    sweep(inbox, &mut pending, &mut order, is_candidate);
    let mut last_sweep = Instant::now();
    let mut tick = tokio::time::interval(TICK);
    loop {
        tokio::select! {
            _ = shutdown.changed() => break,
            Some((path, closed)) = rx.recv() => {
                if path.parent() == Some(inbox) && is_candidate(&path) {
                    note_event(&mut pending, &mut order, path, closed);
                }
            }
            _ = tick.tick() => {
                if last_sweep.elapsed() >= SWEEP_EVERY {
                    sweep(inbox, &mut pending, &mut order, is_candidate);
                    last_sweep = Instant::now();
                }
                for path in ready(&mut pending, stable) {
                    take(path).await;
                }
            }
        }
    }
    drop(watcher);
}

/// Records a watcher event for a candidate file.
pub(super) fn note_event(
    pending: &mut BTreeMap<PathBuf, Pending>,
    order: &mut u64,
    path: PathBuf,
    closed: bool,
) {
    let entry = pending.entry(path).or_insert_with(|| {
        *order += 1;
        Pending {
            size: u64::MAX,
            modified: None,
            since: Instant::now(),
            first_seen: Instant::now(),
            closed,
            order: *order,
        }
    });
    entry.closed |= closed;
}

/// Adds every candidate file in the inbox that is not pending yet, oldest first.
pub(super) fn sweep(
    inbox: &Path,
    pending: &mut BTreeMap<PathBuf, Pending>,
    order: &mut u64,
    is_candidate: fn(&Path) -> bool,
) {
    let Ok(entries) = std::fs::read_dir(inbox) else {
        return;
    };
    let mut found: Vec<(Option<SystemTime>, PathBuf)> = entries
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().map(|t| t.is_file()).unwrap_or(false))
        .map(|e| (e.metadata().ok().and_then(|m| m.modified().ok()), e.path()))
        .filter(|(_, p)| is_candidate(p) && !pending.contains_key(p))
        .collect();
    found.sort();
    for (_, path) in found {
        *order += 1;
        pending.insert(
            path,
            Pending {
                size: u64::MAX,
                modified: None,
                since: Instant::now(),
                first_seen: Instant::now(),
                closed: false,
                order: *order,
            },
        );
    }
}

/// How long a file still settling holds back complete files that arrived after
/// it, at most (besides four times `stable`): a scan copied in slowly must not
/// stop the queue, but one that needs the sweep's longer wait (no close seen)
/// must not be overtaken by a later arrival either.
const HOLD_FOR_EARLIER: Duration = Duration::from_secs(30);

/// The pending files that are complete, in arrival order; they leave `pending`.
/// A complete file waits while a file seen before it is still settling (for at
/// most [`HOLD_FOR_EARLIER`] or four times `stable` after that one was first
/// seen), so scans are taken in the order they arrived.
pub(super) fn ready(pending: &mut BTreeMap<PathBuf, Pending>, stable: Duration) -> Vec<PathBuf> {
    // Per pending file in arrival order: whether it is complete now, and
    // whether it may still hold later ones back.
    let mut looks: Vec<(u64, PathBuf, bool, bool)> = Vec::new();
    let hold = HOLD_FOR_EARLIER.max(stable * 4);
    pending.retain(|path, p| {
        let Ok(meta) = std::fs::metadata(path) else {
            return false; // gone (renamed away or deleted)
        };
        let modified = meta.modified().ok();
        let complete = if meta.len() != p.size || modified != p.modified {
            p.size = meta.len();
            p.modified = modified;
            p.since = Instant::now();
            false
        } else {
            let needed = if p.closed { stable } else { stable * 3 };
            p.since.elapsed() >= needed
        };
        looks.push((
            p.order,
            path.clone(),
            complete,
            p.first_seen.elapsed() < hold,
        ));
        true
    });
    looks.sort_by_key(|l| l.0);
    let mut done = Vec::new();
    for (_, path, complete, holds) in looks {
        if complete {
            pending.remove(&path);
            done.push(path);
        } else if holds {
            break;
        }
    }
    done
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn part_and_hidden_files_wait_for_their_rename() {
        assert!(is_candidate(Path::new("/in/hall.ply")));
        assert!(!is_candidate(Path::new("/in/hall.ply.part")));
        assert!(!is_candidate(Path::new("/in/.hall.ply")));
    }

    #[test]
    fn a_growing_file_is_not_ready_until_it_stays_the_same() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("a.ply");
        std::fs::write(&f, b"12").unwrap();
        let mut pending = BTreeMap::new();
        let mut order = 0;
        sweep(dir.path(), &mut pending, &mut order, is_candidate);
        pending.get_mut(&f).unwrap().closed = true;
        assert!(
            ready(&mut pending, Duration::ZERO).is_empty(),
            "first look records the size"
        );
        std::fs::write(&f, b"1234").unwrap();
        assert!(ready(&mut pending, Duration::from_secs(60)).is_empty());
        assert_eq!(ready(&mut pending, Duration::ZERO), vec![f]);
        assert!(pending.is_empty());
    }

    /// Files found by the sweep wait three times longer than renamed ones; a
    /// scan renamed in after them must still be taken after them.
    #[test]
    fn a_later_arrival_that_settles_first_waits_for_the_earlier_ones() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.ply"), dir.path().join("b.ply"));
        std::fs::write(&a, b"1").unwrap();
        let mut pending = BTreeMap::new();
        let mut order = 0;
        sweep(dir.path(), &mut pending, &mut order, is_candidate); // a: no close seen
        std::fs::write(&b, b"2").unwrap();
        note_event(&mut pending, &mut order, b.clone(), true); // b: renamed in
        let stable = Duration::from_millis(200);
        assert!(
            ready(&mut pending, stable).is_empty(),
            "first look records sizes"
        );
        std::thread::sleep(Duration::from_millis(300));
        assert!(
            ready(&mut pending, stable).is_empty(),
            "b is complete but a, seen first, is still settling"
        );
        std::thread::sleep(Duration::from_millis(400));
        assert_eq!(ready(&mut pending, stable), vec![a, b]);
        assert!(pending.is_empty());
    }
}
