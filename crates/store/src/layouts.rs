//! Layout versions, their placements, facilities and changes.
//!
//! Version 1 is the first processed scan's layout; every later scan and every
//! manual edit adds one. A version holds the whole layout.json, so any version
//! reads back exactly as it was written.

use rusqlite::{params, OptionalExtension, Transaction};
use serde::Serialize;

use super::events::{insert_event, StoredEvent};
use super::{now_rfc3339, Result, Store};
use scan2twin_geom::layout::{Change, Layout, Placement};

/// A layout version's header.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VersionInfo {
    pub version: i64,
    /// The scan it came from (`None` for a manual edit).
    pub scan: Option<String>,
    /// `scan` or `manual`.
    pub kind: String,
    pub created_at: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// A facility as the twin knows it now.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FacilityRow {
    pub id: String,
    pub model: String,
    pub status: String,
    pub first_version: i64,
    pub last_version: i64,
    /// The version in which it was found removed (then it is not in the current layout).
    pub removed_version: Option<i64>,
}

/// One facility in one layout version.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HistoryEntry {
    pub version: VersionInfo,
    pub placement: Placement,
}

/// A change as stored, with where it came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StoredChange {
    pub seq: i64,
    pub version: i64,
    pub scan: Option<String>,
    pub time: String,
    #[serde(flatten)]
    pub change: Change,
}

/// Everything one new layout version writes.
#[derive(Debug, Clone, Copy)]
pub struct NewVersion<'a> {
    pub layout: &'a Layout,
    pub changes: &'a [Change],
    pub kind: &'a str,
    pub note: Option<&'a str>,
}

impl Store {
    /// One processed scan, all or nothing: the scan row `done` with its figures,
    /// the layout version, its placements and changes, and the events
    /// (`scan_done`, one `change` each) with their webhook deliveries. Returns
    /// the new version and the events, for live subscribers.
    pub fn commit_scan(
        &mut self,
        scan_id: &str,
        timings: &serde_json::Value,
        new: NewVersion<'_>,
        webhooks: &dyn Fn(&str, Option<&Change>) -> Vec<String>,
    ) -> Result<(i64, Vec<StoredEvent>)> {
        let path = self.path.clone();
        let e = |source| Self::err_at(&path, source);
        let tx = self.conn.transaction().map_err(e)?;
        let version = write_version(&tx, Some(scan_id), new).map_err(e)?;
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
        let events =
            write_events(&tx, "scan_done", Some(scan_id), new.changes, webhooks).map_err(e)?;
        tx.commit().map_err(e)?;
        Ok((version, events))
    }

    /// A person's edit: a new version with `manual` changes and their events.
    pub fn commit_manual(
        &mut self,
        new: NewVersion<'_>,
        webhooks: &dyn Fn(&str, Option<&Change>) -> Vec<String>,
    ) -> Result<(i64, Vec<StoredEvent>)> {
        let path = self.path.clone();
        let e = |source| Self::err_at(&path, source);
        let tx = self.conn.transaction().map_err(e)?;
        let version = write_version(&tx, None, new).map_err(e)?;
        let mut events = Vec::new();
        for change in new.changes {
            let value = to_json_value(change).map_err(e)?;
            events.push(
                insert_event(
                    &tx,
                    "change",
                    None,
                    Some(&value),
                    &webhooks("change", Some(change)),
                )
                .map_err(e)?,
            );
        }
        tx.commit().map_err(e)?;
        Ok((version, events))
    }

    /// The newest layout version, if any.
    pub fn current_layout(&self) -> Result<Option<(VersionInfo, Layout)>> {
        self.layout_where("1 ORDER BY version DESC LIMIT 1", params![])
    }

    /// The version a scan produced.
    pub fn layout_of_scan(&self, scan_id: &str) -> Result<Option<(VersionInfo, Layout)>> {
        self.layout_where(
            "version = (SELECT MAX(version) FROM layout_versions WHERE scan_id = ?1)",
            params![scan_id],
        )
    }

    /// The version that was current at `time` (store form, see `normalise_time`).
    pub fn layout_at_time(&self, time: &str) -> Result<Option<(VersionInfo, Layout)>> {
        self.layout_where(
            "created_at <= ?1 ORDER BY version DESC LIMIT 1",
            params![time],
        )
    }

    pub fn layout_version(&self, version: i64) -> Result<Option<(VersionInfo, Layout)>> {
        self.layout_where("version = ?1", params![version])
    }

    /// Every version's header, oldest first.
    pub fn versions(&self) -> Result<Vec<VersionInfo>> {
        let rows = self.rows(
            "SELECT version, scan_id, kind, created_at, note FROM layout_versions ORDER BY version",
            [],
            row_to_version,
        )?;
        Ok(rows)
    }

    fn layout_where(
        &self,
        condition: &str,
        args: &[&dyn rusqlite::ToSql],
    ) -> Result<Option<(VersionInfo, Layout)>> {
        let row = self
            .conn
            .query_row(
                &format!("SELECT version, scan_id, kind, created_at, note, layout FROM layout_versions WHERE {condition}"),
                args,
                |r| Ok((row_to_version(r)?, r.get::<_, String>(5)?)),
            )
            .optional()
            .map_err(|e| self.err(e))?;
        match row {
            None => Ok(None),
            Some((info, text)) => {
                let layout = serde_json::from_str(&text)
                    .map_err(|e| self.damaged(format!("layout version {}: {e}", info.version)))?;
                Ok(Some((info, layout)))
            }
        }
    }

    /// Every facility ever seen, by id.
    pub fn facilities(&self) -> Result<Vec<FacilityRow>> {
        let rows = self.rows("SELECT id, model, status, first_version, last_version, removed_version FROM facilities ORDER BY id", [], |r| {
                Ok(FacilityRow {
                    id: r.get(0)?,
                    model: r.get(1)?,
                    status: r.get(2)?,
                    first_version: r.get(3)?,
                    last_version: r.get(4)?,
                    removed_version: r.get(5)?,
                })
            })?;
        Ok(rows)
    }

    /// A facility's placement in every version that holds it, oldest first;
    /// `None` when the id was never seen.
    pub fn facility_history(&self, id: &str) -> Result<Option<Vec<HistoryEntry>>> {
        let known: Option<String> = self
            .conn
            .query_row("SELECT id FROM facilities WHERE id = ?1", [id], |r| {
                r.get(0)
            })
            .optional()
            .map_err(|e| self.err(e))?;
        if known.is_none() {
            return Ok(None);
        }
        let rows = self.rows(
            "SELECT v.version, v.scan_id, v.kind, v.created_at, v.note, p.placement
                 FROM placements p JOIN layout_versions v ON v.version = p.version
                 WHERE p.facility = ?1 ORDER BY v.version",
            [id],
            |r| Ok((row_to_version(r)?, r.get::<_, String>(5)?)),
        )?;
        let mut out = Vec::with_capacity(rows.len());
        for (version, text) in rows {
            let placement = serde_json::from_str(&text)
                .map_err(|e| self.damaged(format!("placement of {id}: {e}")))?;
            out.push(HistoryEntry { version, placement });
        }
        Ok(Some(out))
    }

    /// Changes recorded at or after `since` (store time form), oldest first.
    pub fn changes_since(&self, since: &str) -> Result<Vec<StoredChange>> {
        let rows: Vec<(i64, i64, Option<String>, String, String)> = self.rows(
            "SELECT seq, version, scan_id, time, change FROM changes WHERE time >= ?1 ORDER BY seq",
            [since],
            |r| {
                Ok((
                    r.get(0)?,
                    r.get(1)?,
                    r.get(2)?,
                    r.get(3)?,
                    r.get::<_, String>(4)?,
                ))
            },
        )?;
        let mut out = Vec::with_capacity(rows.len());
        for (seq, version, scan, time, text) in rows {
            let change = serde_json::from_str(&text)
                .map_err(|e| self.damaged(format!("change {seq}: {e}")))?;
            out.push(StoredChange {
                seq,
                version,
                scan,
                time,
                change,
            });
        }
        Ok(out)
    }

    /// Counts of stored rows, for checks and metrics: (scans, versions, changes).
    pub fn counts(&self) -> Result<(i64, i64, i64)> {
        self.conn
            .query_row(
                "SELECT (SELECT COUNT(*) FROM scans), (SELECT COUNT(*) FROM layout_versions), (SELECT COUNT(*) FROM changes)",
                [],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
            )
            .map_err(|e| self.err(e))
    }
}

fn row_to_version(r: &rusqlite::Row<'_>) -> rusqlite::Result<VersionInfo> {
    Ok(VersionInfo {
        version: r.get(0)?,
        scan: r.get(1)?,
        kind: r.get(2)?,
        created_at: r.get(3)?,
        note: r.get(4)?,
    })
}

/// The version row, its placements, the facilities' state and the changes.
fn write_version(
    tx: &Transaction<'_>,
    scan: Option<&str>,
    new: NewVersion<'_>,
) -> rusqlite::Result<i64> {
    let version: i64 = tx.query_row(
        "SELECT COALESCE(MAX(version), 0) + 1 FROM layout_versions",
        [],
        |r| r.get(0),
    )?;
    let now = now_rfc3339();
    let layout_json = to_json(new.layout)?;
    tx.execute(
        "INSERT INTO layout_versions (version, scan_id, kind, created_at, note, layout) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
        params![version, scan, new.kind, now, new.note, layout_json],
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
            "INSERT INTO changes (version, scan_id, time, kind, facility, change) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
            params![version, scan, now, kind, c.facility, to_json(c)?],
        )?;
    }
    Ok(version)
}

/// Why a value could not be written as JSON: an error, never an empty row.
fn json_failed(e: serde_json::Error) -> rusqlite::Error {
    rusqlite::Error::ToSqlConversionFailure(Box::new(e))
}

/// `value` as JSON text for a row.
fn to_json<T: Serialize + ?Sized>(value: &T) -> rusqlite::Result<String> {
    serde_json::to_string(value).map_err(json_failed)
}

/// `value` as a JSON tree (an event's body).
fn to_json_value<T: Serialize + ?Sized>(value: &T) -> rusqlite::Result<serde_json::Value> {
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
    webhooks: &dyn Fn(&str, Option<&Change>) -> Vec<String>,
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
