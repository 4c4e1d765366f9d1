//! The audit trail: who changed what (issue 31). One row per person's call
//! that changed the twin or the library — a facility edit, a scanned model, a
//! model upload, an attribute edit, a model removal, a scan upload — and per
//! edit a scan could not carry over. `actor` is the token's name (`None` when
//! the daemon has no tokens). `GET /api/v1/audit?since=` lists them.

use serde::Serialize;

use super::events::{insert_event_with, StoredEvent};
use super::sql::{args, Conn, Value};
use super::{now_rfc3339, to_json, to_json_value, Result, SiteStore};

/// One audit row.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AuditEntry {
    pub seq: i64,
    pub time: String,
    /// The token's name.
    pub by: Option<String>,
    /// `facility_edit`, `scanned_model`, `model_upload`, `model_attributes`,
    /// `model_delete`, `scan_upload`, `edit_dropped`, `plan_upload`, `plan_delete`.
    pub action: String,
    /// What it acted on: a facility, model or scan id.
    pub target: String,
    /// The layout version it made, if any.
    pub version: Option<i64>,
    /// The call's details (the change, the model, the scan).
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub detail: serde_json::Value,
}

/// Writes one audit row inside the transaction; returns its seq.
pub(super) fn insert_audit(
    c: &mut dyn Conn,
    site: &str,
    by: Option<&str>,
    action: &str,
    target: &str,
    version: Option<i64>,
    detail: &serde_json::Value,
) -> Result<i64> {
    Ok(c.query_one(
        "INSERT INTO audit (time, actor, action, target, version, detail, site) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7) RETURNING seq",
        args![now_rfc3339(), by, action, target, version, Value::Json(to_json(detail)?), site],
    )?
    .int(0)?)
}

impl SiteStore<'_> {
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
        let site = self.site;
        self.store.write(|c| {
            let seq = insert_audit(c, site, by, action, target, None, detail)?;
            let entry = AuditEntry {
                seq,
                time: now_rfc3339(),
                by: by.map(str::to_string),
                action: action.to_string(),
                target: target.to_string(),
                version: None,
                detail: detail.clone(),
            };
            let value = to_json_value(&entry)?;
            let fields = [("audit", &value)];
            let event = insert_event_with(c, site, "audit", None, &fields, webhooks)?;
            Ok((entry, event))
        })
    }

    /// The site's audit rows at or after `since` (store time form), oldest first.
    pub fn audit_since(&mut self, since: &str) -> Result<Vec<AuditEntry>> {
        let site = self.site;
        self.store.with_conn(|c| {
            let rows = c.query(
                "SELECT seq, time, actor, action, target, version, detail FROM audit WHERE time >= ?1 AND site = ?2 ORDER BY seq",
                args![since, site],
            )?;
            let mut out = Vec::with_capacity(rows.len());
            for r in &rows {
                let seq = r.int(0)?;
                let detail = serde_json::from_str(&r.text(6)?)
                    .map_err(|e| c.damaged(format!("audit row {seq}: {e}")))?;
                out.push(AuditEntry {
                    seq,
                    time: r.text(1)?,
                    by: r.opt_text(2)?,
                    action: r.text(3)?,
                    target: r.text(4)?,
                    version: r.opt_int(5)?,
                    detail,
                });
            }
            Ok(out)
        })
    }
}
