//! The outbox: every event the daemon emits is a row, written in the same
//! transaction as what it reports, with one delivery row per webhook that wants
//! it. Senders read due deliveries and mark them; SSE clients read events after
//! the last id they saw. So a crash loses no notification (at least once).

use rusqlite::{params, OptionalExtension, Transaction};
use serde::Serialize;

use super::{now_rfc3339, Result, Store};

/// One event as stored and sent: `body` is the exact JSON of the contract.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StoredEvent {
    pub seq: i64,
    pub id: String,
    #[serde(rename = "type")]
    pub kind: String,
    pub time: String,
    pub scan: Option<String>,
    pub body: String,
}

/// A webhook delivery that is due.
#[derive(Debug, Clone, PartialEq)]
pub struct Delivery {
    pub event: StoredEvent,
    pub webhook: String,
    pub attempts: i64,
}

/// Writes one event inside `tx`, and a pending delivery for each of `webhooks`.
pub(super) fn insert_event(
    tx: &Transaction<'_>,
    kind: &str,
    scan: Option<&str>,
    change: Option<&serde_json::Value>,
    webhooks: &[String],
) -> rusqlite::Result<StoredEvent> {
    let fields: Vec<(&str, &serde_json::Value)> =
        change.map(|c| ("change", c)).into_iter().collect();
    insert_event_with(tx, kind, scan, &fields, webhooks)
}

/// [`insert_event`] with any extra top-level fields (`change`, `model`).
pub(super) fn insert_event_with(
    tx: &Transaction<'_>,
    kind: &str,
    scan: Option<&str>,
    fields: &[(&str, &serde_json::Value)],
    webhooks: &[String],
) -> rusqlite::Result<StoredEvent> {
    let seq: i64 = tx.query_row("SELECT COALESCE(MAX(seq), 0) + 1 FROM events", [], |r| {
        r.get(0)
    })?;
    let id = format!("E-{seq:08}");
    let time = now_rfc3339();
    let mut body = serde_json::json!({"event_id": id, "type": kind, "time": time});
    if let Some(scan) = scan {
        body["scan"] = serde_json::Value::from(scan);
    }
    for (key, value) in fields {
        body[*key] = (*value).clone();
    }
    let body = body.to_string();
    tx.execute(
        "INSERT INTO events (seq, id, type, time, scan_id, body) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
        params![seq, id, kind, time, scan, body],
    )?;
    for webhook in webhooks {
        tx.execute(
            "INSERT INTO deliveries (event_seq, webhook, state, next_attempt_at) VALUES (?1, ?2, 'pending', ?3)",
            params![seq, webhook, time],
        )?;
    }
    Ok(StoredEvent {
        seq,
        id,
        kind: kind.to_string(),
        time,
        scan: scan.map(str::to_string),
        body,
    })
}

fn row_to_event(row: &rusqlite::Row<'_>) -> rusqlite::Result<StoredEvent> {
    Ok(StoredEvent {
        seq: row.get(0)?,
        id: row.get(1)?,
        kind: row.get(2)?,
        time: row.get(3)?,
        scan: row.get(4)?,
        body: row.get(5)?,
    })
}

impl Store {
    /// An event on its own (scan queued, started, failed; overdue).
    pub fn record_event(
        &mut self,
        kind: &str,
        scan: Option<&str>,
        webhooks: &[String],
    ) -> Result<StoredEvent> {
        let tx = self
            .conn
            .transaction()
            .map_err(|e| Self::err_at(&self.path, e))?;
        let event = insert_event(&tx, kind, scan, None, webhooks)
            .map_err(|e| Self::err_at(&self.path, e))?;
        tx.commit().map_err(|e| Self::err_at(&self.path, e))?;
        Ok(event)
    }

    /// A library event (`model_imported`, `model_failed`) carrying `"model": {…}`.
    pub fn record_model_event(
        &mut self,
        kind: &str,
        model: &serde_json::Value,
        webhooks: &[String],
    ) -> Result<StoredEvent> {
        let tx = self
            .conn
            .transaction()
            .map_err(|e| Self::err_at(&self.path, e))?;
        let event = insert_event_with(&tx, kind, None, &[("model", model)], webhooks)
            .map_err(|e| Self::err_at(&self.path, e))?;
        tx.commit().map_err(|e| Self::err_at(&self.path, e))?;
        Ok(event)
    }

    /// Events after `seq`, oldest first, at most `limit`.
    pub fn events_after(&self, seq: i64, limit: usize) -> Result<Vec<StoredEvent>> {
        let rows = self.rows("SELECT seq, id, type, time, scan_id, body FROM events WHERE seq > ?1 ORDER BY seq LIMIT ?2", params![seq, limit as i64], row_to_event)?;
        Ok(rows)
    }

    /// The sequence number of an event id (for SSE `Last-Event-ID`).
    pub fn event_seq(&self, id: &str) -> Result<Option<i64>> {
        self.conn
            .query_row("SELECT seq FROM events WHERE id = ?1", [id], |r| r.get(0))
            .optional()
            .map_err(|e| self.err(e))
    }

    /// The highest event sequence number (0 when none).
    pub fn last_event_seq(&self) -> Result<i64> {
        self.conn
            .query_row("SELECT COALESCE(MAX(seq), 0) FROM events", [], |r| r.get(0))
            .map_err(|e| self.err(e))
    }

    /// Deliveries due now, oldest first, at most `limit`.
    pub fn due_deliveries(&self, limit: usize) -> Result<Vec<Delivery>> {
        let rows = self.rows(
            "SELECT e.seq, e.id, e.type, e.time, e.scan_id, e.body, d.webhook, d.attempts
                 FROM deliveries d JOIN events e ON e.seq = d.event_seq
                 WHERE d.state = 'pending' AND d.next_attempt_at <= ?1
                 ORDER BY d.next_attempt_at, e.seq LIMIT ?2",
            params![now_rfc3339(), limit as i64],
            |row| {
                Ok(Delivery {
                    event: row_to_event(row)?,
                    webhook: row.get(6)?,
                    attempts: row.get(7)?,
                })
            },
        )?;
        Ok(rows)
    }

    /// Deliveries to one webhook due now, oldest first, at most `limit` (the
    /// sender drains each receiver on its own, so a dead one starves no other).
    pub fn due_deliveries_for(&self, webhook: &str, limit: usize) -> Result<Vec<Delivery>> {
        let rows = self.rows(
            "SELECT e.seq, e.id, e.type, e.time, e.scan_id, e.body, d.webhook, d.attempts
                 FROM deliveries d JOIN events e ON e.seq = d.event_seq
                 WHERE d.webhook = ?3 AND d.state = 'pending' AND d.next_attempt_at <= ?1
                 ORDER BY d.next_attempt_at, e.seq LIMIT ?2",
            params![now_rfc3339(), limit as i64, webhook],
            |row| {
                Ok(Delivery {
                    event: row_to_event(row)?,
                    webhook: row.get(6)?,
                    attempts: row.get(7)?,
                })
            },
        )?;
        Ok(rows)
    }

    /// The newest event of one type (the scheduler's last `overdue`).
    pub fn last_event_of(&self, kind: &str) -> Result<Option<StoredEvent>> {
        self.conn
            .query_row(
                "SELECT seq, id, type, time, scan_id, body FROM events WHERE type = ?1 ORDER BY seq DESC LIMIT 1",
                [kind],
                row_to_event,
            )
            .optional()
            .map_err(|e| self.err(e))
    }

    pub fn mark_delivered(&self, event_seq: i64, webhook: &str) -> Result<()> {
        self.conn
            .execute(
                "UPDATE deliveries SET state = 'delivered', delivered_at = ?3, attempts = attempts + 1 WHERE event_seq = ?1 AND webhook = ?2",
                params![event_seq, webhook, now_rfc3339()],
            )
            .map_err(|e| self.err(e))?;
        Ok(())
    }

    /// A failed attempt: try again at `next_attempt_at`, or give up (`dead`).
    pub fn mark_failed_attempt(
        &self,
        event_seq: i64,
        webhook: &str,
        error: &str,
        next_attempt_at: Option<&str>,
    ) -> Result<()> {
        let (state, next) = match next_attempt_at {
            Some(t) => ("pending", t.to_string()),
            None => ("dead", now_rfc3339()),
        };
        self.conn
            .execute(
                "UPDATE deliveries SET state = ?3, attempts = attempts + 1, last_error = ?4, next_attempt_at = ?5 WHERE event_seq = ?1 AND webhook = ?2",
                params![event_seq, webhook, state, error, next],
            )
            .map_err(|e| self.err(e))?;
        Ok(())
    }

    /// Delivery counts by state (`pending`, `delivered`, `dead`), for metrics.
    pub fn delivery_counts(&self) -> Result<Vec<(String, i64)>> {
        let rows = self.rows(
            "SELECT state, COUNT(*) FROM deliveries GROUP BY state ORDER BY state",
            [],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )?;
        Ok(rows)
    }
}
