//! Layout versions, their placements, facilities and changes.
//!
//! Version 1 is the first processed scan's layout; every later scan and every
//! manual edit adds one. A version holds the whole layout.json, so any version
//! reads back exactly as it was written.

use rusqlite::{params, OptionalExtension};
use serde::Serialize;

use super::{Result, Store};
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
    /// The token's name that made a manual version (absent for a scan, or
    /// when the daemon has no tokens).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub by: Option<String>,
}

impl VersionInfo {
    /// The version's entity tag, `"v12"` (HTTP `ETag`, `If-Match`).
    pub fn etag(&self) -> String {
        format!("\"v{}\"", self.version)
    }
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
    /// The token's name behind a manual change.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub by: Option<String>,
    #[serde(flatten)]
    pub change: Change,
}

impl Store {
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
            "SELECT version, scan_id, kind, created_at, note, actor FROM layout_versions ORDER BY version",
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
                &format!("SELECT version, scan_id, kind, created_at, note, actor, layout FROM layout_versions WHERE {condition}"),
                args,
                |r| Ok((row_to_version(r)?, r.get::<_, String>(6)?)),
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
            "SELECT v.version, v.scan_id, v.kind, v.created_at, v.note, v.actor, p.placement
                 FROM placements p JOIN layout_versions v ON v.version = p.version
                 WHERE p.facility = ?1 ORDER BY v.version",
            [id],
            |r| Ok((row_to_version(r)?, r.get::<_, String>(6)?)),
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
        type Row = (i64, i64, Option<String>, String, Option<String>, String);
        let rows: Vec<Row> = self.rows(
            "SELECT seq, version, scan_id, time, actor, change FROM changes WHERE time >= ?1 ORDER BY seq",
            [since],
            |r| {
                Ok((
                    r.get(0)?,
                    r.get(1)?,
                    r.get(2)?,
                    r.get(3)?,
                    r.get(4)?,
                    r.get::<_, String>(5)?,
                ))
            },
        )?;
        let mut out = Vec::with_capacity(rows.len());
        for (seq, version, scan, time, by, text) in rows {
            let change = serde_json::from_str(&text)
                .map_err(|e| self.damaged(format!("change {seq}: {e}")))?;
            out.push(StoredChange {
                seq,
                version,
                scan,
                time,
                by,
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
        by: r.get(5)?,
    })
}
