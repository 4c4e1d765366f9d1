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
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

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
        let default_file = || {
            self.path
                .clone()
                .unwrap_or_else(|| data_dir.join("library.sqlite"))
        };
        let Some(text) = self.url.as_deref().filter(|u| !u.trim().is_empty()) else {
            return Ok(LibraryLocation::Sqlite(default_file()));
        };
        match LibraryLocation::parse(text, self.files_dir(data_dir))? {
            LibraryLocation::Postgres(mut pg) => {
                if let Some(password) = self.password(text)? {
                    pg.config.password(password);
                }
                Ok(LibraryLocation::Postgres(pg))
            }
            sqlite => Ok(sqlite),
        }
    }

    /// The password from `password_file` or `password` (both set is an error).
    fn password(&self, url: &str) -> Result<Option<String>> {
        let bad = |detail: String| Error::Config {
            location: format!("[library] of {}", mask_password(url)),
            detail,
        };
        match (&self.password_file, &self.password) {
            (Some(_), Some(_)) => Err(bad(
                "both password_file and password (SCAN2TWIN_LIBRARY_PASSWORD) are set: set one"
                    .into(),
            )),
            (Some(file), None) => {
                let text = std::fs::read_to_string(file)
                    .map_err(|e| bad(format!("password_file {}: {e}", file.display())))?;
                let line = text.lines().next().unwrap_or("").to_string();
                if line.is_empty() {
                    return Err(bad(format!("password_file {} is empty", file.display())));
                }
                Ok(Some(line))
            }
            (None, password) => Ok(password.clone().filter(|p| !p.is_empty())),
        }
    }
}

/// Where a catalogue is.
#[derive(Debug, Clone)]
pub enum LibraryLocation {
    Sqlite(PathBuf),
    Postgres(Box<PgLibrary>),
}

/// A catalogue in PostgreSQL: the driver's settings, the URL as shown (masked),
/// and the shared folder of its large blobs. Its `Debug` is the masked URL.
#[derive(Clone)]
pub struct PgLibrary {
    pub(crate) config: postgres::Config,
    shown: String,
    /// The URL as given (with any password), for deriving test databases.
    raw: String,
    pub(crate) files: PathBuf,
}

impl std::fmt::Debug for PgLibrary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "PgLibrary({}, files {})",
            self.shown,
            self.files.display()
        )
    }
}

impl PgLibrary {
    /// The URL with its password masked, for logs and errors.
    pub fn shown(&self) -> &str {
        &self.shown
    }

    /// The shared folder.
    pub fn files(&self) -> &Path {
        &self.files
    }

    /// The URL as given, password included: only for a test's child process.
    pub(crate) fn raw(&self) -> &str {
        &self.raw
    }

    /// The same server and credentials, another database (tests).
    pub(crate) fn with_dbname(&self, name: &str, files: PathBuf) -> PgLibrary {
        let raw = replace_dbname(&self.raw, name);
        let mut config = self.config.clone();
        config.dbname(name);
        PgLibrary {
            config,
            shown: mask_password(&raw),
            raw,
            files,
        }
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
            LibraryLocation::Postgres(pg) => f.write_str(&pg.shown),
        }
    }
}

impl LibraryLocation {
    /// Reads `sqlite://PATH`, `postgres://…` or `postgresql://…`; `files` is
    /// the shared folder of a PostgreSQL catalogue.
    pub fn parse(text: &str, files: PathBuf) -> Result<LibraryLocation> {
        let text = text.trim();
        let bad = |detail: String| Error::Config {
            location: mask_password(text),
            detail,
        };
        if let Some(path) = text.strip_prefix("sqlite://") {
            if path.is_empty() {
                return Err(bad("a sqlite:// URL needs a file path".into()));
            }
            return Ok(LibraryLocation::Sqlite(PathBuf::from(path)));
        }
        if !(text.starts_with("postgres://") || text.starts_with("postgresql://")) {
            return Err(bad(
                "not a library URL: use sqlite://PATH or postgres://USER@HOST/DB".into(),
            ));
        }
        let mut config = postgres::Config::from_str(text)
            .map_err(|e| bad(format!("not a PostgreSQL URL: {e}")))?;
        if config.get_dbname().is_none() {
            return Err(bad(
                "the URL names no database (postgres://USER@HOST/DB)".into()
            ));
        }
        if config.get_connect_timeout().is_none() {
            config.connect_timeout(std::time::Duration::from_secs(10));
        }
        config.application_name("scan2twin-library");
        Ok(LibraryLocation::Postgres(Box::new(PgLibrary {
            config,
            shown: mask_password(text),
            raw: text.to_string(),
            files,
        })))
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

/// `url` with the password in its user part and any `password=` parameter
/// replaced by `***`.
pub fn mask_password(url: &str) -> String {
    let (scheme, rest) = match url.split_once("://") {
        Some((s, r)) => (format!("{s}://"), r),
        None => (String::new(), url),
    };
    let end = rest.find(['/', '?']).unwrap_or(rest.len());
    let (authority, tail) = rest.split_at(end);
    let authority = match authority.rsplit_once('@') {
        Some((user, host)) => match user.split_once(':') {
            Some((name, _)) => format!("{name}:***@{host}"),
            None => authority.to_string(),
        },
        None => authority.to_string(),
    };
    let tail = match tail.split_once('?') {
        Some((path, query)) => {
            let params: Vec<String> = query
                .split('&')
                .map(|p| match p.split_once('=') {
                    Some((k, _)) if k.eq_ignore_ascii_case("password") => format!("{k}=***"),
                    _ => p.to_string(),
                })
                .collect();
            format!("{path}?{}", params.join("&"))
        }
        None => tail.to_string(),
    };
    format!("{scheme}{authority}{tail}")
}

/// `url` naming database `name` instead of its own.
fn replace_dbname(url: &str, name: &str) -> String {
    let Some((scheme, rest)) = url.split_once("://") else {
        return url.to_string();
    };
    let end = rest.find(['/', '?']).unwrap_or(rest.len());
    let (authority, tail) = rest.split_at(end);
    match tail.split_once('?').map(|(_, q)| q) {
        Some(q) => format!("{scheme}://{authority}/{name}?{q}"),
        None => format!("{scheme}://{authority}/{name}"),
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
        assert!(err.contains("sqlite://PATH"), "{err}");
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
        assert_eq!(pg.config.get_password(), Some(&b"from-file"[..]));
        s.password = Some("from-env".into());
        let err = s.resolve(dir.path()).unwrap_err().to_string();
        assert!(err.contains("set one") && !err.contains("from-"), "{err}");
    }
}
