//! `[library]`: where the catalogue is — a SQLite file (the default,
//! `<data_dir>/library.sqlite`, also `library = "PATH"` as before) or a
//! PostgreSQL database the fleet shares (`url = "postgres://USER@HOST/DB"`,
//! also `SCAN2TWIN_LIBRARY_URL`), with `files`, the shared folder every worker
//! mounts, for model files and the stored preparations PostgreSQL does not
//! hold (docs/library.md).
//!
//! The password comes from `password_file` (its first line), `password`
//! (meant for `SCAN2TWIN_LIBRARY_PASSWORD`) or the URL, and is never shown: a
//! location prints with it masked, and the settings' `Debug` hides it — the
//! same rules as the twin's `[store]`.

use std::path::{Path, PathBuf};

use scan2twin_sql::{DbKind, DbUrl, PgUrl};
use serde::{Deserialize, Serialize};

pub use scan2twin_sql::mask_password;

use crate::error::Result;

/// How messages name the library, and how it names itself to PostgreSQL.
pub(crate) const KIND: DbKind = DbKind {
    section: "library",
    password_var: "SCAN2TWIN_LIBRARY_PASSWORD",
    application_name: "scan2twin-library",
};

/// `[library]`. Its `Debug` never shows the password.
#[derive(Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LibrarySettings {
    /// The SQLite catalogue file. Default `<data_dir>/library.sqlite`.
    pub path: Option<PathBuf>,
    /// `sqlite://PATH` or `postgres://USER@HOST[:PORT]/DB`. Default unset: the
    /// SQLite file `path`.
    pub url: Option<String>,
    /// The folder for model files (uploads, the models inbox) and, on
    /// PostgreSQL, stored preparations; shared by every worker. Default
    /// `<data_dir>/models`.
    pub files: Option<PathBuf>,
    /// A file whose first line is the PostgreSQL password. Default none.
    pub password_file: Option<PathBuf>,
    /// The PostgreSQL password itself, for `SCAN2TWIN_LIBRARY_PASSWORD`;
    /// prefer `password_file` in a config file. Default none.
    pub password: Option<String>,
}

impl std::fmt::Debug for LibrarySettings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LibrarySettings")
            .field("path", &self.path)
            .field("url", &self.url.as_deref().map(mask_password))
            .field("files", &self.files)
            .field("password_file", &self.password_file)
            .field("password", &self.password.as_ref().map(|_| "<redacted>"))
            .finish()
    }
}

/// A config file's `library = "PATH"` (the key before `[library]`) or the table.
#[derive(Deserialize)]
#[serde(untagged)]
enum PathOrTable {
    Path(PathBuf),
    Table(LibrarySettings),
}

impl LibrarySettings {
    /// Reads `library = "PATH"` as well as a `[library]` table (serde's
    /// `deserialize_with`).
    pub fn path_or_table<'de, D: serde::Deserializer<'de>>(
        d: D,
    ) -> std::result::Result<Self, D::Error> {
        Ok(match PathOrTable::deserialize(d)? {
            PathOrTable::Path(path) => LibrarySettings {
                path: Some(path),
                ..Default::default()
            },
            PathOrTable::Table(table) => table,
        })
    }

    /// The folder for model files and shared preparations.
    pub fn files_dir(&self, data_dir: &Path) -> PathBuf {
        self.files
            .clone()
            .unwrap_or_else(|| data_dir.join("models"))
    }

    /// The catalogue these settings name, its password in place; `data_dir`
    /// places the defaults.
    pub fn resolve(&self, data_dir: &Path) -> Result<LibraryLocation> {
        let url = DbUrl::resolve(
            &KIND,
            self.url.as_deref(),
            self.password_file.as_deref(),
            self.password.as_deref(),
        )?;
        Ok(match url {
            None => LibraryLocation::Sqlite(
                self.path
                    .clone()
                    .unwrap_or_else(|| data_dir.join("library.sqlite")),
            ),
            Some(url) => LibraryLocation::from_url(url, self.files_dir(data_dir)),
        })
    }
}

/// Where a catalogue is.
#[derive(Debug, Clone)]
pub enum LibraryLocation {
    Sqlite(PathBuf),
    Postgres(Box<PgLibrary>),
}

/// A catalogue in PostgreSQL: the database (its `Debug` the masked URL) and
/// the shared folder of its large blobs.
#[derive(Clone)]
pub struct PgLibrary {
    url: PgUrl,
    pub(crate) files: PathBuf,
}

impl std::fmt::Debug for PgLibrary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "PgLibrary({}, files {})",
            self.url.shown(),
            self.files.display()
        )
    }
}

impl PgLibrary {
    /// The URL with its password masked, for logs and errors.
    pub fn shown(&self) -> &str {
        self.url.shown()
    }

    /// The shared folder.
    pub fn files(&self) -> &Path {
        &self.files
    }

    /// The database, password included.
    pub(crate) fn url(&self) -> &PgUrl {
        &self.url
    }

    /// The same database with its blobs in `files` (tests).
    pub(crate) fn new(url: PgUrl, files: PathBuf) -> PgLibrary {
        PgLibrary { url, files }
    }
}

impl From<&Path> for LibraryLocation {
    fn from(path: &Path) -> Self {
        LibraryLocation::Sqlite(path.to_path_buf())
    }
}

impl From<&PathBuf> for LibraryLocation {
    fn from(path: &PathBuf) -> Self {
        LibraryLocation::Sqlite(path.clone())
    }
}

impl From<PathBuf> for LibraryLocation {
    fn from(path: PathBuf) -> Self {
        LibraryLocation::Sqlite(path)
    }
}

impl From<&LibraryLocation> for LibraryLocation {
    fn from(location: &LibraryLocation) -> Self {
        location.clone()
    }
}

impl std::fmt::Display for LibraryLocation {
    /// The file, or the URL with its password masked.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LibraryLocation::Sqlite(path) => write!(f, "{}", path.display()),
            LibraryLocation::Postgres(pg) => f.write_str(pg.shown()),
        }
    }
}

impl LibraryLocation {
    /// Reads `sqlite://PATH`, `postgres://…` or `postgresql://…`; `files` is
    /// the shared folder of a PostgreSQL catalogue.
    pub fn parse(text: &str, files: PathBuf) -> Result<LibraryLocation> {
        Ok(LibraryLocation::from_url(DbUrl::parse(text, &KIND)?, files))
    }

    fn from_url(url: DbUrl, files: PathBuf) -> LibraryLocation {
        match url {
            DbUrl::Sqlite(path) => LibraryLocation::Sqlite(path),
            DbUrl::Postgres(url) => {
                LibraryLocation::Postgres(Box::new(PgLibrary::new(*url, files)))
            }
        }
    }

    /// Whether there is a catalogue to read: the SQLite file exists; a
    /// PostgreSQL catalogue is made at its first connection, so it always is.
    pub fn exists(&self) -> bool {
        match self {
            LibraryLocation::Sqlite(path) => path.is_file(),
            LibraryLocation::Postgres(_) => true,
        }
    }

    /// The folder beside the catalogue for files the library makes itself
    /// (scanned objects' models): the SQLite file's folder, or the shared folder.
    pub fn files_dir(&self) -> PathBuf {
        match self {
            LibraryLocation::Sqlite(path) => path
                .parent()
                .filter(|d| !d.as_os_str().is_empty())
                .unwrap_or(Path::new("."))
                .to_path_buf(),
            LibraryLocation::Postgres(pg) => pg.files.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_is_the_sqlite_file_and_a_path_still_reads() {
        let data = Path::new("/srv/s2t");
        let s = LibrarySettings::default();
        match s.resolve(data).unwrap() {
            LibraryLocation::Sqlite(p) => assert_eq!(p, data.join("library.sqlite")),
            other => panic!("{other}"),
        }
        assert_eq!(s.files_dir(data), data.join("models"));
        #[derive(Deserialize)]
        struct Top {
            #[serde(deserialize_with = "LibrarySettings::path_or_table")]
            library: LibrarySettings,
        }
        let old: Top = toml::from_str(r#"library = "/x/lib.sqlite""#).unwrap();
        assert_eq!(old.library.path, Some(PathBuf::from("/x/lib.sqlite")));
        let new: Top = toml::from_str(
            "[library]\nurl = \"postgres://s2t:pw@db/lib\"\nfiles = \"/srv/models\"\n",
        )
        .unwrap();
        let LibraryLocation::Postgres(pg) = new.library.resolve(data).unwrap() else {
            panic!("not postgres")
        };
        assert_eq!(pg.shown(), "postgres://s2t:***@db/lib");
        assert_eq!(pg.files(), Path::new("/srv/models"));
        assert!(!format!("{:?}", new.library).contains("pw"));
    }

    #[test]
    fn bad_urls_and_two_passwords_are_refused_without_showing_them() {
        let err = LibraryLocation::parse("mysql://x/y", PathBuf::new())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("not a library URL: use sqlite://PATH"),
            "{err}"
        );
        let err = LibraryLocation::parse("postgres://u:pw@h", PathBuf::new())
            .unwrap_err()
            .to_string();
        assert!(err.contains("no database") && !err.contains("pw"), "{err}");
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("pw");
        std::fs::write(&file, "from-file\n").unwrap();
        let mut s = LibrarySettings {
            url: Some("postgres://s2t@db/lib".into()),
            password_file: Some(file),
            ..Default::default()
        };
        let LibraryLocation::Postgres(pg) = s.resolve(dir.path()).unwrap() else {
            panic!("not postgres")
        };
        assert_eq!(pg.url().config().get_password(), Some(&b"from-file"[..]));
        s.password = Some("from-env".into());
        let err = s.resolve(dir.path()).unwrap_err().to_string();
        assert!(err.contains("set one") && !err.contains("from-"), "{err}");
        assert!(
            err.contains("[library] of") && err.contains("SCAN2TWIN_LIBRARY_PASSWORD"),
            "{err}"
        );
    }
}
