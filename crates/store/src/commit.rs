//! Writing layout versions: a processed scan ([`Store::commit_scan`]) and a
//! person's edit ([`Store::commit_manual`]), each in one transaction with its
//! placements, changes, events and audit rows.
//!
//! Optimistic concurrency (issue 31): an edit names the version it was built
//! on and is refused ([`Error::Stale`]) when another version was committed
//! since; a scan names the version it started from and, when people edited the
//! layout while it was processed, their edits are carried onto its result
//! ([`super::rebase`]) inside the same transaction, so neither side's work is
//! lost and nothing can slip between the check and the write.

use rusqlite::{params, OptionalExtension, Transaction};
use serde::Serialize;

use super::audit::insert_audit;
use super::events::{insert_event, insert_event_with, StoredEvent};
use super::rebase::{rebase, Touched};
use super::{json_failed, now_rfc3339, Error, Result, Store};
use scan2twin_geom::layout::{Change, Layout};

/// Everything one new layout version writes.
#[derive(Debug, Clone, Copy)]
pub struct NewVersion<'a> {
    pub layout: &'a Layout,
    pub changes: &'a [Change],
    pub kind: &'a str,
    pub note: Option<&'a str>,
    /// The token's name behind a manual version (`None` for a scan).
    pub by: Option<&'a str>,
}

/// The webhooks (by URL) that want an event of a kind, with its change.
pub type WebhooksFor<'a> = &'a dyn Fn(&str, Option<&Change>) -> Vec<String>;

impl Store {
    /// One processed scan, all or nothing: the scan row `done` with its figures,
    /// the layout version, its placements and changes, and the events
    /// (`scan_done`, one `change` each, one `edit_dropped` per edit the scan
    /// could not keep) with their webhook deliveries. `base_version` is the
    /// version the scan was processed against: manual versions committed after
    /// it are rebased onto the scan's layout. Returns the new version and the
    /// events, for live subscribers.
    pub fn commit_scan(
        &mut self,
        scan_id: &str,
        timings: &serde_json::Value,
        base_version: Option<i64>,
        new: NewVersion<'_>,
        webhooks: WebhooksFor<'_>,
    ) -> Result<(i64, Vec<StoredEvent>)> {
        let path = self.path.clone();
        let e = |source| Self::err_at(&path, source);
        let tx = self.conn.transaction().map_err(e)?;
        let rebased = rebase_since(&tx, base_version, new.layout).map_err(e)?;
        let note = rebased
            .as_ref()
            .map(|(_, r)| r.note())
            .filter(|n| !n.is_empty());
        let written = NewVersion {
            layout: rebased.as_ref().map_or(new.layout, |(l, _)| l),
            note: note.as_deref().or(new.note),
            ..new
        };
        let version = write_version(&tx, Some(scan_id), written).map_err(e)?;
        tx.execute(
            "UPDATE scans SET status = 'done', error = NULL, points = ?2, sha256 = ?3, timings = ?4, version = ?5, finished_at = ?6 WHERE id = ?1",
            params![
                scan_id,
                new.layout.scan.points as i64,
                new.layout.scan.sha256,
                timings.to_string(),
                version,
                now_rfc3339()
            ],
        )
        .map_err(e)?;
        let mut events =
            write_events(&tx, "scan_done", Some(scan_id), new.changes, webhooks).map_err(e)?;
        if let Some((_, r)) = &rebased {
            events.extend(write_dropped(&tx, scan_id, version, &r.dropped, webhooks).map_err(e)?);
        }
        tx.commit().map_err(e)?;
        Ok((version, events))
    }

    /// A person's edit: a new version with `manual` changes, their events and
    /// one audit row each (`action`). With `expected_version`, refused with
    /// [`Error::Stale`] unless that is still the newest version.
    pub fn commit_manual(
        &mut self,
        new: NewVersion<'_>,
        expected_version: Option<i64>,
        action: &str,
        webhooks: WebhooksFor<'_>,
    ) -> Result<(i64, Vec<StoredEvent>)> {
        let path = self.path.clone();
        let e = |source| Self::err_at(&path, source);
        let tx = self.conn.transaction().map_err(e)?;
        if let Some(expected) = expected_version {
            let current = newest_version(&tx).map_err(e)?;
            if current != Some(expected) {
                return Err(Error::Stale { expected, current });
            }
        }
        let version = write_version(&tx, None, new).map_err(e)?;
        let mut events = Vec::new();
        for change in new.changes {
            let mut value = to_json_value(change).map_err(e)?;
            insert_audit(&tx, new.by, action, &change.facility, Some(version), &value)
                .map_err(e)?;
            if let Some(by) = new.by {
                value["by"] = by.into();
            }
            let by = new.by.map(serde_json::Value::from).unwrap_or_default();
            let fields = [
                ("change", &value),
                ("by", &by),
                ("version", &version.into()),
            ];
            let hooks = webhooks("change", Some(change));
            events.push(insert_event_with(&tx, "change", None, &fields, &hooks).map_err(e)?);
        }
        tx.commit().map_err(e)?;
        Ok((version, events))
    }
}

/// The newest version's number, if any.
fn newest_version(tx: &Transaction<'_>) -> rusqlite::Result<Option<i64>> {
    tx.query_row("SELECT MAX(version) FROM layout_versions", [], |r| r.get(0))
}

/// A stored layout version, read inside `tx`.
fn layout_in(tx: &Transaction<'_>, version: i64) -> rusqlite::Result<Option<Layout>> {
    let text: Option<String> = tx
        .query_row(
            "SELECT layout FROM layout_versions WHERE version = ?1",
            [version],
            |r| r.get(0),
        )
        .optional()?;
    text.map(|t| serde_json::from_str(&t).map_err(json_failed))
        .transpose()
}

/// When versions were committed after `base` (people's edits while the scan
/// ran), `scanned` with their edits carried over; `None` when nothing changed.
fn rebase_since(
    tx: &Transaction<'_>,
    base: Option<i64>,
    scanned: &Layout,
) -> rusqlite::Result<Option<(Layout, super::rebase::Rebased)>> {
    let newest = newest_version(tx)?;
    let Some(newest) = newest.filter(|n| Some(*n) != base) else {
        return Ok(None);
    };
    let base_layout = match base {
        Some(v) => layout_in(tx, v)?,
        None => None,
    };
    let Some(edited) = layout_in(tx, newest)? else {
        return Ok(None);
    };
    let mut stmt = tx.prepare(
        "SELECT facility, actor, version FROM changes WHERE version > ?1 AND scan_id IS NULL ORDER BY seq",
    )?;
    let touched = stmt
        .query_map([base.unwrap_or(0)], |r| {
            Ok(Touched {
                facility: r.get(0)?,
                by: r.get(1)?,
                version: r.get(2)?,
            })
        })?
        .collect::<rusqlite::Result<Vec<_>>>()?;
    let r = rebase(base_layout.as_ref(), &edited, &touched, scanned);
    Ok(Some((r.layout.clone(), r)))
}

/// One `edit_dropped` event (and audit row) per edit whose facility the scan removed.
fn write_dropped(
    tx: &Transaction<'_>,
    scan_id: &str,
    version: i64,
    dropped: &[Touched],
    webhooks: WebhooksFor<'_>,
) -> rusqlite::Result<Vec<StoredEvent>> {
    let mut events = Vec::new();
    for d in dropped {
        let reason = format!(
            "scan {scan_id} no longer holds {}: the edit of version {} could not be carried onto layout version {version}",
            d.facility, d.version
        );
        let detail = serde_json::json!({"facility": d.facility, "edit_version": d.version,
            "by": d.by, "reason": reason});
        insert_audit(
            tx,
            d.by.as_deref(),
            "edit_dropped",
            &d.facility,
            Some(version),
            &detail,
        )?;
        let fields = [("dropped", &detail), ("version", &version.into())];
        let hooks = webhooks("edit_dropped", None);
        events.push(insert_event_with(
            tx,
            "edit_dropped",
            Some(scan_id),
            &fields,
            &hooks,
        )?);
    }
    Ok(events)
}

/// The version row, its placements, the facilities' state and the changes.
fn write_version(
    tx: &Transaction<'_>,
    scan: Option<&str>,
    new: NewVersion<'_>,
) -> rusqlite::Result<i64> {
    let version = newest_version(tx)?.unwrap_or(0) + 1;
    let now = now_rfc3339();
    let layout_json = to_json(new.layout)?;
    tx.execute(
        "INSERT INTO layout_versions (version, scan_id, kind, created_at, note, layout, actor) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
        params![version, scan, new.kind, now, new.note, layout_json, new.by],
    )?;
    for p in &new.layout.placements {
        let status = name_of(&p.status)?;
        tx.execute(
            "INSERT INTO placements (version, facility, model, status, placement) VALUES (?1, ?2, ?3, ?4, ?5)",
            params![version, p.facility, p.model, status, to_json(p)?],
        )?;
        tx.execute(
            "INSERT INTO facilities (id, model, status, first_version, last_version) VALUES (?1, ?2, ?3, ?4, ?4)
             ON CONFLICT(id) DO UPDATE SET model = excluded.model, status = excluded.status, last_version = excluded.last_version, removed_version = NULL",
            params![p.facility, p.model, status, version],
        )?;
    }
    for c in new.changes {
        let kind = name_of(&c.kind)?;
        if kind == "removed" {
            tx.execute(
                "UPDATE facilities SET status = 'removed', removed_version = ?2 WHERE id = ?1",
                params![c.facility, version],
            )?;
        }
        tx.execute(
            "INSERT INTO changes (version, scan_id, time, kind, facility, change, actor) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
            params![version, scan, now, kind, c.facility, to_json(c)?, new.by],
        )?;
    }
    Ok(version)
}

/// `value` as JSON text for a row.
fn to_json<T: Serialize + ?Sized>(value: &T) -> rusqlite::Result<String> {
    serde_json::to_string(value).map_err(json_failed)
}

/// `value` as a JSON tree (an event's body).
pub(super) fn to_json_value<T: Serialize + ?Sized>(
    value: &T,
) -> rusqlite::Result<serde_json::Value> {
    serde_json::to_value(value).map_err(json_failed)
}

/// The name a unit enum (a status, a change kind) serialises to.
fn name_of<T: Serialize>(value: &T) -> rusqlite::Result<String> {
    match to_json_value(value)? {
        serde_json::Value::String(name) => Ok(name),
        other => Err(rusqlite::Error::ToSqlConversionFailure(
            format!("{other} is not a name").into(),
        )),
    }
}

/// The scan's summary event, then one `change` event per change.
fn write_events(
    tx: &Transaction<'_>,
    summary: &str,
    scan: Option<&str>,
    changes: &[Change],
    webhooks: WebhooksFor<'_>,
) -> rusqlite::Result<Vec<StoredEvent>> {
    let mut events = vec![insert_event(
        tx,
        summary,
        scan,
        None,
        &webhooks(summary, None),
    )?];
    for change in changes {
        let value = to_json_value(change)?;
        events.push(insert_event(
            tx,
            "change",
            scan,
            Some(&value),
            &webhooks("change", Some(change)),
        )?);
    }
    Ok(events)
}
