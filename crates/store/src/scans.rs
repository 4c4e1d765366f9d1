//! Scan rows: what arrived, where its file is, and where it stands in the queue.

use serde::Serialize;

use super::sql::{args, Conn, Row};
use super::{now_rfc3339, Error, Result, SiteStore, Store};

/// Where a scan stands. Text in the database and in the API.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ScanStatus {
    /// A row exists; the file is being moved out of the inbox.
    Receiving,
    Queued,
    Processing,
    Done,
    Failed,
}

impl ScanStatus {
    pub fn as_str(self) -> &'static str {
        match self {
            ScanStatus::Receiving => "receiving",
            ScanStatus::Queued => "queued",
            ScanStatus::Processing => "processing",
            ScanStatus::Done => "done",
            ScanStatus::Failed => "failed",
        }
    }

    fn parse(text: &str) -> Option<ScanStatus> {
        Some(match text {
            "receiving" => ScanStatus::Receiving,
            "queued" => ScanStatus::Queued,
            "processing" => ScanStatus::Processing,
            "done" => ScanStatus::Done,
            "failed" => ScanStatus::Failed,
            _ => return None,
        })
    }
}

/// One scan as the store keeps it (`GET /api/v1/scans/{id}`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScanRow {
    pub id: String,
    /// The site it belongs to.
    pub site: String,
    /// Arrival order (1, 2, …).
    pub seq: i64,
    pub file_name: String,
    /// `inbox`, `upload`, …
    pub source: String,
    /// Where the file is now (the scan's own folder, or the quarantine).
    pub path: String,
    pub bytes: i64,
    pub sha256: Option<String>,
    pub points: Option<i64>,
    pub status: ScanStatus,
    pub attempts: i64,
    pub error: Option<String>,
    pub received_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    /// Seconds per stage (read, segment, register, diff, total).
    pub timings: Option<serde_json::Value>,
    /// The layout version it produced.
    pub version: Option<i64>,
    /// The worker that holds its lease, or last held it (`host:pid:index`,
    /// see `lease.rs`); absent for a scan no worker has taken.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub worker: Option<String>,
    /// How far the daemon's read of the file has come (points read, points
    /// the header claims, voxels, fraction, done), while it is processed and
    /// after, for the daemon's life; absent when this daemon has not read it.
    /// Not stored: the API fills it in from the worker.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub progress: Option<scan2twin_geom::ingest::ReadProgress>,
}

const COLUMNS: &str = "seq, id, file_name, source, path, bytes, sha256, points, status, attempts, error, received_at, started_at, finished_at, timings, version, site, worker";

/// A scan row whose stored text cannot be read back: the row and the value name it.
fn bad_row(id: &str, column: &str, value: &str, why: &str) -> Error {
    Error::damaged(
        String::new(),
        format!("scan {id}: {column} {value:?} {why}"),
    )
}

fn row_to_scan(row: &Row) -> Result<ScanRow> {
    let id = row.text(1)?;
    let status = row.text(8)?;
    let Some(status_value) = ScanStatus::parse(&status) else {
        return Err(bad_row(&id, "status", &status, "is not a known status"));
    };
    let timings = match row.opt_text(14)? {
        Some(text) => Some(
            serde_json::from_str(&text)
                .map_err(|e| bad_row(&id, "timings", &text, &format!("is not JSON: {e}")))?,
        ),
        None => None,
    };
    Ok(ScanRow {
        progress: None,
        seq: row.int(0)?,
        file_name: row.text(2)?,
        source: row.text(3)?,
        path: row.text(4)?,
        bytes: row.int(5)?,
        sha256: row.opt_text(6)?,
        points: row.opt_int(7)?,
        status: status_value,
        attempts: row.int(9)?,
        error: row.opt_text(10)?,
        received_at: row.text(11)?,
        started_at: row.opt_text(12)?,
        finished_at: row.opt_text(13)?,
        timings,
        version: row.opt_int(15)?,
        site: row.text(16)?,
        worker: row.opt_text(17)?,
        id,
    })
}

/// The scan `id`, read on `c`.
pub(crate) fn scan_in(c: &mut dyn Conn, id: &str) -> Result<ScanRow> {
    let row = c.query_opt(
        &format!("SELECT {COLUMNS} FROM scans WHERE id = ?1"),
        args![id],
    )?;
    match row {
        Some(row) => row_to_scan(&row),
        None => Err(Error::NotFound {
            what: "scan",
            id: id.to_string(),
        }),
    }
}

impl SiteStore<'_> {
    /// A new scan row of this site in `receiving`, its id `S-000001`, … in
    /// arrival order (ids are unique across sites). The caller moves the file
    /// to `path` and then calls [`Store::mark_queued`].
    pub fn insert_scan(
        &mut self,
        file_name: &str,
        source: &str,
        bytes: u64,
        path_of: impl FnOnce(&str) -> String,
    ) -> Result<ScanRow> {
        let site = self.site;
        self.store.write(|c| {
            let next = c
                .query_one("SELECT COALESCE(MAX(seq), 0) + 1 FROM scans", &[])?
                .int(0)?;
            let id = format!("S-{next:06}");
            let path = path_of(&id);
            c.execute(
                "INSERT INTO scans (seq, id, file_name, source, path, bytes, status, received_at, site) VALUES (?1, ?2, ?3, ?4, ?5, ?6, 'receiving', ?7, ?8)",
                args![next, id.as_str(), file_name, source, path, bytes as i64, now_rfc3339(), site],
            )?;
            scan_in(c, &id)
        })
    }

    /// This site's oldest queued scan, now marked `processing`, or `None`.
    pub fn claim_next(&mut self) -> Result<Option<ScanRow>> {
        let site = self.site;
        self.store
            .write(|c| claim_where(c, "site = ?1", args![site]))
    }

    /// This site's scan `id` (another site's is not found).
    pub fn scan(&mut self, id: &str) -> Result<ScanRow> {
        let site = self.site;
        let row = self.store.with_conn(|c| scan_in(c, id))?;
        if row.site == site {
            Ok(row)
        } else {
            Err(Error::NotFound {
                what: "scan",
                id: id.to_string(),
            })
        }
    }

    /// This site's scans in arrival order.
    pub fn scans(&mut self) -> Result<Vec<ScanRow>> {
        let site = self.site;
        self.store.scans_where("site = ?1", args![site])
    }

    /// This site's scans waiting or being processed.
    pub fn queue_depth(&mut self) -> Result<i64> {
        let site = self.site;
        self.store.with_conn(|c| {
            Ok(c.query_one(
                "SELECT COUNT(*) FROM scans WHERE site = ?1 AND status IN ('receiving', 'queued', 'processing')",
                args![site],
            )?
            .int(0)?)
        })
    }
}

/// The oldest queued scan among those `condition` admits, marked `processing`.
fn claim_where(
    c: &mut dyn Conn,
    condition: &str,
    args: &[super::sql::Value],
) -> Result<Option<ScanRow>> {
    let Some(row) = c.query_opt(
        &format!(
            "SELECT id FROM scans WHERE status = 'queued' AND {condition} ORDER BY seq LIMIT 1"
        ),
        args,
    )?
    else {
        return Ok(None);
    };
    let id = row.text(0)?;
    c.execute(
        "UPDATE scans SET status = 'processing', started_at = ?2, attempts = attempts + 1 WHERE id = ?1",
        args![id.as_str(), now_rfc3339()],
    )?;
    scan_in(c, &id).map(Some)
}

impl Store {
    /// The file is in place: the scan joins the queue.
    pub fn mark_queued(&mut self, id: &str) -> Result<()> {
        self.with_conn(|c| {
            Ok(c.execute(
                "UPDATE scans SET status = 'queued' WHERE id = ?1 AND status = 'receiving'",
                args![id],
            )?)
        })?;
        Ok(())
    }

    /// Forgets a row whose file never arrived (a crash before the move, file gone).
    pub fn delete_receiving(&mut self, id: &str) -> Result<()> {
        self.with_conn(|c| {
            Ok(c.execute(
                "DELETE FROM scans WHERE id = ?1 AND status = 'receiving'",
                args![id],
            )?)
        })?;
        Ok(())
    }

    /// Scans a crash left in `receiving`, for start-up to finish or forget.
    pub fn receiving(&mut self) -> Result<Vec<ScanRow>> {
        self.scans_where("status = 'receiving'", &[])
    }

    /// Start-up after a crash: scans left `processing` without a lease (taken
    /// by [`Store::claim_any`] or [`SiteStore::claim_next`], or by a scan2twin
    /// older than leases) go back to the queue (their result was never
    /// committed). Returns how many. A leased scan is left to its lease: it
    /// comes back when the lease expires, or when its worker's daemon releases
    /// it (`lease.rs`), never while another process may still be working on it.
    pub fn requeue_interrupted(&mut self) -> Result<usize> {
        let n = self.with_conn(|c| {
            Ok(c.execute(
                "UPDATE scans SET status = 'queued', started_at = NULL WHERE status = 'processing' AND lease_until IS NULL",
                &[],
            )?)
        })?;
        Ok(n as usize)
    }

    /// The oldest queued scan of any site, now marked `processing`, or `None`
    /// (one worker for every site, in arrival order; the row names its site).
    pub fn claim_any(&mut self) -> Result<Option<ScanRow>> {
        self.write(|c| claim_where(c, "TRUE", &[]))
    }

    /// A scan that will not be processed: its error and where its file went.
    pub fn fail_scan(&mut self, id: &str, error: &str, path: &str) -> Result<()> {
        self.with_conn(|c| {
            Ok(c.execute(
                "UPDATE scans SET status = 'failed', error = ?2, path = ?3, finished_at = ?4 WHERE id = ?1",
                args![id, error, path, now_rfc3339()],
            )?)
        })?;
        Ok(())
    }

    /// A scan whose processing hit a passing problem goes back to the queue.
    pub fn retry_scan(&mut self, id: &str, error: &str) -> Result<()> {
        self.with_conn(|c| {
            Ok(c.execute(
                "UPDATE scans SET status = 'queued', error = ?2 WHERE id = ?1",
                args![id, error],
            )?)
        })?;
        Ok(())
    }

    /// The scan `id`, whatever its site (ids are unique across sites).
    pub fn scan_by_id(&mut self, id: &str) -> Result<ScanRow> {
        self.with_conn(|c| scan_in(c, id))
    }

    /// Every site's scans in arrival order.
    pub fn all_scans(&mut self) -> Result<Vec<ScanRow>> {
        self.scans_where("TRUE", &[])
    }

    /// How many scans are in each status (statuses with none are left out), for metrics.
    pub fn scan_counts(&mut self) -> Result<Vec<(String, i64)>> {
        self.count_by("SELECT status, COUNT(*) FROM scans GROUP BY status ORDER BY status")
    }

    /// Scans of every site waiting or being processed.
    pub fn total_queue_depth(&mut self) -> Result<i64> {
        self.with_conn(|c| {
            Ok(c.query_one(
                "SELECT COUNT(*) FROM scans WHERE status IN ('receiving', 'queued', 'processing')",
                &[],
            )?
            .int(0)?)
        })
    }

    fn scans_where(&mut self, condition: &str, args: &[super::sql::Value]) -> Result<Vec<ScanRow>> {
        self.with_conn(|c| {
            c.query(
                &format!("SELECT {COLUMNS} FROM scans WHERE {condition} ORDER BY seq"),
                args,
            )?
            .iter()
            .map(row_to_scan)
            .collect()
        })
    }
}
