//! `GET /api/v1/openapi.json`: the API's OpenAPI 3.1 document.
//!
//! It is not written by hand: every route is registered through utoipa-axum's
//! `routes!` (see [`super::router`]), which takes the method and path from the
//! handler's `#[utoipa::path]` attribute and adds both the axum route and the
//! document's operation. A route cannot be served without being documented,
//! nor documented without being served; the tests check that no route slips
//! past `routes!` and that the document lists the contract's endpoints.

use std::sync::Arc;

use axum::http::header;
use axum::response::IntoResponse;
use axum::Extension;
use serde::Serialize;
use utoipa::openapi::security::{Http, HttpAuthScheme, SecurityScheme};
use utoipa::{Modify, OpenApi, ToSchema};

/// The body of every error response.
#[derive(Debug, Serialize, ToSchema)]
pub struct ErrorBody {
    /// What went wrong, naming the offending input.
    pub error: String,
}

/// The body of a 412: the edit's `If-Match` names an older version than the
/// layout's; `current` is the newest, whose `ETag` the answer carries too.
#[derive(Debug, Serialize, ToSchema)]
pub struct StaleBody {
    /// What was stale, naming the version the edit was made on and the current one.
    pub error: String,
    /// The layout's current version.
    pub current: super::schemas::records::VersionInfo,
}

/// One event as SSE `data:` and webhook body carry it (DESIGN.md).
#[derive(Debug, Serialize, ToSchema)]
pub struct EventBody {
    /// Stable id (`E-…`); receivers de-duplicate on it.
    pub event_id: String,
    /// `scan_queued`, `scan_started`, `scan_done`, `scan_failed`, `change`,
    /// `overdue`, `model_imported`, `model_failed` or `audit`.
    #[serde(rename = "type")]
    pub kind: String,
    /// RFC 3339.
    pub time: String,
    /// The site it belongs to (`default` without `[[sites]]`).
    pub site: String,
    /// The scan (`S-…`) the event is about.
    pub scan: Option<String>,
    /// For `change`: the diff change (kind, facility, model, before/after poses).
    pub change: Option<super::schemas::layout::Change>,
    /// For `model_imported` and `model_failed`: the model (or the file that failed).
    pub model: Option<ModelEvent>,
    /// For `audit`: the audit entry.
    pub audit: Option<scan2twin_store::AuditEntry>,
}

/// The `model` of a `model_imported` or `model_failed` event.
#[derive(Debug, Serialize, ToSchema)]
pub struct ModelEvent {
    /// The file as it arrived in the models inbox.
    pub file: String,
    /// Imported: the catalogue id, name, version and import status.
    pub id: Option<i64>,
    pub name: Option<String>,
    pub version: Option<u32>,
    /// `imported`, `already_present`, `new_version` or `replaced`.
    pub status: Option<String>,
    /// The model a new version retired, or a replacement removed.
    pub previous: Option<String>,
    /// Failed: why.
    pub error: Option<String>,
}

/// An OpenAPI 3.1 document (this one).
#[derive(Debug, Serialize, ToSchema)]
pub struct OpenApiDocument {
    /// `3.1.0`.
    pub openapi: String,
    pub info: serde_json::Map<String, serde_json::Value>,
    pub paths: serde_json::Map<String, serde_json::Value>,
    pub components: Option<serde_json::Map<String, serde_json::Value>>,
}

/// The document's fixed parts; paths are added by the router.
#[derive(OpenApi)]
#[openapi(
    info(
        title = "scan2twin",
        description = "Keeps a factory's as-is layout current from laser scans. With tokens configured every call carries `Authorization: Bearer <token>` of a role: viewer (reads when `public_reads = false`, the event stream, the filter), editor (facility edits, scanned models, uploads, model attributes), admin (removals); 401 without a known token, 403 with a role too low. Layout versions have an ETag (\"v12\"); edits take If-Match and answer 412 with the current version (`{\"error\", \"current\"}`) when it is stale. Every answer carries `X-Request-Id`: the caller's, else a new one; the daemon's log lines of the request name it. Sites: every route below is also served as `/api/v1/sites/{site}/…` for that site (an unknown site is a 404 naming it); the unprefixed routes address the default site; `GET /api/v1/sites` lists them.",
    ),
    components(schemas(ErrorBody, StaleBody, EventBody, scan2twin_export::Format, super::schemas::records::ModelFormat)),
    modifiers(&BearerAuth),
    tags(
        (name = "live", description = "Health, events, metrics"),
        (name = "scans", description = "Scans and their queue"),
        (name = "models", description = "The model library"),
        (name = "layout", description = "Layout, facilities, history, changes"),
        (name = "plans", description = "Planned layouts and the as-is layout against them"),
        (name = "workbench", description = "The planner's workbench: regions drawn by hand, re-registration on demand, deviation maps, the plan's geometry"),
        (name = "sites", description = "The sites (plants, halls) the daemon keeps; every route is also served as /api/v1/sites/{site}/… for one site, the unprefixed routes address the default site"),
    )
)]
pub struct ApiDoc;

struct BearerAuth;

impl Modify for BearerAuth {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(Http::new(HttpAuthScheme::Bearer)),
        );
    }
}

/// The rendered document, shared by the handler.
#[derive(Clone)]
pub struct Document(pub Arc<String>);

#[utoipa::path(get, path = "/openapi.json", tag = "live",
    responses((status = 200, description = "This document", content_type = "application/json", body = OpenApiDocument)))]
pub async fn document(Extension(doc): Extension<Document>) -> impl IntoResponse {
    (
        [(header::CONTENT_TYPE, "application/json")],
        doc.0.as_str().to_owned(),
    )
}

#[cfg(test)]
mod tests {
    /// Every endpoint of DESIGN.md's HTTP API that this daemon serves.
    const CONTRACT: &[(&str, &str)] = &[
        ("get", "/api/v1/health"),
        ("get", "/api/v1/models"),
        ("post", "/api/v1/models"),
        ("post", "/api/v1/models/filter"),
        ("get", "/api/v1/scans"),
        ("post", "/api/v1/scans"),
        ("get", "/api/v1/scans/{id}"),
        ("get", "/api/v1/layout"),
        ("get", "/api/v1/layout/export"),
        ("get", "/api/v1/layout/kpis"),
        ("get", "/api/v1/facilities"),
        ("put", "/api/v1/facilities/{id}"),
        ("get", "/api/v1/facilities/{id}/history"),
        ("get", "/api/v1/changes"),
        ("get", "/api/v1/events"),
        ("get", "/api/v1/metrics"),
        ("get", "/metrics"),
        ("get", "/livez"),
        ("get", "/readyz"),
        ("get", "/api/v1/openapi.json"),
        ("get", "/api/v1/audit"),
        ("post", "/api/v1/facilities/{id}/scanned-model"),
        ("post", "/api/v1/plans"),
        ("get", "/api/v1/plans"),
        ("get", "/api/v1/plans/{id}"),
        ("delete", "/api/v1/plans/{id}"),
        ("get", "/api/v1/layout/compare"),
        ("get", "/api/v1/layout/compare.svg"),
        ("post", "/api/v1/regions"),
        ("post", "/api/v1/facilities/{id}/register"),
    ];

    #[test]
    fn the_document_lists_the_contracts_endpoints() {
        let doc: serde_json::Value = serde_json::to_value(crate::api::openapi()).unwrap();
        for (method, path) in CONTRACT {
            assert!(
                doc["paths"][path][method].is_object(),
                "{method} {path} missing from the document"
            );
        }
        assert_eq!(
            doc["components"]["securitySchemes"]["bearer"]["scheme"],
            "bearer"
        );
        // Issue 31: edits take If-Match and may answer 403, 409 and 412.
        let put = &doc["paths"]["/api/v1/facilities/{id}"]["put"];
        let params = put["parameters"].as_array().cloned().unwrap_or_default();
        assert!(
            params
                .iter()
                .any(|p| p["name"] == "If-Match" && p["in"] == "header"),
            "{put}"
        );
        for status in ["401", "403", "409", "412"] {
            assert!(
                put["responses"][status].is_object(),
                "PUT /facilities/{{id}} lacks {status}"
            );
        }
    }

    #[test]
    fn no_route_bypasses_the_document() {
        // Routes added with plain `.route(…)` would be served but undocumented.
        // Only the dashboard page at `/` (HTML, outside `/api/v1`) may be one.
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/api");
        let mut files: Vec<std::path::PathBuf> = Vec::new();
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                files.extend(std::fs::read_dir(&path).unwrap().map(|e| e.unwrap().path()));
            } else {
                files.push(path);
            }
        }
        for path in files {
            let text = std::fs::read_to_string(&path).unwrap();
            let plain = text.matches(concat!(".route", "(\"")).count();
            let page = text.matches(concat!(".route", "(\"/\", ")).count();
            assert_eq!(
                plain,
                page,
                "{}: register API routes with utoipa_axum::routes!, not .route",
                path.display()
            );
            assert!(
                !text.contains(concat!(".route", "_service(")),
                "{}: .route_service bypasses the document",
                path.display()
            );
        }
    }
}
