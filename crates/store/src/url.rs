//! `[store]`: which database holds the twin, named by a URL —
//! `sqlite://PATH` (the default, `sqlite://<data_dir>/twin.sqlite`) or
//! `postgres://USER@HOST[:PORT]/DB` (`postgresql://` too; a unix socket as
//! `?host=/run/postgresql`). Also `SCAN2TWIN_STORE_URL`.
//!
//! The PostgreSQL password comes from `password_file` (its first line: a
//! mounted secret), from `password` (meant for `SCAN2TWIN_STORE_PASSWORD`),
//! or from the URL itself. It is never logged: a URL is shown with its
//! password masked ([`mask_password`]), and the settings' `Debug` hides it.

use std::path::{Path, PathBuf};

use scan2twin_sql::{DbKind, DbUrl};
use serde::{Deserialize, Serialize};

pub use scan2twin_sql::{mask_password, PgUrl};

use super::Result;

/// The variable that sets `[store] password` (a plain settings override).
pub const PASSWORD_VAR: &str = "SCAN2TWIN_STORE_PASSWORD";

/// How messages name the store, and how it names itself to PostgreSQL.
pub(crate) const KIND: DbKind = DbKind {
    section: "store",
    password_var: PASSWORD_VAR,
    application_name: "scan2twin",
};

/// `[store]`: where the twin's database is. Its `Debug` never shows the password.
#[derive(Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StoreSettings {
    /// `sqlite://PATH` or `postgres://USER@HOST[:PORT]/DB`. Default unset:
    /// `sqlite://<data_dir>/twin.sqlite`.
    pub url: Option<String>,
    /// A file whose first line is the PostgreSQL password. Default none.
    pub password_file: Option<PathBuf>,
    /// The PostgreSQL password itself, for `SCAN2TWIN_STORE_PASSWORD`; prefer
    /// `password_file` in a config file. Default none.
    pub password: Option<String>,
}

impl std::fmt::Debug for StoreSettings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StoreSettings")
            .field("url", &self.url.as_deref().map(mask_password))
            .field("password_file", &self.password_file)
            .field("password", &self.password.as_ref().map(|_| "<redacted>"))
            .finish()
    }
}

impl StoreSettings {
    /// The store these settings name, with its password in place; `data_dir`
    /// places the default SQLite file.
    pub fn resolve(&self, data_dir: &Path) -> Result<StoreUrl> {
        let url = DbUrl::resolve(
            &KIND,
            self.url.as_deref(),
            self.password_file.as_deref(),
            self.password.as_deref(),
        )?;
        Ok(url.map_or_else(
            || StoreUrl::Sqlite(data_dir.join("twin.sqlite")),
            StoreUrl::from,
        ))
    }
}

/// A store's database.
#[derive(Debug, Clone)]
pub enum StoreUrl {
    Sqlite(PathBuf),
    Postgres(Box<PgUrl>),
}

impl std::fmt::Display for StoreUrl {
    /// The URL with its password masked.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StoreUrl::Sqlite(path) => write!(f, "sqlite://{}", path.display()),
            StoreUrl::Postgres(pg) => f.write_str(pg.shown()),
        }
    }
}

impl From<DbUrl> for StoreUrl {
    fn from(url: DbUrl) -> Self {
        match url {
            DbUrl::Sqlite(path) => StoreUrl::Sqlite(path),
            DbUrl::Postgres(pg) => StoreUrl::Postgres(pg),
        }
    }
}

impl StoreUrl {
    /// Reads `sqlite://PATH`, `postgres://…` or `postgresql://…`.
    pub fn parse(text: &str) -> Result<StoreUrl> {
        Ok(DbUrl::parse(text, &KIND)?.into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_url_shows_and_debugs_with_its_password_masked() {
        let url = StoreUrl::parse("postgresql://a:pw@localhost/x").unwrap();
        assert!(!url.to_string().contains("pw"), "{url}");
        assert!(!format!("{url:?}").contains("pw"), "{url:?}");
    }

    #[test]
    fn the_default_is_the_data_folders_sqlite_file_and_bad_urls_say_why() {
        let s = StoreSettings::default();
        match s.resolve(Path::new("/srv/twin")).unwrap() {
            StoreUrl::Sqlite(p) => assert_eq!(p, PathBuf::from("/srv/twin/twin.sqlite")),
            other => panic!("{other}"),
        }
        let err = StoreUrl::parse("mysql://x/y").unwrap_err().to_string();
        assert!(err.contains("not a store URL: use sqlite://PATH"), "{err}");
        let err = StoreUrl::parse("postgres://u:pw@h")
            .unwrap_err()
            .to_string();
        assert!(err.contains("no database") && !err.contains("pw"), "{err}");
        assert!(StoreUrl::parse("sqlite://").is_err());
    }

    #[test]
    fn the_password_comes_from_its_file_or_the_setting_never_both() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("pw");
        std::fs::write(&file, "from-file\nignored\n").unwrap();
        let mut s = StoreSettings {
            url: Some("postgres://twin@db/twin".into()),
            password_file: Some(file),
            password: None,
        };
        let StoreUrl::Postgres(pg) = s.resolve(dir.path()).unwrap() else {
            panic!("not postgres")
        };
        assert_eq!(pg.config().get_password(), Some(&b"from-file"[..]));
        assert_eq!(pg.shown(), "postgres://twin@db/twin");
        s.password = Some("from-env".into());
        let err = s.resolve(dir.path()).unwrap_err().to_string();
        assert!(err.contains("set one") && !err.contains("from-"), "{err}");
        assert!(
            err.contains("[store] of") && err.contains(PASSWORD_VAR),
            "{err}"
        );
        s.password_file = None;
        let StoreUrl::Postgres(pg) = s.resolve(dir.path()).unwrap() else {
            panic!("not postgres")
        };
        assert_eq!(pg.config().get_password(), Some(&b"from-env"[..]));
        assert!(!format!("{s:?}").contains("from-env"));
    }
}
