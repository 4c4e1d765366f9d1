//! Test support for suites that run on both databases (this crate's tests,
//! the daemon's tests): a fresh PostgreSQL database per test on the server
//! `SCAN2TWIN_TEST_PG_URL` names, dropped when the test ends, so tests run in
//! parallel. `scripts/postgres run -- CMD…` starts a throw-away server and sets
//! the variable; CI always does. Without it a PostgreSQL variant prints
//! "skipped: SCAN2TWIN_TEST_PG_URL not set" and returns — never a silent pass.
//! The server, the skip line and the dropping are `scan2twin_sql::testing`'s.

use super::url::{StoreUrl, KIND};
use super::Result;

pub use scan2twin_sql::testing::TEST_PG_URL_VAR;

/// A database made for one test; dropped (its connections ended) on drop.
#[derive(Debug)]
pub struct TestDatabase {
    db: scan2twin_sql::testing::TestDatabase,
    url: StoreUrl,
}

impl TestDatabase {
    /// A new empty database, or `None` — after printing the skip line naming
    /// `test` — when `SCAN2TWIN_TEST_PG_URL` is not set (an error under CI).
    pub fn create(test: &str) -> Result<Option<TestDatabase>> {
        let Some(db) = scan2twin_sql::testing::TestDatabase::create(test, &KIND, "s2t_test")?
        else {
            return Ok(None);
        };
        let url = StoreUrl::Postgres(Box::new(db.url().clone()));
        Ok(Some(TestDatabase { db, url }))
    }

    /// The database as a store URL.
    pub fn url(&self) -> &StoreUrl {
        &self.url
    }

    /// The URL as text, password included: for a child's `SCAN2TWIN_STORE_URL`.
    pub fn url_text(&self) -> &str {
        self.db.url_text()
    }
}
