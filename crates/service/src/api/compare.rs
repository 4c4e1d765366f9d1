//! `GET /api/v1/layout/compare?planned=ID` and `GET /api/v1/layout/compare.svg`:
//! a stored plan ([`super::plans`]) against the current layout, or any
//! version `?at=` (as `GET /layout`) or `?version=N` names — the export
//! crate's [`compare`](scan2twin_export::compare::compare), the very code of
//! `scan2twin compare`, on the library's footprints and the scan's floor.

use std::sync::Arc;

use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::error::{ApiError, ApiResult, QueryArgs};
use super::export::{floor_of, open_library};
use super::layout::resolve;
use super::plans::stored;
use super::site::Site;
use crate::state::Hub;
use scan2twin_export::compare::{self, overlay, CompareInput, Comparison, Report};
use scan2twin_store::PlanInfo;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompareArgs {
    /// The plan's id (`GET /plans`).
    planned: i64,
    /// Which as-is version: a scan id, a version number or an RFC 3339 time.
    at: Option<String>,
    /// Which as-is version by number (the same as `at=N`).
    version: Option<i64>,
}

/// The answer: the report of `scan2twin compare`, with the plan and the
/// layout version it compared.
#[derive(Debug, Serialize, ToSchema)]
pub struct CompareAnswer {
    /// The stored plan.
    pub plan: PlanInfo,
    /// The as-is layout version compared.
    pub version: i64,
    #[serde(flatten)]
    pub report: Report,
}

/// The as-is version `at` or `version` names (not both).
fn which(args: &CompareArgs) -> ApiResult<Option<String>> {
    match (&args.at, args.version) {
        (Some(_), Some(_)) => Err(ApiError::bad_request(
            "at and version both name the as-is layout: give one",
        )),
        (at, None) => Ok(at.clone()),
        (None, Some(v)) => Ok(Some(v.to_string())),
    }
}

/// The comparison the arguments ask for, and the plan and version it is of.
async fn comparison(
    hub: &Arc<Hub>,
    site: &Site,
    args: &CompareArgs,
) -> ApiResult<(PlanInfo, i64, Comparison)> {
    let (info, plan) = stored(hub, site, args.planned).await?;
    let (version, layout) = resolve(hub, site, which(args)?).await?;
    let worker = hub.clone();
    let as_is = match &version.scan {
        Some(scan) => format!("layout version {} (scan {scan})", version.version),
        None => format!("layout version {}", version.version),
    };
    let done = tokio::task::spawn_blocking(move || {
        let library = open_library(&worker);
        let floor = floor_of(&worker, &layout);
        let input = CompareInput {
            library: library.as_ref(),
            floor: floor.as_ref(),
            as_is_file: &as_is,
        };
        let s = &worker.settings;
        compare::compare(&plan, &layout, &input, &s.compare, &s.export)
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))?;
    let comparison = done.map_err(|e| match e {
        scan2twin_export::Error::BadLayout(d) => ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            format!("plan {} ({}): {d}", info.id, info.file_name),
        ),
        other => ApiError::internal(other.to_string()),
    })?;
    Ok((info, version.version, comparison))
}

#[utoipa::path(get, path = "/layout/compare", tag = "plans",
    params(("planned" = i64, Query, example = 1, description = "The plan's id (GET /plans)"),
        ("at" = Option<String>, Query, description = "Which as-is version (as GET /layout); default current"),
        ("version" = Option<i64>, Query, description = "Which as-is version by number (instead of at)")),
    responses((status = 200, description = "Per planned facility: matched, deviates (offset mm, yaw and rotation degrees), missing or other model; then the unplanned; the counts; the KPIs of both and their difference", body = CompareAnswer),
        (status = 400, description = "Unreadable arguments", body = super::openapi::ErrorBody),
        (status = 404, description = "No such plan, or no layout (at that point)", body = super::openapi::ErrorBody)))]
pub async fn report(
    State(hub): State<Arc<Hub>>,
    site: Site,
    QueryArgs(args): QueryArgs<CompareArgs>,
) -> ApiResult<Json<CompareAnswer>> {
    let (plan, version, comparison) = comparison(&hub, &site, &args).await?;
    Ok(Json(CompareAnswer {
        plan,
        version,
        report: comparison.report,
    }))
}

#[utoipa::path(get, path = "/layout/compare.svg", tag = "plans",
    params(("planned" = i64, Query, example = 1, description = "The plan's id (GET /plans)"),
        ("at" = Option<String>, Query, description = "Which as-is version (as GET /layout); default current"),
        ("version" = Option<i64>, Query, description = "Which as-is version by number (instead of at)")),
    responses((status = 200, description = "The overlay: the plan's outlines dashed, the as-is filled, deviations as arrows with labels", body = String, content_type = "image/svg+xml"),
        (status = 400, description = "Unreadable arguments", body = super::openapi::ErrorBody),
        (status = 404, description = "No such plan, or no layout (at that point)", body = super::openapi::ErrorBody)))]
pub async fn svg(
    State(hub): State<Arc<Hub>>,
    site: Site,
    QueryArgs(args): QueryArgs<CompareArgs>,
) -> ApiResult<Response> {
    let (_, _, comparison) = comparison(&hub, &site, &args).await?;
    Ok((
        [(header::CONTENT_TYPE, "image/svg+xml")],
        overlay::svg(&comparison),
    )
        .into_response())
}

#[cfg(test)]
mod tests {
    /// The answers are typed in the document: the report's own fields, the
    /// stored plan's header and planned facilities, not free-form objects.
    #[test]
    fn the_plans_answers_have_typed_schemas() {
        let doc: serde_json::Value = serde_json::to_value(crate::api::openapi()).unwrap();
        let schemas = &doc["components"]["schemas"];
        // A schema's properties, through `allOf` and `$ref` (a flattened struct).
        fn keys(schemas: &serde_json::Value, s: &serde_json::Value, out: &mut Vec<String>) {
            if let Some(name) = s["$ref"].as_str() {
                let name = name.trim_start_matches("#/components/schemas/");
                return keys(schemas, &schemas[name], out);
            }
            out.extend(
                s["properties"]
                    .as_object()
                    .into_iter()
                    .flat_map(|o| o.keys().cloned()),
            );
            for part in s["allOf"].as_array().into_iter().flatten() {
                keys(schemas, part, out);
            }
        }
        let props = |name: &str| -> Vec<String> {
            let mut out = Vec::new();
            keys(schemas, &schemas[name], &mut out);
            out
        };
        let answer = props("CompareAnswer");
        for key in [
            "plan",
            "version",
            "summary",
            "facilities",
            "kpis",
            "tolerance_mm",
        ] {
            assert!(
                answer.contains(&key.to_string()),
                "CompareAnswer lacks {key}: {answer:?}"
            );
        }
        assert!(props("Entry").contains(&"deviation".to_string()));
        assert!(props("Deviation").contains(&"translation_mm".to_string()));
        assert!(props("PlannedFacility").contains(&"world_from_model".to_string()));
        assert!(props("PlanInfo").contains(&"sha256".to_string()));
        let created = &doc["paths"]["/api/v1/plans"]["post"]["responses"]["201"];
        let body = created["content"]["application/json"]["schema"]["$ref"].as_str();
        assert_eq!(body, Some("#/components/schemas/StoredPlan"), "{created}");
    }
}
