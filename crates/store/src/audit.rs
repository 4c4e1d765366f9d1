//! The audit trail: who changed what (issue 31). One row per person's call
//! that changed the twin or the library — a facility edit, a scanned model, a
//! model upload, an attribute edit, a model removal, a scan upload — and per
//! edit a scan could not carry over. `actor` is the token's name (`None` when
//! the daemon has no tokens). `GET /api/v1/audit?since=` lists them.

use rusqlite::{params, Transaction};
use serde::Serialize;

use super::events::{insert_event_with, StoredEvent};
use super::{json_failed, now_rfc3339, Result, Store};

/// One audit row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AuditEntry {
    pub seq: i64,
    pub time: String,
    /// The token's name.
    pub by: Option<String>,
    /// `facility_edit`, `scanned_model`, `model_upload`, `model_attributes`,
    /// `model_delete`, `scan_upload`, `edit_dropped`.
    pub action: String,
    /// What it acted on: a facility, model or scan id.
    pub target: String,
    /// The layout version it made, if any.
    pub version: Option<i64>,
    /// The call's details (the change, the model, the scan).
    pub detail: serde_json::Value,
}

/// Writes one audit row inside `tx`; returns its seq.
pub(super) fn insert_audit(
    tx: &Transaction<'_>,
    by: Option<&str>,
    action: &str,
    target: &str,
    version: Option<i64>,
    detail: &serde_json::Value,
) -> rusqlite::Result<i64> {
    let text = serde_json::to_string(detail).map_err(json_failed)?;
    tx.execute(
        "INSERT INTO audit (time, actor, action, target, version, detail) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
        params![now_rfc3339(), by, action, target, version, text],
    )?;
    Ok(tx.last_insert_rowid())
}

impl Store {
    /// A call outside the layout (the library, a scan upload): its audit row and
    /// an `audit` event carrying it (SSE, and webhooks that ask for `audit`).
    pub fn record_audit(
        &mut self,
        by: Option<&str>,
        action: &str,
        target: &str,
        detail: &serde_json::Value,
        webhooks: &[String],
    ) -> Result<(AuditEntry, StoredEvent)> {
        let path = self.path.clone();
        let e = |source| Self::err_at(&path, source);
        let tx = self.conn.transaction().map_err(e)?;
        let seq = insert_audit(&tx, by, action, target, None, detail).map_err(e)?;
        let entry = AuditEntry {
            seq,
            time: now_rfc3339(),
            by: by.map(str::to_string),
            action: action.to_string(),
            target: target.to_string(),
            version: None,
            detail: detail.clone(),
        };
        let value = serde_json::to_value(&entry).map_err(|j| e(json_failed(j)))?;
        let event =
            insert_event_with(&tx, "audit", None, &[("audit", &value)], webhooks).map_err(e)?;
        tx.commit().map_err(e)?;
        Ok((entry, event))
    }

    /// Audit rows at or after `since` (store time form), oldest first.
    pub fn audit_since(&self, since: &str) -> Result<Vec<AuditEntry>> {
        let rows: Vec<(AuditEntry, String)> = self.rows(
            "SELECT seq, time, actor, action, target, version, detail FROM audit WHERE time >= ?1 ORDER BY seq",
            [since],
            |r| {
                let entry = AuditEntry {
                    seq: r.get(0)?,
                    time: r.get(1)?,
                    by: r.get(2)?,
                    action: r.get(3)?,
                    target: r.get(4)?,
                    version: r.get(5)?,
                    detail: serde_json::Value::Null,
                };
                Ok((entry, r.get(6)?))
            },
        )?;
        rows.into_iter()
            .map(|(mut entry, text)| {
                entry.detail = serde_json::from_str(&text)
                    .map_err(|e| self.damaged(format!("audit row {}: {e}", entry.seq)))?;
                Ok(entry)
            })
            .collect()
    }
}
