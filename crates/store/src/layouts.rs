//! Layout versions, their placements, facilities and changes.
//!
//! Version 1 is the first processed scan's layout; every later scan and every
//! manual edit adds one. A version holds the whole layout.json, so any version
//! reads back exactly as it was written.

use serde::Serialize;

use super::sql::{args, Conn, Row, Value};
use super::{Result, SiteStore, Store};
use scan2twin_geom::layout::{Change, Layout, Placement};

/// A layout version's header.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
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

/// The columns of a version's header, as [`row_to_version`] reads them.
const VERSION_COLUMNS: &str = "version, scan_id, kind, created_at, note, actor";

impl SiteStore<'_> {
    /// The site's newest layout version, if any.
    pub fn current_layout(&mut self) -> Result<Option<(VersionInfo, Layout)>> {
        let site = self.site;
        self.layout_where("site = ?1 ORDER BY version DESC LIMIT 1", args![site])
    }

    /// The version a scan produced.
    pub fn layout_of_scan(&mut self, scan_id: &str) -> Result<Option<(VersionInfo, Layout)>> {
        let site = self.site;
        self.layout_where(
            "version = (SELECT MAX(version) FROM layout_versions WHERE scan_id = ?1) AND site = ?2",
            args![scan_id, site],
        )
    }

    /// The version that was current at `time` (store form, see `normalise_time`).
    pub fn layout_at_time(&mut self, time: &str) -> Result<Option<(VersionInfo, Layout)>> {
        let site = self.site;
        self.layout_where(
            "created_at <= ?1 AND site = ?2 ORDER BY version DESC LIMIT 1",
            args![time, site],
        )
    }

    /// The site's version before `version` (the one a version's changes are against).
    pub fn layout_before(&mut self, version: i64) -> Result<Option<(VersionInfo, Layout)>> {
        let site = self.site;
        self.layout_where(
            "version < ?1 AND site = ?2 ORDER BY version DESC LIMIT 1",
            args![version, site],
        )
    }

    pub fn layout_version(&mut self, version: i64) -> Result<Option<(VersionInfo, Layout)>> {
        let site = self.site;
        self.layout_where("version = ?1 AND site = ?2", args![version, site])
    }

    /// Every version's header of the site, oldest first.
    pub fn versions(&mut self) -> Result<Vec<VersionInfo>> {
        let site = self.site;
        self.store.with_conn(|c| {
            c.query(
                &format!("SELECT {VERSION_COLUMNS} FROM layout_versions WHERE site = ?1 ORDER BY version"),
                args![site],
            )?
            .iter()
            .map(row_to_version)
            .collect()
        })
    }

    fn layout_where(
        &mut self,
        condition: &str,
        args: &[Value],
    ) -> Result<Option<(VersionInfo, Layout)>> {
        self.store.with_conn(|c| {
            let Some(row) = c.query_opt(
                &format!("SELECT {VERSION_COLUMNS}, layout FROM layout_versions WHERE {condition}"),
                args,
            )?
            else {
                return Ok(None);
            };
            let info = row_to_version(&row)?;
            let layout = serde_json::from_str(&row.text(6)?)
                .map_err(|e| c.damaged(format!("layout version {}: {e}", info.version)))?;
            Ok(Some((info, layout)))
        })
    }

    /// Every facility ever seen at the site, by id.
    pub fn facilities(&mut self) -> Result<Vec<FacilityRow>> {
        let site = self.site;
        let rows = self.store.with_conn(|c| {
            Ok(c.query("SELECT id, model, status, first_version, last_version, removed_version FROM facilities WHERE site = ?1 ORDER BY id", args![site])?)
        })?;
        rows.iter()
            .map(|r| {
                Ok(FacilityRow {
                    id: r.text(0)?,
                    model: r.text(1)?,
                    status: r.text(2)?,
                    first_version: r.int(3)?,
                    last_version: r.int(4)?,
                    removed_version: r.opt_int(5)?,
                })
            })
            .collect()
    }

    /// A facility's placement in every version that holds it, oldest first;
    /// `None` when the id was never seen.
    pub fn facility_history(&mut self, id: &str) -> Result<Option<Vec<HistoryEntry>>> {
        let site = self.site;
        self.store.with_conn(|c| {
            if c.query_opt(
                "SELECT id FROM facilities WHERE id = ?1 AND site = ?2",
                args![id, site],
            )?
            .is_none()
            {
                return Ok(None);
            }
            let rows = c.query(
                "SELECT v.version, v.scan_id, v.kind, v.created_at, v.note, v.actor, p.placement
                     FROM placements p JOIN layout_versions v ON v.version = p.version
                     WHERE p.facility = ?1 AND v.site = ?2 ORDER BY v.version",
                args![id, site],
            )?;
            let mut out = Vec::with_capacity(rows.len());
            for row in &rows {
                let placement = serde_json::from_str(&row.text(6)?)
                    .map_err(|e| c.damaged(format!("placement of {id}: {e}")))?;
                out.push(HistoryEntry {
                    version: row_to_version(row)?,
                    placement,
                });
            }
            Ok(Some(out))
        })
    }

    /// Changes recorded at or after `since` (store time form), oldest first.
    pub fn changes_since(&mut self, since: &str) -> Result<Vec<StoredChange>> {
        let site = self.site;
        self.store.with_conn(|c| {
            let rows = c.query(
                "SELECT seq, version, scan_id, time, actor, change FROM changes WHERE time >= ?1 AND site = ?2 ORDER BY seq",
                args![since, site],
            )?;
            let mut out = Vec::with_capacity(rows.len());
            for r in &rows {
                let seq = r.int(0)?;
                let change = serde_json::from_str(&r.text(5)?)
                    .map_err(|e| c.damaged(format!("change {seq}: {e}")))?;
                out.push(StoredChange {
                    seq,
                    version: r.int(1)?,
                    scan: r.opt_text(2)?,
                    time: r.text(3)?,
                    by: r.opt_text(4)?,
                    change,
                });
            }
            Ok(out)
        })
    }
}

impl Store {
    /// Counts of stored rows of every site, for checks and metrics: (scans, versions, changes).
    pub fn counts(&mut self) -> Result<(i64, i64, i64)> {
        self.with_conn(|c| {
            let r = c.query_one(
                "SELECT (SELECT COUNT(*) FROM scans), (SELECT COUNT(*) FROM layout_versions), (SELECT COUNT(*) FROM changes)",
                &[],
            )?;
            Ok((r.int(0)?, r.int(1)?, r.int(2)?))
        })
    }
}

fn row_to_version(r: &Row) -> Result<VersionInfo> {
    Ok(VersionInfo {
        version: r.int(0)?,
        scan: r.opt_text(1)?,
        kind: r.text(2)?,
        created_at: r.text(3)?,
        note: r.opt_text(4)?,
        by: r.opt_text(5)?,
    })
}

/// The stored layout text of `version`, read on `c` (a commit reads it inside
/// its own transaction).
pub(super) fn layout_text_in(c: &mut dyn Conn, version: i64) -> Result<Option<String>> {
    Ok(c.query_opt(
        "SELECT layout FROM layout_versions WHERE version = ?1",
        args![version],
    )?
    .map(|r| r.text(0))
    .transpose()?)
}
