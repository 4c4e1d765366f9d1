//! Which database a [`crate::Library`] handle speaks to — the SQLite file
//! ([`crate::backend_sqlite`]) or the fleet's PostgreSQL database
//! ([`crate::backend_pg`]) — and how a piece of the catalogue's logic runs on
//! it: read with each statement on its own, or written in one transaction
//! that holds the library's write lock. The logic itself (in `catalogue`,
//! `attributes`, `versions`, …) is written once against [`Conn`].

use scan2twin_sql::sqlite::SqliteConn;

use crate::backend_pg::{self, PgClient};
use crate::backend_sqlite;
use crate::error::Result;
use crate::location::LibraryLocation;
use crate::sql::Conn;

/// The connection behind a library handle.
pub(crate) enum Backend {
    Sqlite(rusqlite::Connection),
    Postgres(Box<PgClient>),
}

impl Backend {
    /// Opens (creating and migrating) the catalogue `location` names.
    pub(crate) fn open(location: &LibraryLocation) -> Result<Backend> {
        Ok(match location {
            LibraryLocation::Sqlite(path) => Backend::Sqlite(backend_sqlite::open(path)?),
            LibraryLocation::Postgres(pg) => Backend::Postgres(Box::new(backend_pg::connect(pg)?)),
        })
    }

    /// An in-memory SQLite catalogue.
    pub(crate) fn in_memory() -> Result<Backend> {
        Ok(Backend::Sqlite(backend_sqlite::open_in_memory()?))
    }

    /// `sqlite` or `postgres`, for logs and health.
    pub(crate) fn name(&self) -> &'static str {
        match self {
            Backend::Sqlite(_) => "sqlite",
            Backend::Postgres(_) => "postgres",
        }
    }

    /// `f` with each statement on its own (reads).
    pub(crate) fn read<T>(
        &mut self,
        location: &str,
        f: impl FnOnce(&mut dyn Conn) -> Result<T>,
    ) -> Result<T> {
        match self {
            Backend::Sqlite(c) => f(&mut SqliteConn::new(c, location)),
            Backend::Postgres(c) => c.autocommit(f),
        }
    }

    /// `f` in one writing transaction, committed when it returns `Ok`.
    pub(crate) fn write<T>(
        &mut self,
        location: &str,
        f: impl FnOnce(&mut dyn Conn) -> Result<T>,
    ) -> Result<T> {
        match self {
            Backend::Sqlite(c) => backend_sqlite::write(c, location, f),
            Backend::Postgres(c) => c.write(f),
        }
    }
}
