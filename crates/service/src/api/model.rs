//! `/api/v1/models/{id}`: one library model — read it, set its planner
//! attributes, download its file (original, or converted to STL/GLB in metres
//! with z or y up), its thumbnail, and remove it. `{id}` is the catalogue id or
//! the model's name. Removing a model the current layout places is refused
//! (409, the facilities named); one only past layouts name is retired.

use std::collections::BTreeMap;
use std::sync::Arc;

use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Deserialize;
use utoipa::ToSchema;

use super::auth::Caller;
use super::error::{ApiError, ApiResult, JsonBody, PathArg, QueryArgs};
use super::models::with_library;
use super::site::Site;
use crate::state::Hub;
use scan2twin_geom::units::UpAxis;
use scan2twin_library::convert::{convert, OutFormat};
use scan2twin_library::{Library, ModelKey, ModelRecord, Removal};

/// A model by id (all digits) or name.
fn key(id: &str) -> ModelKey<'_> {
    match id.parse::<i64>() {
        Ok(n) if id.chars().all(|c| c.is_ascii_digit()) => ModelKey::Id(n),
        _ => ModelKey::Name(id),
    }
}

fn get(lib: &Library, id: &str) -> scan2twin_library::Result<ModelRecord> {
    lib.get(key(id))
}

#[utoipa::path(get, path = "/models/{id}", tag = "models",
    params(("id" = String, Path, example = "1", description = "Catalogue id or model name")),
    responses((status = 200, description = "The model with its metadata and attributes", body = super::schemas::records::ModelRecord),
        (status = 404, description = "No such model", body = super::openapi::ErrorBody)))]
pub async fn one(
    State(hub): State<Arc<Hub>>,
    PathArg(id): PathArg<String>,
) -> ApiResult<Json<ModelRecord>> {
    Ok(Json(
        with_library(&hub, false, move |lib| get(lib, &id)).await?,
    ))
}

/// The body of `PUT /models/{id}`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelEdit {
    /// Attributes to set; `null` or `""` removes one.
    #[serde(default)]
    attributes: BTreeMap<String, Option<String>>,
}

#[utoipa::path(put, path = "/models/{id}", tag = "models",
    params(("id" = String, Path, example = "1", description = "Catalogue id or model name")),
    request_body(content = ModelEdit, description = "{\"attributes\": {\"type\": \"conveyor\", \"layer\": \"Logistics\", \"old_key\": null}}"),
    responses((status = 200, description = "The updated model", body = super::schemas::records::ModelRecord),
        (status = 400, description = "Malformed attributes", body = super::openapi::ErrorBody),
        (status = 401, description = "Token missing or unknown", body = super::openapi::ErrorBody),
        (status = 403, description = "The token's role is too low (editor; admin for a removal)", body = super::openapi::ErrorBody),
        (status = 404, description = "No such model", body = super::openapi::ErrorBody)),
    security((), ("bearer" = [])))]
pub async fn put(
    State(hub): State<Arc<Hub>>,
    site: Site,
    caller: Caller,
    PathArg(id): PathArg<String>,
    JsonBody(edit): JsonBody<ModelEdit>,
) -> ApiResult<Json<ModelRecord>> {
    if edit.attributes.is_empty() {
        return Err(ApiError::bad_request(
            "nothing to change: send {\"attributes\": {\"key\": \"value\", …}}",
        ));
    }
    let detail = serde_json::json!({"attributes": edit.attributes});
    let record = with_library(&hub, false, move |lib| {
        let name = get(lib, &id)?.name;
        lib.set_attributes(name.as_str(), &edit.attributes)
    })
    .await?;
    let name = record.name.clone();
    hub.audit(site.id(), caller.by(), "model_attributes", name, detail)
        .await;
    Ok(Json(record))
}

#[utoipa::path(delete, path = "/models/{id}", tag = "models",
    params(("id" = String, Path, example = "1", description = "Catalogue id or model name")),
    responses((status = 200, description = "Removed, or retired (kept for past layouts)", body = super::schemas::records::Removal),
        (status = 401, description = "Token missing or unknown", body = super::openapi::ErrorBody),
        (status = 403, description = "The token's role is too low (editor; admin for a removal)", body = super::openapi::ErrorBody),
        (status = 404, description = "No such model", body = super::openapi::ErrorBody),
        (status = 409, description = "The current layout places it (facilities named)", body = super::openapi::ErrorBody)),
    security((), ("bearer" = [])))]
pub async fn delete(
    State(hub): State<Arc<Hub>>,
    site: Site,
    caller: Caller,
    PathArg(id): PathArg<String>,
) -> ApiResult<Json<Removal>> {
    let name = with_library(&hub, false, {
        let id = id.clone();
        move |lib| get(lib, &id).map(|m| m.name)
    })
    .await?;
    let asked = name.clone();
    let used = hub.db(move |s| s.model_use(&asked)).await?;
    let target = name.clone();
    let removal = with_library(&hub, false, move |lib| {
        lib.remove_unless_used(name.as_str(), &used.current_facilities, used.in_history())
    })
    .await?;
    let detail = serde_json::to_value(&removal).unwrap_or_default();
    hub.audit(site.id(), caller.by(), "model_delete", target, detail)
        .await;
    Ok(Json(removal))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileArgs {
    /// `stl` or `glb`; without it, the original file.
    format: Option<String>,
    /// `z` or `y`; default z for STL, y for GLB.
    up: Option<String>,
}

#[utoipa::path(get, path = "/models/{id}/file", tag = "models",
    params(("id" = String, Path, example = "1", description = "Catalogue id or model name"),
        ("format" = Option<super::schemas::records::ModelFormat>, Query, description = "stl or glb (converted, metres); default: the original file"),
        ("up" = Option<super::schemas::records::UpAxis>, Query, description = "z or y; default z for stl, y for glb")),
    responses((status = 200, description = "The model file: the original, or converted to STL or GLB",
            content((Vec<u8> = "application/octet-stream"), (Vec<u8> = "model/stl"), (Vec<u8> = "model/gltf-binary"))),
        (status = 400, description = "Unknown format or up axis", body = super::openapi::ErrorBody),
        (status = 404, description = "No such model", body = super::openapi::ErrorBody),
        (status = 422, description = "Cannot be converted (a point-cloud model)", body = super::openapi::ErrorBody)))]
pub async fn file(
    State(hub): State<Arc<Hub>>,
    PathArg(id): PathArg<String>,
    QueryArgs(args): QueryArgs<FileArgs>,
) -> ApiResult<Response> {
    let format = args
        .format
        .as_deref()
        .map(str::parse::<OutFormat>)
        .transpose()
        .map_err(ApiError::bad_request)?;
    let up = args
        .up
        .as_deref()
        .map(str::parse::<UpAxis>)
        .transpose()
        .map_err(|e| ApiError::bad_request(format!("up: {e}")))?;
    if format.is_none() && up.is_some() {
        return Err(ApiError::bad_request(
            "up needs format=stl or format=glb (the original file is sent as it is)",
        ));
    }
    let (name, media, bytes) = with_library(&hub, false, move |lib| {
        let record = get(lib, &id)?;
        match format {
            Some(f) => Ok((
                format!("{}.{}", record.name, f.extension()),
                f.media_type(),
                convert(&record, f, up)?,
            )),
            None => {
                let bytes =
                    std::fs::read(&record.path).map_err(|source| scan2twin_library::Error::Io {
                        path: record.path.clone(),
                        source,
                    })?;
                let name = record
                    .path
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_else(|| record.name.clone());
                Ok((name, "application/octet-stream", bytes))
            }
        }
    })
    .await?;
    Ok((
        [
            (header::CONTENT_TYPE, media.to_string()),
            (
                header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"{}\"", name.replace('"', "'")),
            ),
        ],
        bytes,
    )
        .into_response())
}

#[utoipa::path(get, path = "/models/{id}/thumbnail", tag = "models",
    params(("id" = String, Path, example = "1", description = "Catalogue id or model name")),
    responses((status = 200, description = "PNG rendered at import", body = Vec<u8>, content_type = "image/png"),
        (status = 404, description = "No such model, or no thumbnail", body = super::openapi::ErrorBody)))]
pub async fn thumbnail(
    State(hub): State<Arc<Hub>>,
    PathArg(id): PathArg<String>,
) -> ApiResult<Response> {
    let png = with_library(&hub, false, move |lib| {
        let record = get(lib, &id)?;
        Ok(lib.thumbnail(record.id)?.map(|png| (record.name, png)))
    })
    .await?;
    let (_, png) = png.ok_or_else(|| {
        ApiError::not_found("this model has no thumbnail (it could not be rendered)")
    })?;
    Ok(([(header::CONTENT_TYPE, "image/png")], png).into_response())
}
