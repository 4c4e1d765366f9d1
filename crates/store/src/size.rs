//! How big the twin's database is, for `/metrics` (`scan2twin_store_bytes`):
//! SQLite's pages in use (the file, without its write-ahead log), or
//! PostgreSQL's `pg_database_size` of the current database.

use crate::{Result, Store};

impl Store {
    /// The database's size in bytes.
    pub fn size_bytes(&mut self) -> Result<i64> {
        let sql = match self.backend_name() {
            "sqlite" => {
                "SELECT page_count * page_size FROM pragma_page_count(), pragma_page_size()"
            }
            _ => "SELECT pg_database_size(current_database())",
        };
        let rows = self.with_conn(|c| Ok(c.query(sql, &[])?))?;
        match rows.first() {
            Some(row) => Ok(row.int(0)?),
            None => Ok(0),
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::Store;

    #[test]
    fn a_store_has_a_size_that_grows_with_its_rows() {
        let dir = tempfile::tempdir().unwrap();
        let mut store = Store::open(&dir.path().join("twin.sqlite")).unwrap();
        let empty = store.size_bytes().unwrap();
        assert!(empty > 0);
        for k in 0..200 {
            store
                .site(crate::DEFAULT_SITE)
                .record_event("scan_queued", Some(&format!("S-{k:06}")), &[])
                .unwrap();
        }
        assert!(store.size_bytes().unwrap() > empty);
    }

    /// On PostgreSQL (skipped without `SCAN2TWIN_TEST_PG_URL`).
    #[test]
    fn a_postgres_store_has_a_size() {
        let Some(db) = crate::testing::TestDatabase::create("size::postgres").unwrap() else {
            return;
        };
        let mut store = Store::open_url(db.url()).unwrap();
        assert!(store.size_bytes().unwrap() > 0);
    }
}
