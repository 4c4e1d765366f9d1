//! Scan rows: what arrived, where its file is, and where it stands in the queue.

use rusqlite::{params, OptionalExtension, Row};
use serde::Serialize;

use super::{now_rfc3339, Result, Store};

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
    /// How far the daemon's read of the file has come (points read, points
    /// the header claims, voxels, fraction, done), while it is processed and
    /// after, for the daemon's life; absent when this daemon has not read it.
    /// Not stored: the API fills it in from the worker.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub progress: Option<scan2twin_geom::ingest::ReadProgress>,
}

const COLUMNS: &str = "seq, id, file_name, source, path, bytes, sha256, points, status, attempts, error, received_at, started_at, finished_at, timings, version";

/// A scan row whose stored text cannot be read back: the row and the value name it.
#[derive(Debug, thiserror::Error)]
#[error("scan {id}: {column} {value:?} {why}")]
struct BadScanRow {
    id: String,
    column: &'static str,
    value: String,
    why: String,
}

fn row_to_scan(row: &Row<'_>) -> rusqlite::Result<ScanRow> {
    let id: String = row.get(1)?;
    let status: String = row.get(8)?;
    let timings: Option<String> = row.get(14)?;
    let bad = |index: usize, column: &'static str, value: &str, why: String| {
        rusqlite::Error::FromSqlConversionFailure(
            index,
            rusqlite::types::Type::Text,
            Box::new(BadScanRow {
                id: id.clone(),
                column,
                value: value.to_string(),
                why,
            }),
        )
    };
    let Some(status_value) = ScanStatus::parse(&status) else {
        return Err(bad(8, "status", &status, "is not a known status".into()));
    };
    let timings = match timings {
        Some(text) => Some(
            serde_json::from_str(&text)
                .map_err(|e| bad(14, "timings", &text, format!("is not JSON: {e}")))?,
        ),
        None => None,
    };
    Ok(ScanRow {
        progress: None,
        seq: row.get(0)?,
        id: id.clone(),
        file_name: row.get(2)?,
        source: row.get(3)?,
        path: row.get(4)?,
        bytes: row.get(5)?,
        sha256: row.get(6)?,
        points: row.get(7)?,
        status: status_value,
        attempts: row.get(9)?,
        error: row.get(10)?,
        received_at: row.get(11)?,
        started_at: row.get(12)?,
        finished_at: row.get(13)?,
        timings,
        version: row.get(15)?,
    })
}

impl Store {
    /// A new scan row in `receiving`, its id `S-000001`, … in arrival order.
    /// The caller moves the file to `path` and then calls [`Store::mark_queued`].
    pub fn insert_scan(
        &mut self,
        file_name: &str,
        source: &str,
        bytes: u64,
        path_of: impl FnOnce(&str) -> String,
    ) -> Result<ScanRow> {
        let tx = self
            .conn
            .transaction()
            .map_err(|e| Self::err_at(&self.path, e))?;
        let next: i64 = tx
            .query_row("SELECT COALESCE(MAX(seq), 0) + 1 FROM scans", [], |r| {
                r.get(0)
            })
            .map_err(|e| Self::err_at(&self.path, e))?;
        let id = format!("S-{next:06}");
        let path = path_of(&id);
        tx.execute(
            "INSERT INTO scans (seq, id, file_name, source, path, bytes, status, received_at) VALUES (?1, ?2, ?3, ?4, ?5, ?6, 'receiving', ?7)",
            params![next, id, file_name, source, path, bytes as i64, now_rfc3339()],
        )
        .map_err(|e| Self::err_at(&self.path, e))?;
        tx.commit().map_err(|e| Self::err_at(&self.path, e))?;
        self.scan(&id)
    }

    pub(super) fn err_at(path: &std::path::Path, source: rusqlite::Error) -> super::Error {
        super::Error::Sqlite {
            path: path.to_path_buf(),
            source,
        }
    }

    /// The file is in place: the scan joins the queue.
    pub fn mark_queued(&self, id: &str) -> Result<()> {
        self.conn
            .execute(
                "UPDATE scans SET status = 'queued' WHERE id = ?1 AND status = 'receiving'",
                [id],
            )
            .map_err(|e| self.err(e))?;
        Ok(())
    }

    /// Forgets a row whose file never arrived (a crash before the move, file gone).
    pub fn delete_receiving(&self, id: &str) -> Result<()> {
        self.conn
            .execute(
                "DELETE FROM scans WHERE id = ?1 AND status = 'receiving'",
                [id],
            )
            .map_err(|e| self.err(e))?;
        Ok(())
    }

    /// Scans a crash left in `receiving`, for start-up to finish or forget.
    pub fn receiving(&self) -> Result<Vec<ScanRow>> {
        self.scans_where("status = 'receiving'")
    }

    /// Start-up after a crash: scans left `processing` go back to the queue
    /// (their result was never committed). Returns how many.
    pub fn requeue_interrupted(&self) -> Result<usize> {
        self.conn
            .execute(
                "UPDATE scans SET status = 'queued', started_at = NULL WHERE status = 'processing'",
                [],
            )
            .map_err(|e| self.err(e))
    }

    /// The oldest queued scan, now marked `processing`, or `None`.
    pub fn claim_next(&mut self) -> Result<Option<ScanRow>> {
        let tx = self
            .conn
            .transaction()
            .map_err(|e| Self::err_at(&self.path, e))?;
        let id: Option<String> = tx
            .query_row(
                "SELECT id FROM scans WHERE status = 'queued' ORDER BY seq LIMIT 1",
                [],
                |r| r.get(0),
            )
            .optional()
            .map_err(|e| Self::err_at(&self.path, e))?;
        let Some(id) = id else {
            return Ok(None);
        };
        tx.execute(
            "UPDATE scans SET status = 'processing', started_at = ?2, attempts = attempts + 1 WHERE id = ?1",
            params![id, now_rfc3339()],
        )
        .map_err(|e| Self::err_at(&self.path, e))?;
        tx.commit().map_err(|e| Self::err_at(&self.path, e))?;
        self.scan(&id).map(Some)
    }

    /// A scan that will not be processed: its error and where its file went.
    pub fn fail_scan(&self, id: &str, error: &str, path: &str) -> Result<()> {
        self.conn
            .execute(
                "UPDATE scans SET status = 'failed', error = ?2, path = ?3, finished_at = ?4 WHERE id = ?1",
                params![id, error, path, now_rfc3339()],
            )
            .map_err(|e| self.err(e))?;
        Ok(())
    }

    /// A scan whose processing hit a passing problem goes back to the queue.
    pub fn retry_scan(&self, id: &str, error: &str) -> Result<()> {
        self.conn
            .execute(
                "UPDATE scans SET status = 'queued', error = ?2 WHERE id = ?1",
                params![id, error],
            )
            .map_err(|e| self.err(e))?;
        Ok(())
    }

    pub fn scan(&self, id: &str) -> Result<ScanRow> {
        self.conn
            .query_row(
                &format!("SELECT {COLUMNS} FROM scans WHERE id = ?1"),
                [id],
                row_to_scan,
            )
            .optional()
            .map_err(|e| self.err(e))?
            .ok_or_else(|| super::Error::NotFound {
                what: "scan",
                id: id.to_string(),
            })
    }

    /// Every scan in arrival order.
    pub fn scans(&self) -> Result<Vec<ScanRow>> {
        self.scans_where("1")
    }

    /// How many scans are in each status (statuses with none are left out), for metrics.
    pub fn scan_counts(&self) -> Result<Vec<(String, i64)>> {
        self.rows(
            "SELECT status, COUNT(*) FROM scans GROUP BY status ORDER BY status",
            [],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
    }

    /// Scans waiting or being processed.
    pub fn queue_depth(&self) -> Result<i64> {
        self.conn
            .query_row(
                "SELECT COUNT(*) FROM scans WHERE status IN ('receiving', 'queued', 'processing')",
                [],
                |r| r.get(0),
            )
            .map_err(|e| self.err(e))
    }

    fn scans_where(&self, condition: &str) -> Result<Vec<ScanRow>> {
        let rows = self.rows(
            &format!("SELECT {COLUMNS} FROM scans WHERE {condition} ORDER BY seq"),
            [],
            row_to_scan,
        )?;
        Ok(rows)
    }
}
