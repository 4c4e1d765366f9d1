//! Request time limits. Ordinary calls get `[server] request_timeout_secs` to
//! produce their response, or a 408 `{"error": …}`; the renders (exports,
//! KPIs, comparisons) get their own, longer `[server] export_timeout_secs`.
//! The limit covers reading the request body and the handler, not the
//! streaming of a response, so the event stream is never cut. Uploads are
//! exempt (they can take long); an upload is guarded instead by an idle limit
//! while its body streams in (`[server] upload_idle_secs`, in `scans::receive`).
//!
//! The timer is `tower-http`'s [`TimeoutLayer`]; its bare 408 gets our JSON
//! error body (every error of the API has one) from [`explain_timeout`].

use std::time::Duration;

use axum::extract::State;
use axum::http::{Method, StatusCode, Uri};
use axum::response::{IntoResponse, Response};
use tower_http::timeout::TimeoutLayer;

use super::ApiError;
use crate::config::ServerSettings;

/// A time limit and the setting that gives it (named in the 408).
#[derive(Debug, Clone, Copy)]
pub struct Limit {
    pub after: Duration,
    pub setting: &'static str,
}

impl Limit {
    /// Ordinary calls: `[server] request_timeout_secs`.
    pub fn requests(server: &ServerSettings) -> Limit {
        Limit {
            after: secs(server.request_timeout_secs),
            setting: "request_timeout_secs",
        }
    }

    /// The renders: `[server] export_timeout_secs`.
    pub fn exports(server: &ServerSettings) -> Limit {
        Limit {
            after: secs(server.export_timeout_secs),
            setting: "export_timeout_secs",
        }
    }
}

/// `routes` cut at `limit`, their 408 explained.
pub fn limited<S: Clone + Send + Sync + 'static>(
    routes: utoipa_axum::router::OpenApiRouter<S>,
    limit: Limit,
) -> utoipa_axum::router::OpenApiRouter<S> {
    routes
        .layer(timeout(limit.after))
        .layer(axum::middleware::map_response_with_state(
            limit,
            explain_timeout,
        ))
}

/// The timer: a request not answered within `limit` gets a bare 408.
pub fn timeout(limit: Duration) -> TimeoutLayer {
    TimeoutLayer::with_status_code(StatusCode::REQUEST_TIMEOUT, limit)
}

/// Gives the timer's bare 408 the API's `{"error": …}` body, and logs it. Only
/// the timer answers 408 on these routes (an upload's idle limit is elsewhere).
pub async fn explain_timeout(
    State(limit): State<Limit>,
    method: Method,
    uri: Uri,
    response: Response,
) -> Response {
    if response.status() != StatusCode::REQUEST_TIMEOUT {
        return response;
    }
    let what = format!("{method} {}", uri.path());
    let secs = limit.after.as_secs_f64();
    tracing::warn!(request = %what, limit_secs = secs, "request timed out");
    ApiError::new(
        StatusCode::REQUEST_TIMEOUT,
        format!(
            "{what} took longer than {secs:.0} s ([server] {})",
            limit.setting
        ),
    )
    .into_response()
}

/// A settings value in seconds as a limit (nonsense values fall back to 30 s).
pub fn secs(value: f64) -> Duration {
    if value.is_finite() && value > 0.0 && value < 1e9 {
        Duration::from_secs_f64(value)
    } else {
        Duration::from_secs(30)
    }
}
