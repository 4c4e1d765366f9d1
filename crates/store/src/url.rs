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
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::{Error, Result};

/// The variable that sets `[store] password` (a plain settings override).
pub const PASSWORD_VAR: &str = "SCAN2TWIN_STORE_PASSWORD";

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
        let Some(text) = self.url.as_deref().filter(|u| !u.trim().is_empty()) else {
            return Ok(StoreUrl::Sqlite(data_dir.join("twin.sqlite")));
        };
        let mut url = StoreUrl::parse(text)?;
        if let (StoreUrl::Postgres(pg), Some(password)) = (&mut url, self.password(text)?) {
            pg.config.password(password);
        }
        Ok(url)
    }

    /// The password from `password_file` or `password` (both set is an error).
    fn password(&self, url: &str) -> Result<Option<String>> {
        let bad = |detail: String| Error::Config {
            location: format!("[store] of {}", mask_password(url)),
            detail,
        };
        match (&self.password_file, &self.password) {
            (Some(_), Some(_)) => Err(bad(format!(
                "both password_file and password ({PASSWORD_VAR}) are set: set one"
            ))),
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
            StoreUrl::Postgres(pg) => f.write_str(&pg.shown),
        }
    }
}

/// A PostgreSQL database: the driver's settings and the URL as shown (masked).
/// Its `Debug` is the masked URL.
#[derive(Clone)]
pub struct PgUrl {
    pub(crate) config: postgres::Config,
    shown: String,
    /// The URL as given (with any password it holds), for deriving test databases.
    raw: String,
}

impl std::fmt::Debug for PgUrl {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PgUrl({})", self.shown)
    }
}

impl PgUrl {
    /// The URL with its password masked, for logs and errors.
    pub fn shown(&self) -> &str {
        &self.shown
    }

    /// The database's name.
    pub fn dbname(&self) -> Option<&str> {
        self.config.get_dbname()
    }

    /// The same server and credentials, another database; and that URL as text
    /// (with the password it was given in, for a child process's environment).
    pub fn with_dbname(&self, name: &str) -> (PgUrl, String) {
        let raw = replace_dbname(&self.raw, name);
        let mut config = self.config.clone();
        config.dbname(name);
        let url = PgUrl {
            config,
            shown: mask_password(&raw),
            raw: raw.clone(),
        };
        (url, raw)
    }
}

impl StoreUrl {
    /// Reads `sqlite://PATH`, `postgres://…` or `postgresql://…`.
    pub fn parse(text: &str) -> Result<StoreUrl> {
        let text = text.trim();
        let bad = |detail: String| Error::Config {
            location: mask_password(text),
            detail,
        };
        if let Some(path) = text.strip_prefix("sqlite://") {
            if path.is_empty() {
                return Err(bad("a sqlite:// URL needs a file path".into()));
            }
            return Ok(StoreUrl::Sqlite(PathBuf::from(path)));
        }
        if !(text.starts_with("postgres://") || text.starts_with("postgresql://")) {
            return Err(bad(
                "not a store URL: use sqlite://PATH or postgres://USER@HOST/DB".into(),
            ));
        }
        let mut config = postgres::Config::from_str(text)
            .map_err(|e| bad(format!("not a PostgreSQL URL: {}", super::error_chain(&e))))?;
        if config.get_dbname().is_none() {
            return Err(bad(
                "the URL names no database (postgres://USER@HOST/DB)".into()
            ));
        }
        if config.get_connect_timeout().is_none() {
            config.connect_timeout(CONNECT_TIMEOUT);
        }
        config.application_name("scan2twin");
        Ok(StoreUrl::Postgres(Box::new(PgUrl {
            config,
            shown: mask_password(text),
            raw: text.to_string(),
        })))
    }
}

/// How long connecting may take when the URL does not say (`connect_timeout=`).
const CONNECT_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(10);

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
    let query = tail.split_once('?').map(|(_, q)| q);
    match query {
        Some(q) => format!("{scheme}://{authority}/{name}?{q}"),
        None => format!("{scheme}://{authority}/{name}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passwords_are_masked_wherever_the_url_holds_them() {
        assert_eq!(
            mask_password("postgres://twin:s3cret@db.plant:5433/twin"),
            "postgres://twin:***@db.plant:5433/twin"
        );
        assert_eq!(
            mask_password("postgres://twin@db/twin?password=s3cret&sslmode=disable"),
            "postgres://twin@db/twin?password=***&sslmode=disable"
        );
        assert_eq!(
            mask_password("postgres://twin@db/twin"),
            "postgres://twin@db/twin"
        );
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
        assert!(err.contains("sqlite://PATH"), "{err}");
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
        assert_eq!(pg.config.get_password(), Some(&b"from-file"[..]));
        assert_eq!(pg.shown(), "postgres://twin@db/twin");
        s.password = Some("from-env".into());
        let err = s.resolve(dir.path()).unwrap_err().to_string();
        assert!(err.contains("set one") && !err.contains("from-"), "{err}");
        s.password_file = None;
        let StoreUrl::Postgres(pg) = s.resolve(dir.path()).unwrap() else {
            panic!("not postgres")
        };
        assert_eq!(pg.config.get_password(), Some(&b"from-env"[..]));
        assert!(!format!("{s:?}").contains("from-env"));
        let (other, raw) = pg.with_dbname("t_1");
        assert_eq!(
            (other.dbname(), raw.as_str()),
            (Some("t_1"), "postgres://twin@db/t_1")
        );
    }
}
