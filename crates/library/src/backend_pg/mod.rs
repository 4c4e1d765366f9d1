//! The PostgreSQL backend, for a fleet: one catalogue every worker shares.
//! What the catalogue asks of its connections ([`SCHEMA`]: its migrations
//! ([`schema`]), its tables in a schema of their own, its write lock), the
//! shared folder checked before connecting, and its large blobs as files of
//! that folder ([`blobs`]). Connecting again, the runner and the SQL surface
//! on the `postgres` client are `scan2twin_sql::pg`'s.
//!
//! The catalogue's tables live in the schema `scan2twin_library` (the
//! connection's `search_path`), so the library may share one database with
//! the twin's store without a name of one meeting a name of the other.
//! Writing transactions first take a transaction-scoped advisory lock
//! ([`WRITE_LOCK`]), so writers are serialised the way SQLite's write lock
//! serialises them: a free name stays free until it is taken, and a blob file
//! is never removed while another writer is adding a row that names it.

use postgres::GenericClient;
use scan2twin_sql::pg::{self, PgConn, PgSchema};
use scan2twin_sql::Row;

pub(crate) mod blobs;
mod schema;

use crate::error::{Error, Result};
use crate::location::PgLibrary;
use crate::sql::{Conn, Value};
use blobs::Blobs;

/// The advisory lock key every writing transaction holds ("s2tlibra"); not
/// the store's, so the store's writers and the library's do not wait on each other.
const WRITE_LOCK: i64 = 0x7332_746c_6962_7261;

/// What the catalogue asks of its PostgreSQL database.
static SCHEMA: PgSchema = PgSchema {
    namespace: Some("scan2twin_library"),
    version_table: "library_schema",
    write_lock: WRITE_LOCK,
    migrations: schema::MIGRATIONS,
    migrated_log: Some("model library schema migrated"),
};

/// A connected, migrated client and the shared folder's blobs.
pub(crate) struct PgClient {
    client: pg::PgClient,
    blobs: Blobs,
}

/// Connects (into the catalogue's schema) and brings the schema up to date.
/// The shared folder must exist first: a missing one is most often a share
/// that is not mounted, and blobs written to a folder of this machine's own
/// would be missing on every other worker.
pub(crate) fn connect(url: &PgLibrary) -> Result<PgClient> {
    if !url.files().is_dir() {
        return Err(Error::Config {
            location: url.shown().to_string(),
            detail: format!(
                "the shared folder `[library] files` {} does not exist or is not a folder: mount it (every worker mounts the same folder) or create it",
                url.files().display()
            ),
        });
    }
    Ok(PgClient {
        client: pg::connect(url.url(), &SCHEMA)?,
        blobs: Blobs::new(url.files().to_path_buf()),
    })
}

impl PgClient {
    /// `f` with each statement committed on its own (reads).
    pub(crate) fn autocommit<T>(
        &mut self,
        f: impl FnOnce(&mut dyn Conn) -> Result<T>,
    ) -> Result<T> {
        let blobs = &self.blobs;
        let (out, released) = self
            .client
            .on_client(|client, location| with_blobs(client, location, blobs, f))?;
        self.collect(released)?;
        Ok(out)
    }

    /// `f` in one transaction holding [`WRITE_LOCK`]; rolled back unless it
    /// returns `Ok`. Blob files its deleted rows named and no row names any
    /// more are removed after it committed.
    pub(crate) fn write<T>(&mut self, f: impl FnOnce(&mut dyn Conn) -> Result<T>) -> Result<T> {
        let blobs = &self.blobs;
        let (out, released) = self
            .client
            .locked(|tx, location| with_blobs(tx, location, blobs, f))?;
        self.collect(released)?;
        Ok(out)
    }

    /// Removes the blob files among `released` that no row names, each
    /// checked and removed under the write lock (so a writer adding a row
    /// that names the same content either came first, and the file stays, or
    /// comes after, and writes it again).
    fn collect(&mut self, released: Vec<Value>) -> Result<()> {
        if released.is_empty() {
            return Ok(());
        }
        let blobs = &self.blobs;
        self.client.locked(|tx, location| {
            let mut conn = BlobConn::new(tx, location, blobs);
            blobs.remove_unnamed(&mut conn, &released)
        })
    }
}

/// `f` on `client` as the catalogue's [`Conn`]: its answer, and the blobs
/// its deleted rows named.
fn with_blobs<T, C: GenericClient>(
    client: &mut C,
    location: &str,
    blobs: &Blobs,
    f: impl FnOnce(&mut dyn Conn) -> Result<T>,
) -> Result<(T, Vec<Value>)> {
    let mut conn = BlobConn::new(client, location, blobs);
    let out = f(&mut conn)?;
    Ok((out, conn.released))
}

/// A client or a transaction as the catalogue's [`Conn`]: its large blobs
/// are files of the shared folder, and the ones its deleted rows named are
/// gathered in `released` for [`PgClient::collect`].
struct BlobConn<'a, C: GenericClient> {
    conn: PgConn<'a, C>,
    blobs: &'a Blobs,
    released: Vec<Value>,
}

impl<'a, C: GenericClient> BlobConn<'a, C> {
    fn new(client: &'a mut C, location: &'a str, blobs: &'a Blobs) -> Self {
        BlobConn {
            conn: PgConn::new(client, location),
            blobs,
            released: Vec::new(),
        }
    }
}

impl<C: GenericClient> scan2twin_sql::Conn for BlobConn<'_, C> {
    fn execute(&mut self, sql: &str, args: &[Value]) -> scan2twin_sql::Result<u64> {
        self.conn.execute(sql, args)
    }

    fn query(&mut self, sql: &str, args: &[Value]) -> scan2twin_sql::Result<Vec<Row>> {
        self.conn.query(sql, args)
    }

    fn location(&self) -> &str {
        self.conn.location()
    }

    fn skip_locked(&self) -> &'static str {
        self.conn.skip_locked()
    }
}

impl<C: GenericClient> Conn for BlobConn<'_, C> {
    fn put_blob(&mut self, data: &[u8]) -> Result<Value> {
        self.blobs.put(data).map(Value::Text)
    }

    fn get_blob(&mut self, stored: &Value) -> Result<Vec<u8>> {
        match stored {
            Value::Text(key) => self.blobs.get(key),
            other => Err(scan2twin_sql::Conn::damaged(
                self,
                format!("{other:?} is not a reference to a file of the shared folder"),
            )
            .into()),
        }
    }

    fn release_blobs(&mut self, stored: Vec<Value>) {
        self.released.extend(stored);
    }
}
