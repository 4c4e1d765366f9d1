//! A database named by a URL — `sqlite://PATH` or
//! `postgres://USER@HOST[:PORT]/DB` (`postgresql://` too; a unix socket as
//! `?host=/run/postgresql`) — and its PostgreSQL password, from
//! `password_file` (its first line: a mounted secret), from `password` (meant
//! for an environment variable) or from the URL itself. A password is never
//! shown: a URL is shown with it masked ([`mask_password`]).
//!
//! What differs between the twin's `[store]` and the library's `[library]`
//! is a [`DbKind`]; their settings types, defaults and how they print stay
//! with them.

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Duration;

use crate::{error_chain, Error, Result};

/// How messages name one of scan2twin's databases, and how it names itself
/// to the PostgreSQL server.
#[derive(Debug)]
pub struct DbKind {
    /// Its settings section without brackets (`store`, `library`): messages
    /// say `[store] of URL` and "not a store URL".
    pub section: &'static str,
    /// The variable that sets the section's `password`.
    pub password_var: &'static str,
    /// The connection's `application_name` (shown in `pg_stat_activity`).
    pub application_name: &'static str,
}

/// A database: a SQLite file or a PostgreSQL database.
#[derive(Debug, Clone)]
pub enum DbUrl {
    Sqlite(PathBuf),
    Postgres(Box<PgUrl>),
}

/// How long connecting may take when the URL does not say (`connect_timeout=`).
const CONNECT_TIMEOUT: Duration = Duration::from_secs(10);

impl DbUrl {
    /// Reads `sqlite://PATH`, `postgres://…` or `postgresql://…`.
    pub fn parse(text: &str, kind: &DbKind) -> Result<DbUrl> {
        let text = text.trim();
        let bad = |detail: String| Error::Config {
            location: mask_password(text),
            detail,
        };
        if let Some(path) = text.strip_prefix("sqlite://") {
            if path.is_empty() {
                return Err(bad("a sqlite:// URL needs a file path".into()));
            }
            return Ok(DbUrl::Sqlite(PathBuf::from(path)));
        }
        if !(text.starts_with("postgres://") || text.starts_with("postgresql://")) {
            return Err(bad(format!(
                "not a {} URL: use sqlite://PATH or postgres://USER@HOST/DB",
                kind.section
            )));
        }
        let mut config = postgres::Config::from_str(text)
            .map_err(|e| bad(format!("not a PostgreSQL URL: {}", error_chain(&e))))?;
        if config.get_dbname().is_none() {
            return Err(bad(
                "the URL names no database (postgres://USER@HOST/DB)".into()
            ));
        }
        if config.get_connect_timeout().is_none() {
            config.connect_timeout(CONNECT_TIMEOUT);
        }
        config.application_name(kind.application_name);
        Ok(DbUrl::Postgres(Box::new(PgUrl {
            config,
            shown: mask_password(text),
            raw: text.to_string(),
        })))
    }

    /// The database a settings section names: `None` when its `url` is unset
    /// or blank (the caller's default), else the URL with the password from
    /// `password_file` or `password` in place (both set is an error).
    pub fn resolve(
        kind: &DbKind,
        url: Option<&str>,
        password_file: Option<&Path>,
        password: Option<&str>,
    ) -> Result<Option<DbUrl>> {
        let Some(text) = url.filter(|u| !u.trim().is_empty()) else {
            return Ok(None);
        };
        let mut url = DbUrl::parse(text, kind)?;
        if let DbUrl::Postgres(pg) = &mut url {
            if let Some(password) = read_password(kind, text, password_file, password)? {
                pg.config.password(password);
            }
        }
        Ok(Some(url))
    }
}

/// The password from `file` (its first line) or `value`; both is an error.
fn read_password(
    kind: &DbKind,
    url: &str,
    file: Option<&Path>,
    value: Option<&str>,
) -> Result<Option<String>> {
    let bad = |detail: String| Error::Config {
        location: format!("[{}] of {}", kind.section, mask_password(url)),
        detail,
    };
    match (file, value) {
        (Some(_), Some(_)) => Err(bad(format!(
            "both password_file and password ({}) are set: set one",
            kind.password_var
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
        (None, password) => Ok(password.filter(|p| !p.is_empty()).map(str::to_string)),
    }
}

/// A PostgreSQL database: the driver's settings and the URL as shown (masked).
/// Its `Debug` is the masked URL.
#[derive(Clone)]
pub struct PgUrl {
    config: postgres::Config,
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

    /// The driver's settings, password included.
    pub fn config(&self) -> &postgres::Config {
        &self.config
    }

    /// The URL as given, password included: only for a test's child process.
    pub fn raw(&self) -> &str {
        &self.raw
    }

    /// The database's name.
    pub fn dbname(&self) -> Option<&str> {
        self.config.get_dbname()
    }

    /// The same server and credentials, another database.
    pub fn with_dbname(&self, name: &str) -> PgUrl {
        let raw = replace_dbname(&self.raw, name);
        let mut config = self.config.clone();
        config.dbname(name);
        PgUrl {
            config,
            shown: mask_password(&raw),
            raw,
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

    const KIND: DbKind = DbKind {
        section: "thing",
        password_var: "THING_PASSWORD",
        application_name: "scan2twin-test",
    };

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
        let DbUrl::Postgres(pg) = DbUrl::parse("postgresql://a:pw@localhost/x", &KIND).unwrap()
        else {
            panic!("not postgres")
        };
        assert!(!pg.shown().contains("pw") && !format!("{pg:?}").contains("pw"));
        assert_eq!(pg.config().get_application_name(), Some("scan2twin-test"));
    }

    #[test]
    fn bad_urls_say_why_in_the_kinds_words() {
        let err = DbUrl::parse("mysql://x/y", &KIND).unwrap_err().to_string();
        assert!(
            err.contains("not a thing URL") && err.contains("sqlite://PATH"),
            "{err}"
        );
        let err = DbUrl::parse("postgres://u:pw@h", &KIND)
            .unwrap_err()
            .to_string();
        assert!(err.contains("no database") && !err.contains("pw"), "{err}");
        assert!(DbUrl::parse("sqlite://", &KIND).is_err());
        assert!(DbUrl::resolve(&KIND, Some("  "), None, None)
            .unwrap()
            .is_none());
    }

    #[test]
    fn the_password_comes_from_its_file_or_the_setting_never_both() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("pw");
        std::fs::write(&file, "from-file\nignored\n").unwrap();
        let url = Some("postgres://twin@db/twin");
        let pg = |found: Option<DbUrl>| match found {
            Some(DbUrl::Postgres(pg)) => pg,
            other => panic!("{other:?}"),
        };
        let from_file = pg(DbUrl::resolve(&KIND, url, Some(&file), None).unwrap());
        assert_eq!(from_file.config().get_password(), Some(&b"from-file"[..]));
        assert_eq!(from_file.shown(), "postgres://twin@db/twin");
        let err = DbUrl::resolve(&KIND, url, Some(&file), Some("from-env"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("[thing] of") && err.contains("THING_PASSWORD"),
            "{err}"
        );
        assert!(err.contains("set one") && !err.contains("from-"), "{err}");
        let from_env = pg(DbUrl::resolve(&KIND, url, None, Some("from-env")).unwrap());
        assert_eq!(from_env.config().get_password(), Some(&b"from-env"[..]));
        let other = from_env.with_dbname("t_1");
        assert_eq!(
            (other.dbname(), other.raw()),
            (Some("t_1"), "postgres://twin@db/t_1")
        );
    }
}
