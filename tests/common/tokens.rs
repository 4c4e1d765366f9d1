//! Daemon tests with named tokens: the `[[server.tokens]]` entries of a
//! config (each secret by its SHA-256, as an operator writes it) and one HTTP
//! request as a token's bearer, answered with its status and JSON (or text).
//! Which daemon harness started the server is the test's business: the
//! request takes the full URL.
#![allow(dead_code)]

use serde_json::Value;
use sha2::{Digest, Sha256};

/// A request body: its content type (`""` sends none) and its bytes.
pub type Body<'a> = (&'a str, Vec<u8>);

/// The lowercase hex SHA-256 of `secret`: a `token_sha256` value.
pub fn sha256_hex(secret: &str) -> String {
    Sha256::digest(secret.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// One `[[server.tokens]]` table per `(name, role, secret)`, each by digest.
pub fn tokens_toml(tokens: &[(&str, &str, &str)]) -> String {
    tokens
        .iter()
        .map(|(name, role, secret)| {
            format!(
                "[[server.tokens]]\nname = {name:?}\nrole = {role:?}\ntoken_sha256 = {:?}\n",
                sha256_hex(secret)
            )
        })
        .collect()
}

/// No body.
pub fn empty() -> Body<'static> {
    ("", Vec::new())
}

/// `value` as an `application/json` body.
pub fn json(value: &Value) -> Body<'static> {
    ("application/json", value.to_string().into_bytes())
}

/// `method url` with `token` as bearer (none if `None`), `body` and the extra
/// `headers`; the status and the answer as JSON, or as a JSON string when it
/// is not JSON.
pub fn call(
    method: &str,
    url: &str,
    token: Option<&str>,
    body: Body,
    headers: &[(&str, &str)],
) -> (u16, Value) {
    let method = reqwest::Method::from_bytes(method.as_bytes()).expect("HTTP method");
    let mut r = super::daemon::client().request(method, url);
    if let Some(t) = token {
        r = r.bearer_auth(t);
    }
    if !body.0.is_empty() {
        r = r.header("content-type", body.0);
    }
    for (name, value) in headers {
        r = r.header(*name, *value);
    }
    let r = r
        .body(body.1)
        .send()
        .unwrap_or_else(|e| panic!("{url}: {e}"));
    let status = r.status().as_u16();
    let text = r.text().unwrap_or_default();
    (
        status,
        serde_json::from_str(&text).unwrap_or(Value::String(text)),
    )
}
