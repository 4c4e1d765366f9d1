//! `[[webhooks]]`: who receives change notifications, and which.

use serde::{Deserialize, Serialize};

/// `[[webhooks]]`: one receiver of change notifications. Its `Debug` never shows the secret.
#[derive(Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WebhookSettings {
    pub url: String,
    /// HMAC-SHA256 key for `X-Scan2twin-Signature`. Default none (unsigned).
    #[serde(default)]
    pub secret: Option<String>,
    /// Change kinds to send (`added`, `removed`, `moved`, `replaced`, `manual`). Default all.
    #[serde(default)]
    pub kinds: Vec<String>,
    /// Event types to send (`change`, `scan_done`, `scan_failed`, `overdue`,
    /// `edit_dropped`, `audit`, …). Default `change`, `scan_failed`, `overdue`,
    /// `edit_dropped` (a person's edit a scan could not keep).
    #[serde(default)]
    pub events: Vec<String>,
}

impl std::fmt::Debug for WebhookSettings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WebhookSettings")
            .field("url", &super::redacted(&self.url))
            .field("secret", &self.secret.as_ref().map(|_| "<redacted>"))
            .field("kinds", &self.kinds)
            .field("events", &self.events)
            .finish()
    }
}

impl WebhookSettings {
    /// Whether this receiver wants an event of `kind` (with `change`, for `change` events).
    pub fn wants(&self, kind: &str, change: Option<&scan2twin_geom::layout::Change>) -> bool {
        let wanted = if self.events.is_empty() {
            matches!(kind, "change" | "scan_failed" | "overdue" | "edit_dropped")
        } else {
            self.events
                .iter()
                .any(|e| e == kind || (e == "changes" && kind == "change"))
        };
        let kind_ok = match change {
            Some(c) if !self.kinds.is_empty() => {
                let k = serde_json::to_value(c.kind).ok();
                self.kinds
                    .iter()
                    .any(|want| k.as_ref().and_then(|v| v.as_str()) == Some(want))
            }
            _ => true,
        };
        wanted && kind_ok
    }
}
