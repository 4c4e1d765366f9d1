//! Test support for suites that run on both databases (this crate's tests,
//! the twin's): a fresh PostgreSQL database per test on the server
//! `SCAN2TWIN_TEST_PG_URL` names, dropped when the test ends, so tests run in
//! parallel — the same variable and rules as the twin store's
//! (`scan2twin_store::testing`). `scripts/postgres run -- CMD…` starts a
//! throw-away server and sets it; CI always does. Without it a PostgreSQL
//! variant prints "skipped: SCAN2TWIN_TEST_PG_URL not set" and returns —
//! never a silent pass; under CI (`CI` set) it fails instead.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU32, Ordering};

use crate::backend_pg::pg_err;
use crate::error::{Error, Result};
use crate::location::{LibraryLocation, PgLibrary};

/// The variable naming the test server.
pub const TEST_PG_URL_VAR: &str = "SCAN2TWIN_TEST_PG_URL";

/// A PostgreSQL library database made for one test; dropped on drop.
#[derive(Debug)]
pub struct TestDatabase {
    admin: PgLibrary,
    name: String,
    location: LibraryLocation,
}

impl TestDatabase {
    /// A new empty database whose blobs go to `files` (created), or `None` — after
    /// printing the skip line naming `test` — when `SCAN2TWIN_TEST_PG_URL` is
    /// not set (an error under CI).
    pub fn create(test: &str, files: PathBuf) -> Result<Option<TestDatabase>> {
        let Some(admin) = admin_url()? else {
            return skipped(test);
        };
        static NEXT: AtomicU32 = AtomicU32::new(0);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let name = format!(
            "s2t_lib_test_{}_{}_{nanos}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        );
        std::fs::create_dir_all(&files).map_err(|source| Error::Io {
            path: files.clone(),
            source,
        })?;
        run_admin(&admin, &format!("CREATE DATABASE {name}"))?;
        let location = LibraryLocation::Postgres(Box::new(admin.with_dbname(&name, files)));
        Ok(Some(TestDatabase {
            admin,
            name,
            location,
        }))
    }

    /// The database as a library location.
    pub fn location(&self) -> &LibraryLocation {
        &self.location
    }

    /// The URL as text, password included: for a child's `SCAN2TWIN_LIBRARY_URL`.
    pub fn url_text(&self) -> &str {
        match &self.location {
            LibraryLocation::Postgres(pg) => pg.raw(),
            LibraryLocation::Sqlite(_) => "",
        }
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

/// Prints (past the harness's capture) that a PostgreSQL variant was skipped;
/// under CI a missing server is an error.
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
    let line = format!(
        "\n{test}: skipped: {TEST_PG_URL_VAR} not set (scripts/postgres run -- … sets it)\n"
    );
    let _ = std::io::stderr().write_all(line.as_bytes());
    Ok(None)
}

/// The test server, if the variable is set.
fn admin_url() -> Result<Option<PgLibrary>> {
    let Some(text) = std::env::var(TEST_PG_URL_VAR)
        .ok()
        .filter(|t| !t.is_empty())
    else {
        return Ok(None);
    };
    match LibraryLocation::parse(&text, PathBuf::new())? {
        LibraryLocation::Postgres(pg) => Ok(Some(*pg)),
        LibraryLocation::Sqlite(_) => Err(Error::Config {
            location: TEST_PG_URL_VAR.into(),
            detail: "must be a postgres:// URL".into(),
        }),
    }
}

/// One statement on the test server's own database, on a thread of its own
/// (the caller may be async code).
fn run_admin(admin: &PgLibrary, sql: &str) -> Result<()> {
    let (admin, sql) = (admin.clone(), sql.to_string());
    let ran = std::thread::spawn(move || {
        let mut client = admin
            .config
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

/// The crate's own suites on both backends: [`Db`] and `on_both!`.
#[cfg(test)]
pub(crate) mod both {
    use std::path::Path;

    use super::TestDatabase;
    use crate::location::LibraryLocation;
    use crate::{Library, LibraryParams};

    /// One backend's fresh, empty library for a test, with a scratch folder
    /// (model files; the PostgreSQL blobs under `files/`).
    pub(crate) struct Db {
        location: LibraryLocation,
        dir: tempfile::TempDir,
        _pg: Option<TestDatabase>,
    }

    impl Db {
        pub(crate) fn sqlite() -> Db {
            let dir = tempfile::tempdir().unwrap();
            Db {
                location: LibraryLocation::Sqlite(dir.path().join("library.sqlite")),
                dir,
                _pg: None,
            }
        }

        /// `None` (the skip line printed) without a test server.
        pub(crate) fn postgres(test: &str) -> Option<Db> {
            let dir = tempfile::tempdir().unwrap();
            let pg = TestDatabase::create(test, dir.path().join("files")).unwrap()?;
            Some(Db {
                location: pg.location().clone(),
                dir,
                _pg: Some(pg),
            })
        }

        /// A handle on this test's library (each call a new connection).
        pub(crate) fn open(&self, params: LibraryParams) -> Library {
            Library::open_location(&self.location, params).unwrap()
        }

        /// The scratch folder.
        pub(crate) fn dir(&self) -> &Path {
            self.dir.path()
        }

        pub(crate) fn is_postgres(&self) -> bool {
            self._pg.is_some()
        }
    }

    /// `NAME::sqlite` and `NAME::postgres`, each calling `NAME(&Db)`.
    macro_rules! on_both {
        ($($name:ident),* $(,)?) => {$(
            mod $name {
                #[test]
                fn sqlite() {
                    super::$name(&$crate::testing::both::Db::sqlite());
                }
                #[test]
                fn postgres() {
                    let test = concat!(module_path!(), "::postgres");
                    if let Some(db) = $crate::testing::both::Db::postgres(test) {
                        super::$name(&db);
                    }
                }
            }
        )*};
    }
    pub(crate) use on_both;
}
