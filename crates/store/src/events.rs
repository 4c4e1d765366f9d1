//! The outbox: every event the daemon emits is a row, written in the same
//! transaction as what it reports, with one delivery row per webhook that wants
//! it. Senders take due deliveries under a lease on their receiver and mark
//! them (`deliveries.rs`); SSE clients read events after the last id they saw.
//! So a crash loses no notification (at least once).

use serde::Serialize;

use super::sql::{args, Conn, Row};
use super::{now_rfc3339, Result, SiteStore, Store};

/// One event as stored and sent: `body` is the exact JSON of the contract.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StoredEvent {
    pub seq: i64,
    pub id: String,
    #[serde(rename = "type")]
    pub kind: String,
    pub time: String,
    pub scan: Option<String>,
    /// The site it belongs to (also `"site"` in the body).
    pub site: String,
    pub body: String,
}

/// A webhook delivery that is due.
#[derive(Debug, Clone, PartialEq)]
pub struct Delivery {
    pub event: StoredEvent,
    pub webhook: String,
    pub attempts: i64,
}

/// Writes one event inside the transaction, and a pending delivery for each of `webhooks`.
pub(super) fn insert_event(
    c: &mut dyn Conn,
    site: &str,
    kind: &str,
    scan: Option<&str>,
    change: Option<&serde_json::Value>,
    webhooks: &[String],
) -> Result<StoredEvent> {
    let fields: Vec<(&str, &serde_json::Value)> =
        change.map(|c| ("change", c)).into_iter().collect();
    insert_event_with(c, site, kind, scan, &fields, webhooks)
}

/// [`insert_event`] with any extra top-level fields (`change`, `model`).
pub(super) fn insert_event_with(
    c: &mut dyn Conn,
    site: &str,
    kind: &str,
    scan: Option<&str>,
    fields: &[(&str, &serde_json::Value)],
    webhooks: &[String],
) -> Result<StoredEvent> {
    let seq = c
        .query_one("SELECT COALESCE(MAX(seq), 0) + 1 FROM events", &[])?
        .int(0)?;
    let id = format!("E-{seq:08}");
    let time = now_rfc3339();
    let mut body = serde_json::json!({"event_id": id, "type": kind, "time": time, "site": site});
    if let Some(scan) = scan {
        body["scan"] = serde_json::Value::from(scan);
    }
    for (key, value) in fields {
        body[*key] = (*value).clone();
    }
    let body = body.to_string();
    c.execute(
        "INSERT INTO events (seq, id, type, time, scan_id, body, site) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
        args![seq, id.as_str(), kind, time.as_str(), scan, body.as_str(), site],
    )?;
    for webhook in webhooks {
        c.execute(
            "INSERT INTO deliveries (event_seq, webhook, state, next_attempt_at) VALUES (?1, ?2, 'pending', ?3)",
            args![seq, webhook, time.as_str()],
        )?;
    }
    Ok(StoredEvent {
        seq,
        id,
        kind: kind.to_string(),
        time,
        scan: scan.map(str::to_string),
        site: site.to_string(),
        body,
    })
}

fn row_to_event(row: &Row) -> Result<StoredEvent> {
    Ok(StoredEvent {
        seq: row.int(0)?,
        id: row.text(1)?,
        kind: row.text(2)?,
        time: row.text(3)?,
        scan: row.opt_text(4)?,
        body: row.text(5)?,
        site: row.text(6)?,
    })
}

pub(super) fn row_to_delivery(row: &Row) -> Result<Delivery> {
    Ok(Delivery {
        event: row_to_event(row)?,
        webhook: row.text(7)?,
        attempts: row.int(8)?,
    })
}

const EVENT_COLUMNS: &str = "seq, id, type, time, scan_id, body, site";

/// Due deliveries (pending, their time come), joined with their events.
pub(super) const DUE: &str =
    "SELECT e.seq, e.id, e.type, e.time, e.scan_id, e.body, e.site, d.webhook, d.attempts
     FROM deliveries d JOIN events e ON e.seq = d.event_seq
     WHERE d.state = 'pending' AND d.next_attempt_at <= ?1";

impl SiteStore<'_> {
    /// An event of the site on its own (scan queued, started, failed; overdue).
    pub fn record_event(
        &mut self,
        kind: &str,
        scan: Option<&str>,
        webhooks: &[String],
    ) -> Result<StoredEvent> {
        let site = self.site;
        self.store
            .write(|c| insert_event(c, site, kind, scan, None, webhooks))
    }

    /// A library event (`model_imported`, `model_failed`) carrying `"model": {…}`,
    /// recorded for the site whose request or inbox caused it.
    pub fn record_model_event(
        &mut self,
        kind: &str,
        model: &serde_json::Value,
        webhooks: &[String],
    ) -> Result<StoredEvent> {
        let site = self.site;
        let fields = [("model", model)];
        self.store
            .write(|c| insert_event_with(c, site, kind, None, &fields, webhooks))
    }

    /// The site's events after `seq`, oldest first, at most `limit`.
    pub fn events_after(&mut self, seq: i64, limit: usize) -> Result<Vec<StoredEvent>> {
        let site = self.site;
        self.store.events_where(
            "seq > ?1 AND site = ?3 ORDER BY seq LIMIT ?2",
            args![seq, limit as i64, site],
        )
    }

    /// The site's newest event of one type (the scheduler's last `overdue`).
    pub fn last_event_of(&mut self, kind: &str) -> Result<Option<StoredEvent>> {
        let site = self.site;
        let mut rows = self.store.events_where(
            "type = ?1 AND site = ?2 ORDER BY seq DESC LIMIT 1",
            args![kind, site],
        )?;
        Ok(rows.pop())
    }
}

impl Store {
    /// Every site's events after `seq`, oldest first, at most `limit`.
    pub fn all_events_after(&mut self, seq: i64, limit: usize) -> Result<Vec<StoredEvent>> {
        self.events_where("seq > ?1 ORDER BY seq LIMIT ?2", args![seq, limit as i64])
    }

    fn events_where(
        &mut self,
        condition: &str,
        args: &[super::sql::Value],
    ) -> Result<Vec<StoredEvent>> {
        self.with_conn(|c| {
            c.query(
                &format!("SELECT {EVENT_COLUMNS} FROM events WHERE {condition}"),
                args,
            )?
            .iter()
            .map(row_to_event)
            .collect()
        })
    }

    /// The sequence number of an event id (for SSE `Last-Event-ID`).
    pub fn event_seq(&mut self, id: &str) -> Result<Option<i64>> {
        self.with_conn(|c| {
            Ok(
                c.query_opt("SELECT seq FROM events WHERE id = ?1", args![id])?
                    .map(|r| r.int(0))
                    .transpose()?,
            )
        })
    }

    /// The highest event sequence number (0 when none).
    pub fn last_event_seq(&mut self) -> Result<i64> {
        self.with_conn(|c| {
            Ok(
                c.query_one("SELECT COALESCE(MAX(seq), 0) FROM events", &[])?
                    .int(0)?,
            )
        })
    }

    /// Deliveries due now, oldest first, at most `limit` (every receiver's;
    /// the sender takes them receiver by receiver, `deliveries.rs`).
    pub fn due_deliveries(&mut self, limit: usize) -> Result<Vec<Delivery>> {
        self.with_conn(|c| {
            c.query(
                &format!("{DUE} ORDER BY d.next_attempt_at, e.seq LIMIT ?2"),
                args![now_rfc3339(), limit as i64],
            )?
            .iter()
            .map(row_to_delivery)
            .collect()
        })
    }

    /// Delivery counts by state (`pending`, `delivered`, `dead`), for metrics.
    pub fn delivery_counts(&mut self) -> Result<Vec<(String, i64)>> {
        self.count_by("SELECT state, COUNT(*) FROM deliveries GROUP BY state ORDER BY state")
    }
}
