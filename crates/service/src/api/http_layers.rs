//! The HTTP layers around the whole router, all tower-http: a request id
//! (`X-Request-Id`, the caller's or a new one, echoed in the answer), a
//! tracing span per request carrying it (so every log line of the request
//! names it) and one access-log line per answer, CORS for the origins of
//! `[server] cors_origins` (off when it is empty), and gzip for callers that
//! accept it (the event stream and images stay as they are). [`document`]
//! adds the request id to every answer of the OpenAPI document.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use axum::extract::Request;
use axum::http::{header, HeaderName, HeaderValue, Method};
use axum::Router;
use tower_http::compression::CompressionLayer;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::request_id::{
    MakeRequestId, PropagateRequestIdLayer, RequestId, SetRequestIdLayer,
};
use tower_http::trace::{DefaultOnFailure, DefaultOnResponse, TraceLayer};
use tracing::Level;
use utoipa::openapi::header::HeaderBuilder;
use utoipa::openapi::{Object, OpenApi, Ref, RefOr, Type};

use crate::config::ServerSettings;

/// The request id's header.
pub const REQUEST_ID: HeaderName = HeaderName::from_static("x-request-id");

/// How long a browser may keep a CORS preflight's answer.
const PREFLIGHT_MAX_AGE: Duration = Duration::from_secs(600);

/// `router` inside the layers (the outermost runs first: the id, the span, then CORS and gzip).
pub fn wrap(router: Router, server: &ServerSettings) -> Router {
    let mut router = router.layer(CompressionLayer::new().gzip(true));
    if let Some(cors) = cors(&server.cors_origins) {
        router = router.layer(cors);
    }
    let trace = TraceLayer::new_for_http()
        .make_span_with(span)
        .on_request(())
        .on_response(DefaultOnResponse::new().level(Level::INFO))
        .on_failure(DefaultOnFailure::new().level(Level::WARN));
    router
        .layer(PropagateRequestIdLayer::new(REQUEST_ID))
        .layer(trace)
        .layer(SetRequestIdLayer::new(REQUEST_ID, NewId))
}

/// The request's span: its id, method and path (never the query: it may name files).
fn span(req: &Request) -> tracing::Span {
    let id = req
        .headers()
        .get(&REQUEST_ID)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("-");
    tracing::info_span!("request", id = %id, method = %req.method(), path = %req.uri().path())
}

/// CORS for `origins`; `None` when there are none.
fn cors(origins: &[String]) -> Option<CorsLayer> {
    if origins.is_empty() {
        return None;
    }
    let allow = if origins.iter().any(|o| o == "*") {
        AllowOrigin::any()
    } else {
        AllowOrigin::list(origins.iter().filter_map(|o| HeaderValue::from_str(o).ok()))
    };
    Some(
        CorsLayer::new()
            .allow_origin(allow)
            .allow_methods([Method::GET, Method::POST, Method::PUT, Method::DELETE])
            .allow_headers([
                header::AUTHORIZATION,
                header::CONTENT_TYPE,
                header::IF_MATCH,
                HeaderName::from_static("last-event-id"),
                REQUEST_ID,
            ])
            .expose_headers([header::ETAG, header::LINK, header::RETRY_AFTER, REQUEST_ID])
            .max_age(PREFLIGHT_MAX_AGE),
    )
}

/// Documents the request id on every answer of `doc`: one `X-Request-Id`
/// header among the components, referred to by each response (all of them
/// pass [`wrap`]'s layers).
pub fn document(doc: &mut OpenApi) {
    const NAME: &str = "X-Request-Id";
    let id = HeaderBuilder::new()
        .schema(Some(Object::with_type(Type::String)))
        .description(Some(
            "The request's id: the caller's `X-Request-Id`, else a new one (`<start>-<n>`); every log line of the request names it",
        ))
        .build();
    doc.components
        .get_or_insert_with(Default::default)
        .headers
        .insert(NAME.to_string(), RefOr::T(id));
    for item in doc.paths.paths.values_mut() {
        let ops = [
            &mut item.get,
            &mut item.post,
            &mut item.put,
            &mut item.delete,
        ];
        for op in ops.into_iter().flatten() {
            for response in op.responses.responses.values_mut() {
                if let RefOr::T(response) = response {
                    let to = Ref::new(format!("#/components/headers/{NAME}"));
                    response.headers.insert(NAME.to_string(), RefOr::Ref(to));
                }
            }
        }
    }
}

/// New request ids: the daemon's start (ms, hex) and a counter, unique per
/// daemon and sortable in its logs.
#[derive(Clone)]
struct NewId;

static NEXT: AtomicU64 = AtomicU64::new(1);

impl MakeRequestId for NewId {
    fn make_request_id<B>(&mut self, _: &axum::http::Request<B>) -> Option<RequestId> {
        let start = START.get_or_init(|| {
            SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map_or(0, |d| d.as_millis() as u64)
        });
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        HeaderValue::from_str(&format!("{start:x}-{n:06}"))
            .ok()
            .map(RequestId::new)
    }
}

static START: std::sync::OnceLock<u64> = std::sync::OnceLock::new();
