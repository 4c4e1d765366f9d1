//! `[server]`: the daemon's HTTP server — where it listens, the tokens callers
//! carry (`token`, `[[server.tokens]]`, see [`super::tokens`]), whether reads
//! need one, upload and request limits, the disk guard, CORS, the exports' limit and cache. Read by `daemon` (listen) and `api`.

use serde::{Deserialize, Serialize};

use super::tokens::TokenSettings;

/// `[server]`: the HTTP API of `serve`. Its `Debug` never shows the token.
#[derive(Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ServerSettings {
    /// Address and port to listen on. Default `127.0.0.1:8077`; port 0 picks a free one.
    pub listen: String,
    /// Bearer token with the admin role (named `server-token`), kept for
    /// configs from before named tokens. Default none (with no tokens at all,
    /// only a loopback address may be listened on).
    pub token: Option<String>,
    /// Named tokens with roles (viewer, editor, admin).
    pub tokens: Vec<TokenSettings>,
    /// Reads (GET) need no token. Default true; false: every call but the
    /// dashboard page and `/openapi.json` needs a viewer token or better.
    pub public_reads: bool,
    /// Largest scan or model upload, MiB. Default 4096.
    pub max_upload_mb: u64,
    /// A request (other than an upload, the event stream or an export) that takes longer
    /// gets 408, seconds. Default 30.
    pub request_timeout_secs: f64,
    /// An upload that sends nothing for this long is cut off with 408, seconds. Default 60.
    pub upload_idle_secs: f64,
    /// Below this much free space where the data folder is, new scans wait in
    /// the inbox (nothing is lost), uploads get 507 and `/readyz` says why, GB
    /// (10^9 bytes). Default 1; 0 turns the guard off.
    pub min_free_disk_gb: f64,
    /// Origins whose pages may call the API from a browser (CORS), e.g.
    /// `["https://planning.example.com"]`; `["*"]` allows any. Default none:
    /// CORS is off and browsers allow only the daemon's own dashboard.
    #[serde(deserialize_with = "origins")]
    pub cors_origins: Vec<String>,
    /// An export, KPI or comparison that takes longer gets 408 (the floor it
    /// was computing is kept for the next call), seconds. Default 300.
    pub export_timeout_secs: f64,
    /// How many scans' floors (computed from the downsampled scan, for the
    /// exports' plans and KPIs) are kept in memory. Default 4.
    pub export_cache_entries: usize,
}

/// `cors_origins`: each `*` or `http(s)://host[:port]`, without a path.
fn origins<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<String>, D::Error> {
    let list = Vec::<String>::deserialize(d)?;
    for origin in &list {
        let rest = origin
            .strip_prefix("https://")
            .or_else(|| origin.strip_prefix("http://"));
        let ok = origin == "*"
            || rest.is_some_and(|r| !r.is_empty() && !r.contains('/') && r.is_ascii());
        if !ok {
            return Err(serde::de::Error::custom(format!(
                "cors_origins: {origin:?} is not an origin (\"*\" or scheme://host[:port], no path)"
            )));
        }
    }
    Ok(list)
}

impl Default for ServerSettings {
    fn default() -> Self {
        ServerSettings {
            listen: "127.0.0.1:8077".into(),
            token: None,
            tokens: Vec::new(),
            public_reads: true,
            max_upload_mb: 4096,
            request_timeout_secs: 30.0,
            upload_idle_secs: 60.0,
            min_free_disk_gb: 1.0,
            cors_origins: Vec::new(),
            export_timeout_secs: 300.0,
            export_cache_entries: 4,
        }
    }
}

impl std::fmt::Debug for ServerSettings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ServerSettings")
            .field("listen", &self.listen)
            .field("token", &self.token.as_ref().map(|_| "<redacted>"))
            .field("tokens", &self.tokens)
            .field("public_reads", &self.public_reads)
            .field("max_upload_mb", &self.max_upload_mb)
            .field("request_timeout_secs", &self.request_timeout_secs)
            .field("upload_idle_secs", &self.upload_idle_secs)
            .field("min_free_disk_gb", &self.min_free_disk_gb)
            .field("cors_origins", &self.cors_origins)
            .field("export_timeout_secs", &self.export_timeout_secs)
            .field("export_cache_entries", &self.export_cache_entries)
            .finish()
    }
}
