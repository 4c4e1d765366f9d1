//! The little SQL surface the catalogue's logic is written against, once for
//! both databases: `scan2twin_sql`'s connection ([`scan2twin_sql::Conn`]),
//! [`Row`], [`Value`] and `args!` — the same as the twin's store — and one
//! thing only the catalogue has, the *large blob* ([`Conn::put_blob`]):
//! samples and preparations, bytes in SQLite, files of the shared folder in
//! PostgreSQL (`backend_pg::blobs`).

pub(crate) use scan2twin_sql::{args, Row, Value};

use crate::error::Result;

/// A connection, or a transaction on one, that also keeps large blobs.
pub(crate) trait Conn: scan2twin_sql::Conn {
    /// The value to store for a large blob (samples, preparations): the bytes
    /// themselves in SQLite, a reference to a file of the shared folder in
    /// PostgreSQL (written before this returns).
    fn put_blob(&mut self, data: &[u8]) -> Result<Value>;
    /// The bytes a stored large-blob value stands for.
    fn get_blob(&mut self, stored: &Value) -> Result<Vec<u8>>;
    /// Says that rows holding these large-blob values were deleted: the
    /// PostgreSQL backend removes the files no row names any more once the
    /// transaction has committed; SQLite has nothing to do.
    fn release_blobs(&mut self, _stored: Vec<Value>) {}
}
