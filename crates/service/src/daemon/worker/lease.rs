//! The worker's side of the store's leases: its name, renewing the lease
//! while a scan is processed, and taking back at start-up the scans a
//! previous run of this daemon held when it was killed.
//!
//! A worker is named `host:pid:index` (or `ID:index` with `[worker] id`),
//! in the scan's row and on its log lines. A daemon killed mid-scan leaves
//! its scan `processing` under a lease no one renews: another worker takes it
//! once the lease expires (`[worker] lease_secs`); a daemon started again on
//! the same host need not wait — a lease held by a process of this host that
//! no longer runs (or by this very pid, a restarted container's) is its own
//! previous run's, and it hands the scan back to the queue at once.

use std::sync::Arc;
use std::time::Duration;

use tokio::sync::watch;
use tokio::task::JoinHandle;

use crate::config::WorkerSettings;
use crate::state::Hub;

/// What names this daemon's workers: `[worker] id`, or `host:pid`.
pub(in crate::daemon) fn daemon_name(settings: &WorkerSettings) -> String {
    match &settings.id {
        Some(id) => id.clone(),
        None => format!("{}:{}", host_name(), std::process::id()),
    }
}

/// The machine's host name (`unknown-host` where it cannot be read).
fn host_name() -> String {
    let mut buf = [0u8; 256];
    // SAFETY: gethostname writes at most `buf.len()` bytes into `buf`.
    let done = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) };
    let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    match std::str::from_utf8(&buf[..end]) {
        Ok(name) if done == 0 && !name.is_empty() => name.to_string(),
        _ => "unknown-host".into(),
    }
}

/// Whether the lease holder `worker` is a previous run of the daemon named `name`.
pub(in crate::daemon) fn is_previous_run(worker: &str, name: &str, configured: bool) -> bool {
    let Some((holder, _index)) = worker.rsplit_once(':') else {
        return false;
    };
    if configured {
        return holder == name;
    }
    let (Some((host, pid)), Some((our_host, our_pid))) =
        (holder.rsplit_once(':'), name.rsplit_once(':'))
    else {
        return false;
    };
    host == our_host && (pid == our_pid || pid.parse::<u32>().is_ok_and(|p| !process_runs(p)))
}

/// Whether process `pid` runs on this machine (a zombie does not). Where
/// `/proc` cannot tell, it is taken to run: its lease is left to expire.
fn process_runs(pid: u32) -> bool {
    if !std::path::Path::new("/proc/self").exists() {
        return true;
    }
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => !stat
            .rsplit_once(')')
            .is_some_and(|(_, rest)| rest.trim_start().starts_with('Z')),
        Err(_) => false,
    }
}

/// Hands back to the queue the scans a previous run of this daemon held
/// (killed mid-scan): processed again at once, not after their lease.
pub(super) async fn take_back_leases(hub: &Arc<Hub>) {
    let settings = &hub.settings.worker;
    let name = daemon_name(settings);
    let leases = match hub.db(|s| s.leases()).await {
        Ok(leases) => leases,
        Err(e) => return tracing::error!(error = %e, "could not list the queue's leases"),
    };
    let configured = settings.id.is_some();
    for lease in leases
        .into_iter()
        .filter(|l| is_previous_run(&l.worker, &name, configured))
    {
        let (id, worker) = (lease.scan.clone(), lease.worker.clone());
        match hub.db(move |s| s.release_lease(&id, &worker, None)).await {
            Ok(true) => {
                tracing::warn!(scan = %lease.scan, site = %lease.site, worker = %lease.worker, "a scan this daemon's previous run held when it stopped is queued again")
            }
            Ok(false) => {}
            Err(e) => {
                tracing::error!(scan = %lease.scan, error = %e, "could not take back a lease")
            }
        }
    }
    hub.queued.notify_one();
}

/// Renews a scan's lease every `[worker] renew_every_secs` until stopped.
pub(super) struct Renewal {
    stop: watch::Sender<bool>,
    task: JoinHandle<bool>,
}

impl Renewal {
    pub(super) fn start(hub: &Arc<Hub>, scan: &str, worker: &str) -> Renewal {
        let (stop, mut stopped) = watch::channel(false);
        let (hub, scan, worker) = (hub.clone(), scan.to_string(), worker.to_string());
        let every = Duration::from_secs_f64(hub.settings.worker.renew_every_secs);
        let task = tokio::spawn(async move {
            loop {
                tokio::select! {
                    _ = tokio::time::sleep(every) => {}
                    _ = stopped.changed() => return true,
                }
                let lease_secs = hub.settings.worker.lease_secs;
                let (id, w) = (scan.clone(), worker.clone());
                match hub.db(move |s| s.renew_lease(&id, &w, lease_secs)).await {
                    Ok(true) => {}
                    Ok(false) => {
                        tracing::error!(scan = %scan, worker = %worker, "the scan's lease was lost (it expired and another worker took the scan): this worker's result will be dropped");
                        return false;
                    }
                    Err(e) => {
                        tracing::warn!(scan = %scan, worker = %worker, error = %e, "could not renew the lease; trying again")
                    }
                }
            }
        });
        Renewal { stop, task }
    }

    /// Stops renewing; false when the lease was found lost meanwhile.
    pub(super) async fn stop(self) -> bool {
        let _ = self.stop.send(true);
        self.task.await.unwrap_or(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_previous_run_is_this_host_with_a_gone_pid_or_our_own_or_our_configured_name() {
        let me = format!("box:{}", std::process::id());
        assert!(
            is_previous_run(&format!("{me}:0"), &me, false),
            "our own pid"
        );
        assert!(
            is_previous_run("box:4294967294:1", &me, false),
            "a pid that does not run"
        );
        let parent = format!("box:{}:0", std::os::unix::process::parent_id());
        assert!(!is_previous_run(&parent, &me, false), "a process that runs");
        assert!(
            !is_previous_run("other:4294967294:0", &me, false),
            "another host"
        );
        assert!(is_previous_run("pod-0:3", "pod-0", true));
        assert!(!is_previous_run("pod-1:3", "pod-0", true));
        assert!(!is_previous_run("garbage", &me, false));
        assert!(!host_name().is_empty());
    }
}
