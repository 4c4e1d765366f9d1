//! The HTTP API under `/api/v1` (DESIGN.md), one file per group of routes.
//!
//! Reads go to the store on blocking threads; mutating calls need
//! `Authorization: Bearer <token>` when `[server] token` is set; JSON bodies are
//! limited to 1 MiB, uploads to `[server] max_upload_mb`. Every error, including
//! unknown routes and wrong methods, is `{"error": "…"}` with its status.

mod dashboard;
mod edit;
mod error;
mod export;
mod layout;
mod live;
mod models;
mod scans;

use std::sync::Arc;

use axum::extract::{DefaultBodyLimit, Request, State};
use axum::http::{header, Method, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post, put};
use axum::Router;
use subtle::ConstantTimeEq;

pub use error::ApiError;

use crate::daemon::hub::Hub;

/// Largest JSON body, bytes.
const MAX_JSON_BYTES: usize = 1 << 20;

/// The whole API on `hub`.
pub fn router(hub: Arc<Hub>) -> Router {
    let uploads = Router::new()
        .route("/scans", post(scans::upload))
        .route("/models", post(models::upload))
        .layer(DefaultBodyLimit::disable());
    let api = Router::new()
        .route("/health", get(live::health))
        .route("/models", get(models::list))
        .route("/models/filter", post(models::filter))
        .route("/scans", get(scans::list))
        .route("/scans/{id}", get(scans::one))
        .route("/layout", get(layout::layout))
        .route("/layout/versions", get(layout::versions))
        .route("/layout/export", get(export::export))
        .route("/layout/kpis", get(export::kpis))
        .route("/facilities", get(layout::facilities))
        .route("/facilities/{id}", put(edit::put))
        .route("/facilities/{id}/history", get(layout::history))
        .route("/changes", get(layout::changes))
        .route("/events", get(live::events))
        .route("/metrics", get(live::metrics))
        .layer(DefaultBodyLimit::max(MAX_JSON_BYTES))
        .merge(uploads)
        .method_not_allowed_fallback(method_not_allowed)
        .fallback(not_found);
    Router::new()
        .route("/", get(dashboard::page))
        .nest("/api/v1", api)
        .fallback(not_found)
        .layer(middleware::from_fn_with_state(hub.clone(), authorise))
        .with_state(hub)
}

async fn not_found(req: Request) -> ApiError {
    ApiError::not_found(format!("no route {} {}", req.method(), req.uri().path()))
}

async fn method_not_allowed(req: Request) -> ApiError {
    ApiError::new(
        StatusCode::METHOD_NOT_ALLOWED,
        format!("{} is not allowed on {}", req.method(), req.uri().path()),
    )
}

/// Mutating calls carry the configured bearer token (compared in constant time).
async fn authorise(State(hub): State<Arc<Hub>>, req: Request, next: Next) -> Response {
    let reading = matches!(*req.method(), Method::GET | Method::HEAD | Method::OPTIONS);
    if let (false, Some(token)) = (reading, hub.settings.server.token.as_deref()) {
        let given = req
            .headers()
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "))
            .unwrap_or("");
        if !bool::from(given.as_bytes().ct_eq(token.as_bytes())) {
            return ApiError::new(
                StatusCode::UNAUTHORIZED,
                "this call changes the twin: send Authorization: Bearer <token>",
            )
            .into_response();
        }
    }
    next.run(req).await
}
