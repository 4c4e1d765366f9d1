//! Request time limits. Ordinary calls get `[server] request_timeout_secs` to
//! produce their response, or a 408 `{"error": …}`. The limit covers reading
//! the request body and the handler, not the streaming of a response, so the
//! event stream is never cut. Uploads and exports are exempt (they can take
//! long); an upload is guarded instead by an idle limit while its body streams
//! in (`[server] upload_idle_secs`, in `scans::receive`).
//!
//! The timer is `tower-http`'s [`TimeoutLayer`]; its bare 408 gets our JSON
//! error body (every error of the API has one) from [`explain_timeout`].

use std::time::Duration;

use axum::extract::State;
use axum::http::{Method, StatusCode, Uri};
use axum::response::{IntoResponse, Response};
use tower_http::timeout::TimeoutLayer;

use super::ApiError;

/// The timer: a request not answered within `limit` gets a bare 408.
pub fn timeout(limit: Duration) -> TimeoutLayer {
    TimeoutLayer::with_status_code(StatusCode::REQUEST_TIMEOUT, limit)
}

/// Gives the timer's bare 408 the API's `{"error": …}` body, and logs it. Only
/// the timer answers 408 on these routes (an upload's idle limit is elsewhere).
pub async fn explain_timeout(
    State(limit): State<Duration>,
    method: Method,
    uri: Uri,
    response: Response,
) -> Response {
    if response.status() != StatusCode::REQUEST_TIMEOUT {
        return response;
    }
    let what = format!("{method} {}", uri.path());
    tracing::warn!(request = %what, limit_secs = limit.as_secs_f64(), "request timed out");
    ApiError::new(
        StatusCode::REQUEST_TIMEOUT,
        format!(
            "{what} took longer than {:.0} s ([server] request_timeout_secs)",
            limit.as_secs_f64()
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
