//! The twin's store: scans and their queue, layout versions, facilities, changes
//! and the notification outbox, in one SQLite database (`var/twin.sqlite`).
//!
//! All SQL lives in this module, behind [`Store`]'s methods, so another database
//! could stand behind the same interface. The database runs in WAL mode, so the
//! API reads while the worker writes; every processed scan is written in one
//! transaction ([`Store::commit_scan`]): the scan row, the new layout version, its
//! placements, its changes and its outgoing events — all or nothing, so a crash
//! at any point leaves either the whole result or none of it.
//!
//! Who changed what: manual versions and changes carry the token's name
//! (`actor`), and every person's call is an [`AuditEntry`]. A person's edit
//! names the version it was built on and is refused when stale; a scan that
//! finishes after edits carries them onto its result ([`rebase`]).
//!
//! The scans table doubles as the job queue: a scan row moves
//! `receiving → queued → processing → done | failed`; a row left `processing`
//! by a crash goes back to `queued` at start-up ([`Store::requeue_interrupted`]).

mod audit;
mod commit;
mod events;
mod layouts;
mod model_use;
mod rebase;
mod scans;
mod schema;

use std::path::{Path, PathBuf};

use rusqlite::Connection;

pub use audit::AuditEntry;
pub use commit::{NewVersion, WebhooksFor};
pub use events::{Delivery, StoredEvent};
pub use layouts::{FacilityRow, HistoryEntry, StoredChange, VersionInfo};
pub use model_use::ModelUse;
pub use rebase::{rebase, Rebased, Touched};
pub use scans::{ScanRow, ScanStatus};

/// What went wrong in the store.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{}: {source}", path.display())]
    Sqlite {
        path: PathBuf,
        source: rusqlite::Error,
    },
    #[error("{}: schema version {found} is newer than this scan2twin knows ({known}); upgrade scan2twin", path.display())]
    SchemaTooNew {
        path: PathBuf,
        found: i64,
        known: i64,
    },
    #[error("{}: stored JSON is damaged: {detail}", path.display())]
    Damaged { path: PathBuf, detail: String },
    #[error("no such {what}: {id}")]
    NotFound { what: &'static str, id: String },
    /// An edit built on `expected` while another version became the newest.
    #[error("the layout changed: the edit was made on version {expected}, the newest is {}", current.map_or("none".to_string(), |v| v.to_string()))]
    Stale { expected: i64, current: Option<i64> },
}

pub type Result<T> = std::result::Result<T, Error>;

/// The twin database. Not `Sync`: the daemon keeps it behind a mutex and calls
/// it off the async runtime.
pub struct Store {
    conn: Connection,
    path: PathBuf,
}

impl std::fmt::Debug for Store {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Store").field("path", &self.path).finish()
    }
}

impl Store {
    /// Opens (creating it and its folder if needed) and migrates the database.
    pub fn open(path: &Path) -> Result<Store> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| Error::Sqlite {
                path: path.to_path_buf(),
                source: rusqlite::Error::ToSqlConversionFailure(Box::new(e)),
            })?;
        }
        let conn = Connection::open(path).map_err(|source| Error::Sqlite {
            path: path.to_path_buf(),
            source,
        })?;
        let mut store = Store {
            conn,
            path: path.to_path_buf(),
        };
        store.configure()?;
        schema::migrate(&mut store.conn).map_err(|e| store.wrap_migration(e))?;
        Ok(store)
    }

    /// An in-memory store, for tests.
    pub fn open_in_memory() -> Result<Store> {
        let path = PathBuf::from(":memory:");
        let conn = Connection::open_in_memory().map_err(|source| Error::Sqlite {
            path: path.clone(),
            source,
        })?;
        let mut store = Store { conn, path };
        store.configure()?;
        schema::migrate(&mut store.conn).map_err(|e| store.wrap_migration(e))?;
        Ok(store)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    fn configure(&self) -> Result<()> {
        scan2twin_sqlite::open_for_sharing(&self.conn).map_err(|e| self.err(e))?;
        self.conn
            .execute_batch("PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON;")
            .map_err(|e| self.err(e))
    }

    fn wrap_migration(&self, e: schema::MigrateError) -> Error {
        match e {
            schema::MigrateError::Sqlite(source) => self.err(source),
            schema::MigrateError::TooNew { found, known } => Error::SchemaTooNew {
                path: self.path.clone(),
                found,
                known,
            },
        }
    }

    fn err(&self, source: rusqlite::Error) -> Error {
        Error::Sqlite {
            path: self.path.clone(),
            source,
        }
    }

    /// Every row of `sql` with `args`, each read by `read`.
    fn rows<T, P: rusqlite::Params>(
        &self,
        sql: &str,
        args: P,
        read: impl FnMut(&rusqlite::Row<'_>) -> rusqlite::Result<T>,
    ) -> Result<Vec<T>> {
        let mut stmt = self.conn.prepare(sql).map_err(|e| self.err(e))?;
        let rows = stmt
            .query_map(args, read)
            .map_err(|e| self.err(e))?
            .collect::<rusqlite::Result<Vec<T>>>()
            .map_err(|e| self.err(e))?;
        Ok(rows)
    }

    fn damaged(&self, detail: impl std::fmt::Display) -> Error {
        Error::Damaged {
            path: self.path.clone(),
            detail: detail.to_string(),
        }
    }
}

/// Why a value could not be written as JSON: an error, never an empty row.
fn json_failed(e: serde_json::Error) -> rusqlite::Error {
    rusqlite::Error::ToSqlConversionFailure(Box::new(e))
}

/// Now as RFC 3339 in UTC with milliseconds: fixed width, so text order is time order.
pub fn now_rfc3339() -> String {
    format_time(time::OffsetDateTime::now_utc())
}

/// A time as the store writes it (UTC, milliseconds, `Z`).
pub fn format_time(t: time::OffsetDateTime) -> String {
    let t = t.to_offset(time::UtcOffset::UTC);
    format!(
        "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z",
        t.year(),
        u8::from(t.month()),
        t.day(),
        t.hour(),
        t.minute(),
        t.second(),
        t.millisecond()
    )
}

/// Parses any RFC 3339 time (any offset) into the store's form, for comparisons.
pub fn normalise_time(text: &str) -> Option<String> {
    time::OffsetDateTime::parse(text, &time::format_description::well_known::Rfc3339)
        .ok()
        .map(format_time)
}

#[cfg(test)]
mod tests;
