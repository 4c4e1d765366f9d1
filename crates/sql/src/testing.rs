//! Test support for suites that run on both databases (the store's, the
//! library's, the daemon's): a fresh PostgreSQL database per test on the
//! server `SCAN2TWIN_TEST_PG_URL` names, dropped when the test ends, so tests
//! run in parallel. `scripts/postgres run -- CMD…` starts a throw-away server
//! and sets the variable; CI always does. Without it a PostgreSQL variant
//! prints "skipped: SCAN2TWIN_TEST_PG_URL not set" and returns — never a
//! silent pass; under CI (`CI` set) it fails instead. The store and the
//! library wrap [`TestDatabase`] in their own (a store URL, a library location).

use std::sync::atomic::{AtomicU32, Ordering};

use crate::pg::pg_err;
use crate::{DbKind, DbUrl, Error, PgUrl, Result};

/// The variable naming the test server (any database on it: tests connect there
/// to create and drop their own).
pub const TEST_PG_URL_VAR: &str = "SCAN2TWIN_TEST_PG_URL";

/// Says, past the test harness's capture (so it shows in every run), that a
/// PostgreSQL variant was skipped; under CI (`CI` set) a missing server is a
/// failure instead, since CI always starts one.
fn skipped(test: &str) -> Result<Option<TestDatabase>> {
    use std::io::Write;
    if std::env::var_os("CI").is_some() {
        return Err(Error::Config {
            location: TEST_PG_URL_VAR.into(),
            detail: format!(
                "{test}: not set under CI: run the tests through scripts/postgres run -- …"
            ),
        });
    }
    // One write on a line of its own, so parallel tests' output does not split it.
    let line = format!(
        "\n{test}: skipped: {TEST_PG_URL_VAR} not set (scripts/postgres run -- … sets it)\n"
    );
    let _ = std::io::stderr().write_all(line.as_bytes());
    Ok(None)
}

/// A database made for one test; dropped (its connections ended) on drop.
#[derive(Debug)]
pub struct TestDatabase {
    admin: PgUrl,
    name: String,
    url: PgUrl,
}

impl TestDatabase {
    /// A new empty database named `{prefix}_{pid}_{n}_{nanos}`, connecting
    /// as `kind` does, or `None` — after printing the skip line naming `test`
    /// — when `SCAN2TWIN_TEST_PG_URL` is not set (an error under CI).
    pub fn create(test: &str, kind: &DbKind, prefix: &str) -> Result<Option<TestDatabase>> {
        let Some(admin) = admin_url(kind)? else {
            return skipped(test);
        };
        static NEXT: AtomicU32 = AtomicU32::new(0);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let name = format!(
            "{prefix}_{}_{}_{nanos}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        );
        run_admin(&admin, &format!("CREATE DATABASE {name}"))?;
        let url = admin.with_dbname(&name);
        Ok(Some(TestDatabase { admin, name, url }))
    }

    /// The database.
    pub fn url(&self) -> &PgUrl {
        &self.url
    }

    /// The URL as text, password included: for a child's environment.
    pub fn url_text(&self) -> &str {
        self.url.raw()
    }
}

impl Drop for TestDatabase {
    fn drop(&mut self) {
        let sql = format!("DROP DATABASE IF EXISTS {} WITH (FORCE)", self.name);
        if let Err(e) = run_admin(&self.admin, &sql) {
            eprintln!("test database {} left behind: {e}", self.name);
        }
    }
}

/// The test server's URL, if the variable is set.
fn admin_url(kind: &DbKind) -> Result<Option<PgUrl>> {
    let Some(text) = std::env::var(TEST_PG_URL_VAR)
        .ok()
        .filter(|t| !t.is_empty())
    else {
        return Ok(None);
    };
    match DbUrl::parse(&text, kind)? {
        DbUrl::Postgres(pg) => Ok(Some(*pg)),
        DbUrl::Sqlite(_) => Err(Error::Config {
            location: TEST_PG_URL_VAR.into(),
            detail: "must be a postgres:// URL".into(),
        }),
    }
}

/// One statement on the test server's own database, on a thread of its own
/// (the caller may be async code).
fn run_admin(admin: &PgUrl, sql: &str) -> Result<()> {
    let (admin, sql) = (admin.clone(), sql.to_string());
    let ran = std::thread::spawn(move || {
        let mut client = admin
            .config()
            .connect(postgres::NoTls)
            .map_err(|e| pg_err(admin.shown(), e))?;
        client
            .batch_execute(&sql)
            .map_err(|e| pg_err(admin.shown(), e))
    })
    .join();
    ran.unwrap_or_else(|_| {
        Err(Error::Config {
            location: TEST_PG_URL_VAR.into(),
            detail: "the admin connection panicked".into(),
        })
    })
}
