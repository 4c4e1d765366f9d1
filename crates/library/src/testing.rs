//! Test support for suites that run on both databases (this crate's tests,
//! the twin's): a fresh PostgreSQL database per test on the server
//! `SCAN2TWIN_TEST_PG_URL` names, dropped when the test ends, so tests run in
//! parallel — the same variable, rules and code as the twin store's
//! (`scan2twin_sql::testing`). `scripts/postgres run -- CMD…` starts a
//! throw-away server and sets it; CI always does. Without it a PostgreSQL
//! variant prints "skipped: SCAN2TWIN_TEST_PG_URL not set" and returns —
//! never a silent pass; under CI (`CI` set) it fails instead.

use std::path::PathBuf;

use crate::error::{Error, Result};
use crate::location::{LibraryLocation, PgLibrary, KIND};

pub use scan2twin_sql::testing::TEST_PG_URL_VAR;

/// A PostgreSQL library database made for one test; dropped on drop.
#[derive(Debug)]
pub struct TestDatabase {
    db: scan2twin_sql::testing::TestDatabase,
    location: LibraryLocation,
}

impl TestDatabase {
    /// A new empty database whose blobs go to `files` (created), or `None` — after
    /// printing the skip line naming `test` — when `SCAN2TWIN_TEST_PG_URL` is
    /// not set (an error under CI).
    pub fn create(test: &str, files: PathBuf) -> Result<Option<TestDatabase>> {
        let Some(db) = scan2twin_sql::testing::TestDatabase::create(test, &KIND, "s2t_lib_test")?
        else {
            return Ok(None);
        };
        std::fs::create_dir_all(&files).map_err(|source| Error::Io {
            path: files.clone(),
            source,
        })?;
        let location = LibraryLocation::Postgres(Box::new(PgLibrary::new(db.url().clone(), files)));
        Ok(Some(TestDatabase { db, location }))
    }

    /// The database as a library location.
    pub fn location(&self) -> &LibraryLocation {
        &self.location
    }

    /// The URL as text, password included: for a child's `SCAN2TWIN_LIBRARY_URL`.
    pub fn url_text(&self) -> &str {
        self.db.url_text()
    }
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
