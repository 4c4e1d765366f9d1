//! Request time limits. Ordinary calls get `[server] request_timeout_secs` to
//! produce their response, or a 408 `{"error": …}`. The limit covers reading
//! the request body and the handler, not the streaming of a response, so the
//! event stream is never cut. Uploads and exports are exempt (they can take
//! long); an upload is guarded instead by an idle limit while its body streams
//! in (`[server] upload_idle_secs`, in `scans::receive`).

use std::time::Duration;

use axum::extract::{Request, State};
use axum::http::StatusCode;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::ApiError;

/// The middleware: `State` is the limit.
pub async fn timeout(State(limit): State<Duration>, req: Request, next: Next) -> Response {
    let what = format!("{} {}", req.method(), req.uri().path());
    match tokio::time::timeout(limit, next.run(req)).await {
        Ok(response) => response,
        Err(_) => {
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
    }
}

/// A settings value in seconds as a limit (nonsense values fall back to 30 s).
pub fn secs(value: f64) -> Duration {
    if value.is_finite() && value > 0.0 && value < 1e9 {
        Duration::from_secs_f64(value)
    } else {
        Duration::from_secs(30)
    }
}
