//! What one daemon of a fleet runs alone: a site's scheduled command and
//! retention pass are run under a job lease (the store's `jobs.rs`), so
//! several daemons on one PostgreSQL store run each once, not once each.
//!
//! [`run_alone`] claims the job (by name and site) for `[worker] lease_secs`,
//! renews it every `renew_every_secs` while the work runs, and renews it once
//! more when the work is done, leaving it to run out: a daemon whose timer
//! fires a moment later finds the job held and skips it. A daemon that dies
//! holding a job stops renewing, and another takes the job once the lease has
//! ended. With one daemon (SQLite) the claim always succeeds. Retention's job
//! also names the data folder it cleans (`retention /srv/…/var`): daemons
//! sharing a folder take turns, daemons with folders of their own each clean
//! their own. Senders of the
//! webhook outbox hold receivers the same way (`webhooks.rs`); the overdue
//! watch needs no lease (the store checks and records in one step).
//!
//! Names: `NAME:jobs` and `NAME:webhooks`, `NAME` being the workers' daemon
//! name (`[worker] id`, `--worker-id`, or `host:pid`). At start-up the job and
//! receiver leases a previous run of this daemon held (it was killed) are
//! ended at once ([`take_back`]), as the workers take back its scans.

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use crate::daemon::worker::lease::{daemon_name, is_previous_run};
use crate::state::Hub;

/// This daemon's name for one of its roles (`jobs`, `webhooks`) in a lease row.
pub(super) fn holder(hub: &Hub, role: &str) -> String {
    format!("{}:{role}", daemon_name(&hub.settings.worker))
}

/// Claims `job` of `site` (true: this daemon holds it now); a store that
/// cannot be reached counts as not held, so the job waits for its next turn.
async fn claim(hub: &Arc<Hub>, job: &str, site: &str) -> bool {
    let (me, job_name, site_id) = (holder(hub, "jobs"), job.to_string(), site.to_string());
    let lease_secs = hub.settings.worker.lease_secs;
    match hub
        .db(move |s| s.claim_job(&job_name, &site_id, &me, lease_secs))
        .await
    {
        Ok(held) => held,
        Err(e) => {
            tracing::warn!(job, site, error = %e, "could not claim the job; it waits for its next turn");
            false
        }
    }
}

/// Runs `work` if this daemon gets `job` of `site`, renewing the job's lease
/// while it runs; `None` when another daemon holds the job.
pub(super) async fn run_alone<T>(
    hub: &Arc<Hub>,
    job: &str,
    site: &str,
    work: impl Future<Output = T>,
) -> Option<T> {
    if !claim(hub, job, site).await {
        tracing::debug!(job, site, "another daemon holds the job: skipped here");
        return None;
    }
    let every = Duration::from_secs_f64(hub.settings.worker.renew_every_secs);
    let mut renew = tokio::time::interval_at(tokio::time::Instant::now() + every, every);
    tokio::pin!(work);
    let out = loop {
        tokio::select! {
            out = &mut work => break out,
            _ = renew.tick() => {
                if !claim(hub, job, site).await {
                    tracing::error!(job, site, "the job's lease was lost while it ran: another daemon may run it too");
                }
            }
        }
    };
    // Held for one more lease from now: a daemon firing a moment later skips it.
    claim(hub, job, site).await;
    Some(out)
}

/// Ends the job and receiver leases a previous run of this daemon held when
/// it stopped (killed), so this run need not wait for them to run out.
pub(super) async fn take_back(hub: &Arc<Hub>) {
    let name = daemon_name(&hub.settings.worker);
    let configured = hub.settings.worker.id.is_some();
    let mine = move |worker: &str| is_previous_run(worker, &name, configured);
    let listed = hub
        .db(|s| Ok((s.job_leases()?, s.receiver_leases()?)))
        .await;
    let (jobs, receivers) = match listed {
        Ok(found) => found,
        Err(e) => return tracing::error!(error = %e, "could not list the job and receiver leases"),
    };
    for lease in jobs.into_iter().filter(|l| mine(&l.worker)) {
        let (job, site, worker) = (lease.job.clone(), lease.site.clone(), lease.worker.clone());
        match hub.db(move |s| s.release_job(&job, &site, &worker)).await {
            Ok(true) => {
                tracing::info!(job = %lease.job, site = %lease.site, worker = %lease.worker, "a job this daemon's previous run held is free again")
            }
            Ok(false) => {}
            Err(e) => tracing::error!(job = %lease.job, error = %e, "could not end a job's lease"),
        }
    }
    for lease in receivers.into_iter().filter(|l| mine(&l.worker)) {
        let (url, worker) = (lease.webhook.clone(), lease.worker.clone());
        match hub.db(move |s| s.release_receiver(&url, &worker)).await {
            Ok(true) => {
                tracing::info!(webhook = %crate::alerts::redacted(&lease.webhook), worker = %lease.worker, "a receiver this daemon's previous run held is free again")
            }
            Ok(false) => {}
            Err(e) => tracing::error!(error = %e, "could not end a receiver's lease"),
        }
    }
}
