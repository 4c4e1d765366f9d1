//! `[server]`: the daemon's HTTP server — where it listens, the tokens callers
//! carry (`token`, `[[server.tokens]]`, see [`super::tokens`]), whether reads
//! need one, upload and request limits, the disk guard. Read by `daemon` (listen) and `api`.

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
            .finish()
    }
}
