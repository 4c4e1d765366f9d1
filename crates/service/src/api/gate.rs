//! The uploads' gate (`POST /scans`, `POST /models`): while the daemon is
//! still recovering from its last stop an upload waits (recovery decides what
//! half-received scans become; an upload arriving then must not be one of
//! them), and gets 503 with `Retry-After` if that takes over a minute; below `[server] min_free_disk_gb` it gets 507
//! naming the free space and the setting, before a byte of the body is read.
//! Both statuses are added to the uploads' operations in the OpenAPI document.

use std::sync::Arc;
use std::time::Duration;

use axum::extract::{Request, State};
use axum::http::{header, Method, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use utoipa::openapi::{OpenApi, RefOr};

use super::error::ApiError;
use crate::state::readiness::Phase;
use crate::state::Hub;

/// The upload routes the gate stands before.
const UPLOADS: [&str; 2] = ["/api/v1/scans", "/api/v1/models"];

/// How long an upload waits for the recovery to finish before it is refused.
const RECOVERY_WAIT: Duration = Duration::from_secs(60);
/// Seconds a client refused during recovery is told to wait.
const RETRY_AFTER_SECS: &str = "5";

/// The middleware: passes everything but an upload, and an upload when the
/// daemon has recovered and the disk has room.
pub async fn uploads(State(hub): State<Arc<Hub>>, req: Request, next: Next) -> Response {
    if req.method() != Method::POST || !UPLOADS.contains(&req.uri().path()) {
        return next.run(req).await;
    }
    let call = format!("{} {}", req.method(), req.uri().path());
    if !hub.readiness.wait_for(Phase::Warming, RECOVERY_WAIT).await {
        return ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            format!("{call}: the daemon is {}", Phase::Recovering.describe()),
        )
        .with_header(header::RETRY_AFTER, RETRY_AFTER_SECS)
        .into_response();
    }
    let disk = hub
        .disk
        .check(&hub.dirs.data, hub.settings.server.min_free_disk_gb);
    if !disk.admits() {
        return ApiError::new(
            StatusCode::INSUFFICIENT_STORAGE,
            format!("{call}: the disk is low: {}", disk.describe()),
        )
        .into_response();
    }
    next.run(req).await
}

/// Adds the gate's answers to the upload operations of `doc`.
pub fn document(doc: &mut OpenApi) {
    for path in UPLOADS {
        let Some(op) = doc
            .paths
            .paths
            .get_mut(path)
            .and_then(|item| item.post.as_mut())
        else {
            continue;
        };
        for (status, why) in [
            (
                "503",
                "The daemon is still recovering from its last stop; try again after `Retry-After`",
            ),
            (
                "507",
                "Less free disk than `[server] min_free_disk_gb`; nothing was stored",
            ),
        ] {
            let response = super::errors_doc::error_response(why);
            op.responses
                .responses
                .insert(status.to_string(), RefOr::T(response));
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_uploads_document_the_gates_answers() {
        let doc = serde_json::to_value(crate::api::openapi()).unwrap();
        for path in super::UPLOADS {
            let responses = &doc["paths"][path]["post"]["responses"];
            for status in ["503", "507"] {
                assert!(
                    responses[status]["content"]["application/json"].is_object(),
                    "POST {path} lacks {status}: {responses}"
                );
            }
        }
    }
}
