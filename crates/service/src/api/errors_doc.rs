//! The errors every operation can answer, added to the OpenAPI document from
//! what the router does rather than by hand on each route: a request the
//! extractors cannot read (400; a JSON body too large, 413, or not JSON, 415),
//! a missing or too weak token ([`super::auth::needed`]: 401, 403), an id that
//! names nothing (404), the time limits ([`super::limits`]: 408) and a failure
//! of ours (500). Each is `{"error": …}` ([`super::openapi::ErrorBody`]). A
//! route's own description of one of these statuses is kept.

use axum::http::Method;
use utoipa::openapi::path::{Operation, ParameterIn};
use utoipa::openapi::{ContentBuilder, OpenApi, Ref, RefOr, Response, ResponseBuilder};

use super::auth::needed;
use crate::config::Role;

/// Routes no request time limit cuts: the stream and the long renders
/// without one of their own (`routes` in `super`).
const UNTIMED: [&str; 3] = [
    "/api/v1/events",
    "/api/v1/models/{id}/file",
    "/api/v1/facilities/{id}/scanned-model",
];

/// Adds the errors each operation of `doc` can answer.
pub fn document(doc: &mut OpenApi) {
    for (path, item) in doc.paths.paths.iter_mut() {
        let ops = [
            (Method::GET, item.get.as_mut()),
            (Method::POST, item.post.as_mut()),
            (Method::PUT, item.put.as_mut()),
            (Method::DELETE, item.delete.as_mut()),
        ];
        for (method, op) in ops {
            if let Some(op) = op {
                for (status, why) in errors_of(path, &method, op) {
                    add(op, status, why);
                }
            }
        }
    }
}

/// The statuses (and why) `method path` can answer besides its own.
fn errors_of(path: &str, method: &Method, op: &Operation) -> Vec<(&'static str, &'static str)> {
    let mut out = Vec::new();
    let params = op.parameters.as_deref().unwrap_or_default();
    let json_body = op
        .request_body
        .as_ref()
        .is_some_and(|b| matches!(b, RefOr::T(b) if b.content.contains_key("application/json")));
    if !params.is_empty() || op.request_body.is_some() {
        out.push(("400", "The path, query, headers or body cannot be read as this operation takes them; the message names what"));
    }
    if json_body {
        out.push(("413", "The JSON body is larger than 1 MiB"));
        out.push(("415", "The body is not `application/json`"));
    }
    if let Some(role) = needed(method, path, false) {
        out.push(("401", "Tokens are configured and none (known) was sent (for reads only when `public_reads = false`, except the exports, the stream and the filter)"));
        if role > Role::Viewer {
            out.push(("403", "The token's role is too low for this call"));
        }
    }
    let in_path = params
        .iter()
        .any(|p| matches!(p, RefOr::T(p) if matches!(p.parameter_in, ParameterIn::Path)));
    if in_path {
        out.push(("404", "Nothing has this id"));
    }
    if path.starts_with("/api/v1/") {
        if !UNTIMED.contains(&path) {
            out.push(("408", "The request took longer than its limit (`[server] request_timeout_secs`, `export_timeout_secs` for the exports, `upload_idle_secs` for a stalled upload)"));
        }
        out.push((
            "500",
            "A failure of the daemon's (the store, a file); the message says what",
        ));
    }
    out
}

/// `status` with an `{"error": …}` body, unless the operation documents it already.
fn add(op: &mut Operation, status: &str, why: &str) {
    if op.responses.responses.contains_key(status) {
        return;
    }
    op.responses
        .responses
        .insert(status.to_string(), RefOr::T(error_response(why)));
}

/// An answer described by `why` whose body is `{"error": …}` ([`super::openapi::ErrorBody`]).
pub(super) fn error_response(why: &str) -> Response {
    let body = ContentBuilder::new()
        .schema(Some(RefOr::Ref(Ref::from_schema_name("ErrorBody"))))
        .build();
    ResponseBuilder::new()
        .description(why)
        .content("application/json", body)
        .build()
}

#[cfg(test)]
mod tests {
    /// Every 4xx and 5xx of every operation has an `{"error": …}` body.
    #[test]
    fn every_error_is_documented_with_its_body() {
        let doc = serde_json::to_value(crate::api::openapi()).unwrap();
        let upload = &doc["paths"]["/api/v1/models/filter"]["post"]["responses"];
        for status in ["400", "401", "408", "413", "415", "500"] {
            assert!(
                upload[status].is_object(),
                "filter lacks {status}: {upload}"
            );
        }
        let one = &doc["paths"]["/api/v1/scans/{id}"]["get"]["responses"];
        for status in ["400", "401", "404"] {
            assert!(one[status].is_object(), "GET /scans/{{id}} lacks {status}");
        }
        for (path, item) in doc["paths"].as_object().unwrap() {
            for (method, op) in item.as_object().unwrap() {
                for (status, r) in op["responses"].as_object().unwrap() {
                    if status.starts_with(['2', '3']) || path == "/readyz" {
                        continue;
                    }
                    let schema = &r["content"]["application/json"]["schema"]["$ref"];
                    // A 412 is an error body with the current version besides.
                    let body = if status == "412" {
                        "StaleBody"
                    } else {
                        "ErrorBody"
                    };
                    assert_eq!(
                        *schema,
                        format!("#/components/schemas/{body}"),
                        "{method} {path} {status}"
                    );
                }
            }
        }
    }
}
