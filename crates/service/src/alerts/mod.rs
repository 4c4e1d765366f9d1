//! Change notifications leaving the daemon: what a webhook receiver is
//! ([`WebhookSettings`]), how a body is signed ([`sign`]) and how deliveries
//! are retried ([`DeliveryParams`]). Pure: no state, no tasks.
//!
//! The store's outbox (`store::events`) already holds every event and one
//! delivery row per interested webhook, written in the same transaction as what
//! the event reports. The daemon's sender task (`daemon::webhooks`) drains it:
//! it POSTs each due delivery's exact stored body, signs it, marks it delivered
//! on a 2xx and otherwise schedules the next attempt with exponential backoff.
//! Since the state is in SQLite, a restart resumes where the last run stopped —
//! delivery is at least once, and receivers de-duplicate on `X-Scan2twin-Event`. Live SSE subscribers are served by `api::live` from
//! the hub's broadcast, not from here.

mod params;
mod settings;
pub mod sign;

pub use params::{DeliveryParams, ParamsError};

pub use settings::WebhookSettings;

/// Why the webhook settings cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("[[webhooks]] url = {url:?}: {detail}")]
    BadUrl { url: String, detail: String },
    #[error("[[webhooks]] url = {0:?} is configured twice; give each receiver one table")]
    Duplicate(String),
    #[error("[delivery] {0}")]
    BadParams(#[from] params::ParamsError),
    #[error("cannot build the webhook HTTP client: {0}")]
    Client(String),
}

/// Checks the webhook tables and delivery settings before the daemon starts.
pub fn check(webhooks: &[WebhookSettings], params: &DeliveryParams) -> Result<(), Error> {
    params.check()?;
    let mut seen = std::collections::BTreeSet::new();
    for hook in webhooks {
        let url = reqwest::Url::parse(&hook.url).map_err(|e| Error::BadUrl {
            url: hook.url.clone(),
            detail: e.to_string(),
        })?;
        if !matches!(url.scheme(), "http" | "https") {
            return Err(Error::BadUrl {
                url: hook.url.clone(),
                detail: "only http:// and https:// receivers are supported".into(),
            });
        }
        if !seen.insert(hook.url.as_str()) {
            return Err(Error::Duplicate(hook.url.clone()));
        }
    }
    Ok(())
}

/// A webhook URL fit for a log line: no user info, no query (either may hold a key).
pub fn redacted(url: &str) -> String {
    match reqwest::Url::parse(url) {
        Ok(mut u) => {
            let _ = u.set_username("");
            let _ = u.set_password(None);
            u.set_query(None);
            u.to_string()
        }
        Err(_) => "<invalid url>".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hook(url: &str) -> WebhookSettings {
        WebhookSettings {
            url: url.into(),
            secret: None,
            kinds: vec![],
            events: vec![],
        }
    }

    #[test]
    fn bad_and_duplicate_urls_are_refused_before_start() {
        let p = DeliveryParams::default();
        assert!(check(
            &[hook("http://127.0.0.1:9/a"), hook("https://x.invalid/b")],
            &p
        )
        .is_ok());
        let err = check(&[hook("ftp://x/y")], &p).unwrap_err().to_string();
        assert!(err.contains("ftp://x/y"), "{err}");
        assert!(check(&[hook("not a url")], &p).is_err());
        let err = check(&[hook("http://a/x"), hook("http://a/x")], &p)
            .unwrap_err()
            .to_string();
        assert!(err.contains("twice"), "{err}");
    }

    #[test]
    fn log_lines_never_show_url_credentials_or_queries() {
        let r = redacted("https://user:pw@hooks.example/in?key=s3cret");
        assert_eq!(r, "https://hooks.example/in");
    }
}
