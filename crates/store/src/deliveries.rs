//! Webhook deliveries taken as leases: several senders — one per daemon on a
//! shared PostgreSQL store — drain the one outbox, each delivery sent at least
//! once and never by two senders at the same time.
//!
//! The lease is on the **receiver** (a webhook URL, one row of
//! `receiver_leases`), not on each delivery: a sender that holds a receiver's
//! lease is the only one sending to it, so the receiver sees its events in
//! order (oldest due first) as it did with one daemon, and the pause after a
//! failed attempt holds for the whole fleet (the lease is kept until the retry
//! comes due, so no other daemon sends the later events meanwhile). A lease on
//! each delivery instead would let two daemons send one receiver's events in
//! parallel, out of order.
//!
//! [`Store::claim_deliveries`] is one writing transaction: unless another
//! sender holds the receiver under a live lease, it takes (or renews) the
//! receiver's lease for `lease_secs` and answers up to `limit` due deliveries,
//! oldest first, each stamped with the sender's name (`deliveries.worker`:
//! who holds it, then who last tried it). A receiver with nothing due is held
//! by no one: that claim drops the lease. The sender then marks each
//! delivery ([`Store::mark_delivered_leased`], [`Store::mark_failed_leased`]),
//! which extends its lease; both are refused, nothing written, once another
//! sender took the receiver over. A sender that died stops renewing: when its
//! lease has ended the next claim takes the receiver and sends what was still
//! pending again — at least once, as the contract says (receivers de-duplicate
//! on `X-Scan2twin-Event`).
//!
//! Writing transactions are serialised on both backends (SQLite's write lock,
//! taken at `BEGIN IMMEDIATE`; PostgreSQL's transaction-scoped advisory lock),
//! so reading a receiver's lease and taking it are one step. On PostgreSQL the
//! due rows are picked `FOR UPDATE SKIP LOCKED` as well, as the queue's are
//! (`lease.rs`): a row another transaction holds is stepped over, never waited
//! for. Lease times are the claiming process's clock (UTC), as for scans.

use super::events::{row_to_delivery, DUE};
use super::lease::expiry;
use super::sql::{args, Conn};
use super::{now_rfc3339, Delivery, Result, Store};

/// A webhook receiver held by a sender, as [`Store::receiver_leases`] lists it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReceiverLease {
    pub webhook: String,
    pub worker: String,
    /// When it ends unless renewed (RFC 3339, UTC).
    pub until: String,
}

/// The receiver's lease row, `(worker, lease_until)`, if any.
fn lease_of(c: &mut dyn Conn, webhook: &str) -> Result<Option<(String, String)>> {
    c.query_opt(
        "SELECT worker, lease_until FROM receiver_leases WHERE webhook = ?1",
        args![webhook],
    )?
    .map(|r| Ok((r.text(0)?, r.text(1)?)))
    .transpose()
}

/// Whether `worker` holds `webhook`'s lease (live or expired, as long as no
/// other sender took it since).
fn holds(c: &mut dyn Conn, webhook: &str, worker: &str) -> Result<bool> {
    Ok(lease_of(c, webhook)?.is_some_and(|(holder, _)| holder == worker))
}

/// Sets `webhook`'s lease to `worker` until `until`.
fn take(c: &mut dyn Conn, webhook: &str, worker: &str, until: &str) -> Result<u64> {
    Ok(c.execute(
        "INSERT INTO receiver_leases (webhook, worker, lease_until) VALUES (?1, ?2, ?3) \
         ON CONFLICT (webhook) DO UPDATE SET worker = excluded.worker, lease_until = excluded.lease_until",
        args![webhook, worker, until],
    )?)
}

impl Store {
    /// Up to `limit` due deliveries to `webhook`, oldest first, now held under
    /// `worker`'s lease on the receiver for `lease_secs`; `None` while another
    /// sender holds the receiver under a live lease. An empty list: nothing is
    /// due, and the receiver is held by no one (see the module's doc).
    pub fn claim_deliveries(
        &mut self,
        webhook: &str,
        worker: &str,
        lease_secs: f64,
        limit: usize,
    ) -> Result<Option<Vec<Delivery>>> {
        self.write(|c| {
            let now = now_rfc3339();
            let before = lease_of(c, webhook)?;
            if let Some((holder, until)) = &before {
                if holder != worker && until.as_str() > now.as_str() {
                    return Ok(None);
                }
            }
            let due: Vec<Delivery> = c
                .query(
                    &format!(
                        "{DUE} AND d.webhook = ?3 ORDER BY d.next_attempt_at, e.seq LIMIT ?2{}",
                        c.skip_locked()
                    ),
                    args![now.as_str(), limit as i64, webhook],
                )?
                .iter()
                .map(row_to_delivery)
                .collect::<Result<_>>()?;
            if due.is_empty() {
                c.execute(
                    "DELETE FROM receiver_leases WHERE webhook = ?1",
                    args![webhook],
                )?;
                return Ok(Some(due));
            }
            if let Some((holder, _)) = before.filter(|(holder, _)| holder != worker) {
                tracing::warn!(webhook, expired = %holder, worker, "a receiver's lease expired: its pending deliveries are taken over");
            }
            take(c, webhook, worker, &expiry(lease_secs))?;
            for d in &due {
                c.execute(
                    "UPDATE deliveries SET worker = ?3 WHERE event_seq = ?1 AND webhook = ?2",
                    args![d.event.seq, webhook, worker],
                )?;
            }
            Ok(Some(due))
        })
    }

    /// Extends `worker`'s lease on `webhook` to `lease_secs` from now; false
    /// when it no longer holds it.
    pub fn renew_receiver(&mut self, webhook: &str, worker: &str, lease_secs: f64) -> Result<bool> {
        let n = self.with_conn(|c| {
            Ok(c.execute(
                "UPDATE receiver_leases SET lease_until = ?3 WHERE webhook = ?1 AND worker = ?2",
                args![webhook, worker, expiry(lease_secs)],
            )?)
        })?;
        Ok(n == 1)
    }

    /// Ends `worker`'s lease on `webhook` (it stops, or a previous run of it
    /// died holding it); false when it did not hold it.
    pub fn release_receiver(&mut self, webhook: &str, worker: &str) -> Result<bool> {
        let n = self.with_conn(|c| {
            Ok(c.execute(
                "DELETE FROM receiver_leases WHERE webhook = ?1 AND worker = ?2",
                args![webhook, worker],
            )?)
        })?;
        Ok(n == 1)
    }

    /// A delivery `worker` took was accepted; its lease on the receiver is
    /// extended by `lease_secs`. False, nothing written, when another sender
    /// holds the receiver now (or the delivery was not `worker`'s to mark).
    pub fn mark_delivered_leased(
        &mut self,
        event_seq: i64,
        webhook: &str,
        worker: &str,
        lease_secs: f64,
    ) -> Result<bool> {
        self.write(|c| {
            if !holds(c, webhook, worker)? {
                return Ok(false);
            }
            let n = c.execute(
                "UPDATE deliveries SET state = 'delivered', delivered_at = ?4, attempts = attempts + 1 \
                 WHERE event_seq = ?1 AND webhook = ?2 AND worker = ?3 AND state = 'pending'",
                args![event_seq, webhook, worker, now_rfc3339()],
            )?;
            take(c, webhook, worker, &expiry(lease_secs))?;
            Ok(n == 1)
        })
    }

    /// A failed attempt of a delivery `worker` took: tried again at
    /// `next_attempt_at`, or given up (`dead`) without one. The receiver's
    /// lease is kept until the retry comes due (at least `lease_secs`), so the
    /// receiver's pause holds for every sender. False, nothing written, as
    /// for [`Store::mark_delivered_leased`].
    pub fn mark_failed_leased(
        &mut self,
        event_seq: i64,
        webhook: &str,
        worker: &str,
        error: &str,
        next_attempt_at: Option<&str>,
        lease_secs: f64,
    ) -> Result<bool> {
        let (state, next) = match next_attempt_at {
            Some(t) => ("pending", t.to_string()),
            None => ("dead", now_rfc3339()),
        };
        self.write(|c| {
            if !holds(c, webhook, worker)? {
                return Ok(false);
            }
            let n = c.execute(
                "UPDATE deliveries SET state = ?4, attempts = attempts + 1, last_error = ?5, next_attempt_at = ?6 \
                 WHERE event_seq = ?1 AND webhook = ?2 AND worker = ?3 AND state = 'pending'",
                args![event_seq, webhook, worker, state, error, next.as_str()],
            )?;
            let until = expiry(lease_secs).max(next);
            take(c, webhook, worker, &until)?;
            Ok(n == 1)
        })
    }

    /// Every receiver held by a sender (live or expired), by URL.
    pub fn receiver_leases(&mut self) -> Result<Vec<ReceiverLease>> {
        let rows = self.with_conn(|c| {
            Ok(c.query(
                "SELECT webhook, worker, lease_until FROM receiver_leases ORDER BY webhook",
                &[],
            )?)
        })?;
        rows.iter()
            .map(|r| {
                Ok(ReceiverLease {
                    webhook: r.text(0)?,
                    worker: r.text(1)?,
                    until: r.text(2)?,
                })
            })
            .collect()
    }
}
