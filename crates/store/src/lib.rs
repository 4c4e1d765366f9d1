//! The twin's store: scans and their queue, layout versions, facilities, changes
//! and the notification outbox, in one database: SQLite (`var/twin.sqlite`, the
//! default, nothing to install) or PostgreSQL (a fleet's shared database), named
//! by `[store] url` ([`StoreSettings`], [`StoreUrl`]).
//!
//! All SQL lives in this crate, behind [`Store`]'s methods: the daemon, the API
//! and the CLI hold a `Store` and never see which database stands behind it.
//! The store's logic (the queue, commits and their rebase, the outbox, the audit
//! trail, the planners' uploaded plans) is written once against a small SQL
//! surface ([`sql::Conn`]) that `scan2twin-sql` implements on each driver
//! (rusqlite, the synchronous `postgres` client) — with the URL and password
//! handling, the connections and the migration runners; this crate keeps its
//! own migrations (`backend_sqlite::schema`, `backend_pg::schema`). Every processed scan is written in one transaction
//! ([`Store::commit_scan`]): the scan row, the new layout version, its
//! placements, its changes and its outgoing events — all or nothing, so a crash
//! at any point leaves either the whole result or none of it. Writing
//! transactions are serialised (SQLite's write lock, taken at their start; a
//! transaction-scoped advisory lock in PostgreSQL), so ids handed out as
//! `MAX + 1` and the staleness check of an edit hold across processes.
//!
//! Who changed what: manual versions and changes carry the token's name
//! (`actor`), and every person's call is an [`AuditEntry`]. A person's edit
//! names the version it was built on and is refused when stale; a scan that
//! finishes after edits carries them onto its result ([`rebase`]).
//!
//! Sites ([`SiteStore`], `site.rs`): every scan, version, facility, change,
//! event, audit row and plan belongs to a site; `store.site("augsburg-hall-3")`
//! is the handle on one site's rows, and what the fleet shares (the queue's
//! recovery, deliveries, metrics) stays on `Store`.
//!
//! The scans table doubles as the job queue: a scan row moves
//! `receiving → queued → processing → done | failed`. Workers take scans as
//! leases ([`Store::claim_lease`], `lease.rs`): several workers — tasks of one
//! daemon or daemons on one PostgreSQL — share the queue, each scan processed
//! once, and a scan whose worker died is taken again when its lease expires.
//! A row left `processing` without a lease goes back to `queued` at start-up
//! ([`Store::requeue_interrupted`]). The same idea keeps the rest of a fleet's
//! work single: a webhook receiver is drained by one sender at a time under a
//! lease on it ([`Store::claim_deliveries`], `deliveries.rs`), a job only one
//! daemon may run is claimed by name and site ([`Store::claim_job`],
//! `jobs.rs`), and a site's `overdue` is recorded by one check-and-write
//! transaction ([`SiteStore::record_overdue_if_silent`], `silence.rs`).

mod audit;
mod backend_pg;
mod backend_sqlite;
pub mod backup;
mod commit;
mod deliveries;
mod events;
mod jobs;
mod layouts;
mod lease;
mod model_use;
mod plans;
mod queue_age;
mod rebase;
mod scans;
mod silence;
mod site;
mod size;
mod sql;
pub mod testing;
mod url;

use std::path::Path;

pub use audit::AuditEntry;
pub use commit::{NewVersion, WebhooksFor};
pub use deliveries::ReceiverLease;
pub use events::{Delivery, StoredEvent};
pub use jobs::JobLease;
pub use layouts::{FacilityRow, HistoryEntry, StoredChange, VersionInfo};
pub use lease::Lease;
pub use model_use::ModelUse;
pub use plans::{NewPlan, PlanInfo};
pub use rebase::{rebase, Rebased, Touched};
pub use scans::{ScanRow, ScanStatus};
pub use silence::Silence;
pub use site::{check_site_id, SiteStore, DEFAULT_SITE};
pub use url::{mask_password, StoreSettings, StoreUrl, PASSWORD_VAR};

use scan2twin_sql::pg::{self, PgClient};
use scan2twin_sql::sqlite::SqliteConn;
use scan2twin_sql::Error as SqlError;
use sql::Conn;

/// What went wrong in the store.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The database refused, a store URL or password cannot be used, stored
    /// data is damaged, or the schema is newer than this scan2twin: the SQL
    /// layer's errors, each naming the database file, or the PostgreSQL URL
    /// with its password masked.
    #[error(transparent)]
    Sql(#[from] SqlError),
    #[error("no such {what}: {id}")]
    NotFound { what: &'static str, id: String },
    /// An edit built on `expected` while another version became the newest.
    #[error("the layout changed: the edit was made on version {expected}, the newest is {}", current.map_or("none".to_string(), |v| v.to_string()))]
    Stale { expected: i64, current: Option<i64> },
    /// A worker's result for a scan it no longer holds (its lease expired and
    /// another worker took the scan, or it was released): nothing was written.
    #[error("scan {scan}: worker {worker} no longer holds its lease ({now})")]
    LeaseLost {
        scan: String,
        worker: String,
        /// Where the scan stands now (`processing by …`, `done`, …).
        now: String,
    },
}

impl Error {
    /// The error naming `location` where the layer that made it could not.
    fn at(mut self, here: &str) -> Error {
        if let Error::Sql(SqlError::Damaged { location, .. }) = &mut self {
            if location.is_empty() {
                *location = here.to_string();
            }
        }
        self
    }

    /// Stored data that cannot be read back; an empty `location` is filled
    /// in by the handle that ran the statement.
    fn damaged(location: String, detail: String) -> Error {
        Error::Sql(SqlError::Damaged { location, detail })
    }

    /// A file or setting that cannot be used.
    fn config(location: String, detail: String) -> Error {
        Error::Sql(SqlError::Config { location, detail })
    }
}

pub type Result<T> = std::result::Result<T, Error>;

/// The connection behind a store.
enum Backend {
    Sqlite(rusqlite::Connection),
    Postgres(Box<PgClient>),
}

/// The twin database. Not `Sync`: the daemon keeps it behind a mutex and calls
/// it off the async runtime (both drivers block).
pub struct Store {
    backend: Backend,
    location: String,
}

impl std::fmt::Debug for Store {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Store")
            .field("location", &self.location)
            .finish()
    }
}

impl Store {
    /// Opens (creating it and its folder if needed) and migrates the SQLite database at `path`.
    pub fn open(path: &Path) -> Result<Store> {
        let conn = backend_sqlite::open(path)?;
        Ok(Store {
            backend: Backend::Sqlite(conn),
            location: path.display().to_string(),
        })
    }

    /// Opens and migrates the store a URL names (SQLite file or PostgreSQL database).
    pub fn open_url(url: &StoreUrl) -> Result<Store> {
        match url {
            StoreUrl::Sqlite(path) => Store::open(path),
            StoreUrl::Postgres(pg) => Ok(Store {
                backend: Backend::Postgres(Box::new(pg::connect(pg, &backend_pg::SCHEMA)?)),
                location: pg.shown().to_string(),
            }),
        }
    }

    /// An in-memory SQLite store, for tests.
    pub fn open_in_memory() -> Result<Store> {
        Ok(Store {
            backend: Backend::Sqlite(backend_sqlite::open_in_memory()?),
            location: ":memory:".into(),
        })
    }

    /// The database file, or the PostgreSQL URL with its password masked.
    pub fn location(&self) -> &str {
        &self.location
    }

    /// `postgres` or `sqlite`, for logs and metrics.
    pub fn backend_name(&self) -> &'static str {
        match self.backend {
            Backend::Sqlite(_) => "sqlite",
            Backend::Postgres(_) => "postgres",
        }
    }

    /// Runs `f` on the connection, each statement on its own (autocommit).
    fn with_conn<T>(&mut self, f: impl FnOnce(&mut dyn Conn) -> Result<T>) -> Result<T> {
        let here = &self.location;
        let done = match &mut self.backend {
            Backend::Sqlite(c) => f(&mut SqliteConn::new(c, here)),
            Backend::Postgres(c) => c.autocommit(f),
        };
        done.map_err(|e| e.at(here))
    }

    /// Runs `f` in one writing transaction: committed when it returns `Ok`,
    /// rolled back otherwise. Writers are serialised (see the crate's doc).
    fn write<T>(&mut self, f: impl FnOnce(&mut dyn Conn) -> Result<T>) -> Result<T> {
        let here = &self.location;
        let done = match &mut self.backend {
            Backend::Sqlite(c) => scan2twin_sql::sqlite::write(c, here, |c| f(c)),
            Backend::Postgres(c) => c.write(f),
        };
        done.map_err(|e| e.at(here))
    }

    /// `(name, count)` rows of a `GROUP BY` query, for metrics.
    fn count_by(&mut self, sql: &str) -> Result<Vec<(String, i64)>> {
        let rows = self.with_conn(|c| Ok(c.query(sql, &[])?))?;
        rows.iter().map(|r| Ok((r.text(0)?, r.int(1)?))).collect()
    }

    /// Runs one statement outside the store's methods: for tests that damage rows.
    #[doc(hidden)]
    pub fn execute_raw(&mut self, sql: &str, args: &[&str]) -> Result<u64> {
        let args: Vec<sql::Value> = args.iter().map(|a| sql::Value::from(*a)).collect();
        self.with_conn(|c| Ok(c.execute(sql, &args)?))
    }
}

/// `value` as a JSON tree (an event's body, an audit entry).
fn to_json_value<T: serde::Serialize + ?Sized>(value: &T) -> Result<serde_json::Value> {
    serde_json::to_value(value).map_err(|e| {
        Error::damaged(
            String::new(),
            format!("a value cannot be written as JSON: {e}"),
        )
    })
}

/// `value` as JSON text for a row: a value that cannot be written is an error, never an empty row.
fn to_json<T: serde::Serialize + ?Sized>(value: &T) -> Result<String> {
    serde_json::to_string(value).map_err(|e| {
        Error::damaged(
            String::new(),
            format!("a value cannot be written as JSON: {e}"),
        )
    })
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
