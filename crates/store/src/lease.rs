//! Leases on the queue: several workers — tasks of one daemon (`[worker]
//! count`), or daemons on one PostgreSQL store — share the scans table as one
//! queue, and each scan is processed once.
//!
//! A worker takes a scan with [`Store::claim_lease`]: in one writing
//! transaction the oldest claimable scan (in arrival order, across every
//! site) becomes `processing`, its row naming the worker (`worker`) and when
//! the lease ends unless renewed (`lease_until`). The worker renews it while it
//! works ([`Store::renew_lease`]) and ends it by committing
//! ([`SiteStore::commit_leased_scan`]), failing ([`Store::fail_leased`]) or
//! handing the scan back ([`Store::release_lease`]) — each only while it
//! still holds the lease, so a worker that lost it can never overwrite the
//! work of the one that took the scan over.
//!
//! A scan whose lease expired (its worker was killed, or hangs) counts as
//! queued again: the next claim takes it, counting one more attempt as every
//! claim does (the worker's retry limit applies to it as to any other).
//!
//! A site's scans are processed one at a time, in arrival order: a scan is
//! claimable only while no other scan of its site is held under a live lease
//! (or is `processing` without one, taken by [`Store::claim_any`]), so each
//! scan of a site builds on the layout the one before it left, while
//! different sites run in parallel.
//!
//! The claim is atomic on both backends: SQLite's writing transaction takes
//! the database's write lock at its start (`BEGIN IMMEDIATE`); PostgreSQL's
//! holds the store's write lock (a transaction-scoped advisory lock) and picks
//! the row `FOR UPDATE SKIP LOCKED`, so it steps over a row another
//! transaction holds rather than waiting for it. Lease times are the
//! claiming process's clock (UTC): the hosts of a fleet keep their clocks in
//! step (NTP), far closer than a lease's length.

use super::scans::scan_in;
use super::sql::{args, Conn};
use super::{
    format_time, now_rfc3339, Error, NewVersion, Result, ScanRow, SiteStore, Store, StoredEvent,
    WebhooksFor,
};

/// A scan held by a worker, as [`Store::leases`] lists it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Lease {
    pub scan: String,
    pub site: String,
    pub worker: String,
    /// When it expires unless renewed (RFC 3339, UTC).
    pub until: String,
}

/// Now plus `lease_secs`, as the store writes times.
pub(crate) fn expiry(lease_secs: f64) -> String {
    let secs = if lease_secs.is_finite() {
        lease_secs.max(0.0)
    } else {
        0.0
    };
    format_time(time::OffsetDateTime::now_utc() + time::Duration::seconds_f64(secs))
}

/// Scans a claim may take at time `?1`: queued, or held under an expired
/// lease; and no other scan of the same site held under a live lease.
const CLAIMABLE: &str = "(s.status = 'queued' OR (s.status = 'processing' AND s.lease_until IS NOT NULL AND s.lease_until <= ?1)) \
     AND NOT EXISTS (SELECT 1 FROM scans o WHERE o.site = s.site AND o.id <> s.id AND o.status = 'processing' \
     AND (o.lease_until IS NULL OR o.lease_until > ?1))";

impl Store {
    /// The oldest claimable scan of any site, now `processing` under
    /// `worker`'s lease for `lease_secs`, or `None` (see the module's doc).
    pub fn claim_lease(&mut self, worker: &str, lease_secs: f64) -> Result<Option<ScanRow>> {
        self.write(|c| {
            let now = now_rfc3339();
            let pick = format!(
                "SELECT s.id, s.status, s.worker FROM scans s WHERE {CLAIMABLE} ORDER BY s.seq LIMIT 1{}",
                c.skip_locked()
            );
            let Some(row) = c.query_opt(&pick, args![now.as_str()])? else {
                return Ok(None);
            };
            let id = row.text(0)?;
            if row.text(1)? == "processing" {
                let before = row.opt_text(2)?.unwrap_or_default();
                tracing::warn!(scan = %id, expired = %before, worker, "a lease expired: the scan is taken again");
            }
            c.execute(
                "UPDATE scans SET status = 'processing', worker = ?2, lease_until = ?3, started_at = ?4, attempts = attempts + 1 WHERE id = ?1",
                args![id.as_str(), worker, expiry(lease_secs), now],
            )?;
            scan_in(c, &id).map(Some)
        })
    }

    /// Extends `worker`'s lease on scan `id` to `lease_secs` from now; false
    /// when it no longer holds it (another worker took it, or it was released).
    pub fn renew_lease(&mut self, id: &str, worker: &str, lease_secs: f64) -> Result<bool> {
        let n = self.with_conn(|c| {
            Ok(c.execute(
                "UPDATE scans SET lease_until = ?3 WHERE id = ?1 AND worker = ?2 AND status = 'processing'",
                args![id, worker, expiry(lease_secs)],
            )?)
        })?;
        Ok(n == 1)
    }

    /// Hands scan `id` back to the queue (a passing problem, with its `error`;
    /// or a dead worker's scan, without); false when `worker` does not hold it.
    pub fn release_lease(&mut self, id: &str, worker: &str, error: Option<&str>) -> Result<bool> {
        let n = self.with_conn(|c| {
            Ok(c.execute(
                "UPDATE scans SET status = 'queued', lease_until = NULL, error = COALESCE(?3, error) WHERE id = ?1 AND worker = ?2 AND status = 'processing'",
                args![id, worker, error],
            )?)
        })?;
        Ok(n == 1)
    }

    /// A scan `worker` holds that will not be processed: its error and where
    /// its file went; false when `worker` does not hold it.
    pub fn fail_leased(&mut self, id: &str, worker: &str, error: &str, path: &str) -> Result<bool> {
        let n = self.with_conn(|c| {
            Ok(c.execute(
                "UPDATE scans SET status = 'failed', lease_until = NULL, error = ?3, path = ?4, finished_at = ?5 WHERE id = ?1 AND worker = ?2 AND status = 'processing'",
                args![id, worker, error, path, now_rfc3339()],
            )?)
        })?;
        Ok(n == 1)
    }

    /// Every scan held under a lease (live or expired), in arrival order.
    pub fn leases(&mut self) -> Result<Vec<Lease>> {
        let rows = self.with_conn(|c| {
            Ok(c.query(
                "SELECT id, site, worker, lease_until FROM scans WHERE status = 'processing' AND lease_until IS NOT NULL AND worker IS NOT NULL ORDER BY seq",
                &[],
            )?)
        })?;
        rows.iter()
            .map(|r| {
                Ok(Lease {
                    scan: r.text(0)?,
                    site: r.text(1)?,
                    worker: r.text(2)?,
                    until: r.text(3)?,
                })
            })
            .collect()
    }
}

impl SiteStore<'_> {
    /// [`SiteStore::commit_scan`] by the worker holding the scan's lease:
    /// refused with [`Error::LeaseLost`], nothing written, unless `worker`
    /// still holds it when the transaction runs.
    pub fn commit_leased_scan(
        &mut self,
        worker: &str,
        scan_id: &str,
        timings: &serde_json::Value,
        base_version: Option<i64>,
        new: NewVersion<'_>,
        webhooks: WebhooksFor<'_>,
    ) -> Result<(i64, Vec<StoredEvent>)> {
        self.commit_scan_held(Some(worker), scan_id, timings, base_version, new, webhooks)
    }
}

/// [`Error::LeaseLost`] unless `worker` holds scan `id` (read on `c`, inside
/// the committing transaction).
pub(crate) fn check_held(c: &mut dyn Conn, id: &str, worker: &str) -> Result<()> {
    let scan = scan_in(c, id)?;
    let holder = scan.worker.as_deref();
    if scan.status == super::ScanStatus::Processing && holder == Some(worker) {
        return Ok(());
    }
    let now = match (scan.status, holder) {
        (super::ScanStatus::Processing, Some(h)) => format!("processing by {h}"),
        (status, _) => status.as_str().to_string(),
    };
    Err(Error::LeaseLost {
        scan: id.to_string(),
        worker: worker.to_string(),
        now,
    })
}
