//! `[[server.tokens]]`: named API tokens with a role (issue 31), and the
//! [`Keys`] the API checks callers against.
//!
//! The secret is never written in the config file: a token is given as the hex
//! SHA-256 of the secret (`token_sha256`), or as a file holding the secret
//! (`token_file`, e.g. a systemd `LoadCredential=` file under
//! `$CREDENTIALS_DIRECTORY`). Only digests are kept in memory; a `Debug` shows
//! neither. The older `[server] token` still works: it is an admin token named
//! `server-token`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use subtle::ConstantTimeEq;

use super::ServerSettings;

/// What a token may do; each role may do everything the ones before it may.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Every GET and the event stream.
    Viewer,
    /// Facility edits, scanned models, uploads of scans and models, model attributes.
    Editor,
    /// Deletions and library removals.
    Admin,
}

impl Role {
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Viewer => "viewer",
            Role::Editor => "editor",
            Role::Admin => "admin",
        }
    }
}

/// One `[[server.tokens]]` table.
#[derive(Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TokenSettings {
    /// Who holds it; recorded as `by` on everything the token changes.
    pub name: String,
    pub role: Role,
    /// Hex SHA-256 of the secret (`printf %s "$SECRET" | sha256sum`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub token_sha256: Option<String>,
    /// A file whose content (trailing newline ignored) is the secret.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub token_file: Option<PathBuf>,
    /// The `[[sites]]` ids the token may use (403 on any other site). Default: every site.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sites: Option<Vec<String>>,
}

impl std::fmt::Debug for TokenSettings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TokenSettings")
            .field("name", &self.name)
            .field("role", &self.role)
            .field(
                "token_sha256",
                &self.token_sha256.as_ref().map(|_| "<redacted>"),
            )
            .field("token_file", &self.token_file)
            .field("sites", &self.sites)
            .finish()
    }
}

/// Why the tokens cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum TokenError {
    #[error("[[server.tokens]] {name:?}: give exactly one of token_sha256 and token_file")]
    OneSecret { name: String },
    #[error("[[server.tokens]] {name:?}: token_sha256 must be 64 hex digits (the SHA-256 of the secret)")]
    BadDigest { name: String },
    #[error("[[server.tokens]] {name:?}: token_file {}: {source}", path.display())]
    File {
        name: String,
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("[[server.tokens]] {name:?}: token_file {} is empty", path.display())]
    EmptyFile { name: String, path: PathBuf },
    #[error("[[server.tokens]]: a token needs a name (it is recorded as `by`)")]
    NoName,
    #[error("[[server.tokens]]: the name {0:?} is given twice")]
    Duplicate(String),
}

/// A token as the API checks it.
#[derive(Clone)]
struct Key {
    name: String,
    role: Role,
    digest: [u8; 32],
    sites: Option<Vec<String>>,
}

/// Who a presented token is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Identity {
    pub name: String,
    pub role: Role,
    /// The sites it may use; `None`: every site.
    pub sites: Option<Vec<String>>,
}

impl Identity {
    /// Whether the token may call the routes of `site`.
    pub fn may_use(&self, site: &str) -> bool {
        self.sites
            .as_ref()
            .is_none_or(|sites| sites.iter().any(|s| s == site))
    }
}

/// Every usable token, as digests. Empty: the API is open (loopback only).
#[derive(Clone, Default)]
pub struct Keys {
    keys: Vec<Key>,
}

impl std::fmt::Debug for Keys {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let names: Vec<(&str, Role)> = self
            .keys
            .iter()
            .map(|k| (k.name.as_str(), k.role))
            .collect();
        f.debug_struct("Keys").field("tokens", &names).finish()
    }
}

/// The legacy `[server] token`'s name.
pub const LEGACY_TOKEN_NAME: &str = "server-token";

impl Keys {
    /// The tokens of `[server]`: `token` (admin) and every `[[server.tokens]]`.
    pub fn load(server: &ServerSettings) -> Result<Keys, TokenError> {
        let mut keys = Vec::new();
        if let Some(secret) = server.token.as_deref().filter(|t| !t.is_empty()) {
            keys.push(Key {
                name: LEGACY_TOKEN_NAME.into(),
                role: Role::Admin,
                digest: Sha256::digest(secret.as_bytes()).into(),
                sites: None,
            });
        }
        for t in &server.tokens {
            if t.name.trim().is_empty() {
                return Err(TokenError::NoName);
            }
            if keys.iter().any(|k: &Key| k.name == t.name) {
                return Err(TokenError::Duplicate(t.name.clone()));
            }
            let digest = match (&t.token_sha256, &t.token_file) {
                (Some(hex), None) => parse_digest(hex).ok_or_else(|| TokenError::BadDigest {
                    name: t.name.clone(),
                })?,
                (None, Some(path)) => digest_of_file(&t.name, path)?,
                _ => {
                    return Err(TokenError::OneSecret {
                        name: t.name.clone(),
                    })
                }
            };
            keys.push(Key {
                name: t.name.clone(),
                role: t.role,
                digest,
                sites: t.sites.clone(),
            });
        }
        Ok(Keys { keys })
    }

    /// Whether any token is configured (then the API checks callers).
    pub fn any(&self) -> bool {
        !self.keys.is_empty()
    }

    /// The token `presented` is, if any. Every key is compared, each in
    /// constant time on digests, so neither the length nor which key matched
    /// leaks through the time taken.
    pub fn identify(&self, presented: &str) -> Option<Identity> {
        let given: [u8; 32] = Sha256::digest(presented.as_bytes()).into();
        let mut found = None;
        for key in &self.keys {
            if bool::from(key.digest.ct_eq(&given)) && found.is_none() {
                found = Some(Identity {
                    name: key.name.clone(),
                    role: key.role,
                    sites: key.sites.clone(),
                });
            }
        }
        found
    }
}

/// 64 hex digits as bytes.
fn parse_digest(hex: &str) -> Option<[u8; 32]> {
    let hex = hex.trim();
    if hex.len() != 64 || !hex.is_ascii() {
        return None;
    }
    let mut out = [0u8; 32];
    for (i, byte) in out.iter_mut().enumerate() {
        *byte = u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).ok()?;
    }
    Some(out)
}

/// The digest of the secret in `path` (one trailing newline is not part of it).
fn digest_of_file(name: &str, path: &Path) -> Result<[u8; 32], TokenError> {
    let text = std::fs::read(path).map_err(|source| TokenError::File {
        name: name.to_string(),
        path: path.to_path_buf(),
        source,
    })?;
    let secret = text
        .strip_suffix(b"\n")
        .map(|t| t.strip_suffix(b"\r").unwrap_or(t))
        .unwrap_or(&text);
    if secret.is_empty() {
        return Err(TokenError::EmptyFile {
            name: name.to_string(),
            path: path.to_path_buf(),
        });
    }
    Ok(Sha256::digest(secret).into())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn token(name: &str, role: Role) -> TokenSettings {
        TokenSettings {
            name: name.into(),
            role,
            token_sha256: None,
            token_file: None,
            sites: None,
        }
    }

    #[test]
    fn tokens_by_digest_by_file_and_the_legacy_token_are_told_apart() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("anna");
        std::fs::write(&file, "anna-secret\n").unwrap();
        let hex: String = Sha256::digest(b"bob-secret")
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        let server = ServerSettings {
            token: Some("legacy".into()),
            tokens: vec![
                TokenSettings {
                    token_file: Some(file),
                    ..token("anna", Role::Editor)
                },
                TokenSettings {
                    token_sha256: Some(hex.to_uppercase()),
                    ..token("bob", Role::Viewer)
                },
            ],
            ..ServerSettings::default()
        };
        let keys = Keys::load(&server).unwrap();
        let who = |t: &str| keys.identify(t).map(|i| (i.name, i.role));
        assert_eq!(who("anna-secret"), Some(("anna".into(), Role::Editor)));
        assert_eq!(who("bob-secret"), Some(("bob".into(), Role::Viewer)));
        assert_eq!(who("legacy"), Some((LEGACY_TOKEN_NAME.into(), Role::Admin)));
        assert_eq!(who("anna-secret\n"), None);
        assert_eq!(who(""), None);
        let shown = format!("{keys:?} {server:?}");
        assert!(
            !shown.contains(&hex.to_uppercase()) && !shown.contains("legacy\""),
            "{shown}"
        );
    }

    #[test]
    fn a_token_without_one_secret_or_with_a_missing_file_is_refused_by_name() {
        let both = ServerSettings {
            tokens: vec![token("anna", Role::Editor)],
            ..ServerSettings::default()
        };
        assert!(matches!(
            Keys::load(&both),
            Err(TokenError::OneSecret { .. })
        ));
        let missing = ServerSettings {
            tokens: vec![TokenSettings {
                token_file: Some("/nonexistent/anna".into()),
                ..token("anna", Role::Editor)
            }],
            ..ServerSettings::default()
        };
        let e = Keys::load(&missing).unwrap_err().to_string();
        assert!(
            e.contains("\"anna\"") && e.contains("/nonexistent/anna"),
            "{e}"
        );
        let short = ServerSettings {
            tokens: vec![TokenSettings {
                token_sha256: Some("abc".into()),
                ..token("bob", Role::Viewer)
            }],
            ..ServerSettings::default()
        };
        assert!(matches!(
            Keys::load(&short),
            Err(TokenError::BadDigest { .. })
        ));
    }

    #[test]
    fn a_token_limited_to_sites_may_use_only_those() {
        let hex = "0".repeat(64);
        let server = ServerSettings {
            tokens: vec![TokenSettings {
                token_sha256: Some(hex),
                sites: Some(vec!["pilsen".into()]),
                ..token("anna", Role::Editor)
            }],
            token: Some("legacy".into()),
            ..ServerSettings::default()
        };
        let keys = Keys::load(&server).unwrap();
        let legacy = keys.identify("legacy").unwrap();
        assert!(legacy.may_use("pilsen") && legacy.may_use("augsburg"));
        let anna = Identity {
            name: "anna".into(),
            role: Role::Editor,
            sites: Some(vec!["pilsen".into()]),
        };
        assert!(anna.may_use("pilsen") && !anna.may_use("augsburg"));
    }
}
