//! `GET /metrics` at the root, where Prometheus looks (the old
//! `/api/v1/metrics` stays, the same text: `live::metrics`), and the
//! middleware that counts every routed request by its route template, method
//! and status with its latency (`state::http_metrics`).

use std::sync::Arc;
use std::time::Instant;

use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::error::ApiResult;
use crate::state::Hub;

#[utoipa::path(get, path = "/metrics", tag = "live",
    responses((status = 200, description = "Prometheus text format 0.0.4: scans, queue, stages, facilities, webhook outbox, HTTP requests, process, disk and store sizes, build info", content_type = "text/plain", body = String)))]
pub async fn metrics(State(hub): State<Arc<Hub>>) -> ApiResult<impl IntoResponse> {
    super::live::metrics(State(hub)).await
}

/// Records the request once it is answered (only routed requests: their
/// route template is a small label set).
pub async fn record(State(hub): State<Arc<Hub>>, req: Request, next: Next) -> Response {
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "unmatched".to_string(), |p| p.as_str().to_string());
    let method = req.method().as_str().to_string();
    let start = Instant::now();
    let response = next.run(req).await;
    let secs = start.elapsed().as_secs_f64();
    hub.metrics
        .http
        .observe(&route, &method, response.status().as_u16(), secs);
    response
}
