//! The library's version: one counter (`catalogue_state.version`) that every
//! change to the catalogue's models moves on — an import, a re-import or
//! replacement, a new version, a removal or retirement, tags, attributes —
//! in the same transaction as the change ([`super::Library::change`]). What
//! later steps store beside a model (preparations, descriptors) does not move
//! it: those are caches of the models, not changes to them.
//!
//! A worker keeps its warm model bank and reads the version before each scan
//! (one row, however large the library): a different number means another
//! handle — another process, another worker of the fleet on the same
//! PostgreSQL database — changed the library, and the bank is rebuilt.

use super::Library;
use crate::error::Result;
use crate::sql::Conn;

/// Moves the version on by one.
pub(super) fn bump(conn: &mut dyn Conn) -> Result<()> {
    let n = conn.execute(
        "UPDATE catalogue_state SET version = version + 1 WHERE id = 1",
        &[],
    )?;
    if n != 1 {
        return Err(conn
            .damaged("catalogue_state holds no row: the library version is lost".into())
            .into());
    }
    Ok(())
}

impl Library {
    /// The library's version: a number that changes with every change to its
    /// models, whichever handle or process made it (see the module doc).
    pub fn version(&self) -> Result<i64> {
        self.read(|c| {
            Ok(
                c.query_one("SELECT version FROM catalogue_state WHERE id = 1", &[])?
                    .int(0)?,
            )
        })
    }
}
