//! The library's and the queue's records as the document describes them:
//! [`ModelRecord`] and the answers built on it (filter matches, imports,
//! removals), the filter request, and [`ScanRow`]. The real types live in
//! `scan2twin-geom`, `scan2twin-library` and `scan2twin-store`; these mirror
//! their serde shape under the same schema names (see [`super`]).

#![allow(dead_code)] // read by the derive, never constructed

use std::collections::BTreeMap;

use serde::Serialize;
use utoipa::ToSchema;

pub use scan2twin_store::{AuditEntry, VersionInfo};

/// Which axis of a model file points up.
#[derive(Debug, Serialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum UpAxis {
    Z,
    Y,
}

/// An axis-aligned box (metres).
#[derive(Debug, Serialize, ToSchema)]
pub struct Aabb {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

/// One library model with its metadata and planner attributes.
#[derive(Debug, Serialize, ToSchema)]
pub struct ModelRecord {
    /// Catalogue id; stable for the life of the entry.
    pub id: i64,
    pub name: String,
    /// The model file as imported.
    pub path: String,
    pub sha256: String,
    pub format: String,
    pub unit: String,
    pub unit_m: f64,
    pub up: UpAxis,
    pub tags: Vec<String>,
    pub attributes: BTreeMap<String, String>,
    pub version: u32,
    pub retired: bool,
    pub superseded_by: Option<String>,
    pub triangles: u64,
    pub points: u64,
    /// Footprint length, m.
    pub length: f64,
    pub width: f64,
    pub height: f64,
    /// Box volume, m³.
    pub volume: f64,
    /// Enclosed volume of a closed mesh, m³; `null` otherwise.
    pub mesh_volume: Option<f64>,
    pub surface_area: Option<f64>,
    pub footprint_yaw_deg: f64,
    pub bounds: Aabb,
}

/// A model that passed the filter, with its closeness.
#[derive(Debug, Serialize, ToSchema)]
pub struct FilterMatch {
    #[serde(flatten)]
    pub model: ModelRecord,
    /// The sum of relative deviations over the criteria.
    pub deviation: f64,
}

/// What became of an uploaded model file.
#[derive(Debug, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ImportStatus {
    Imported,
    AlreadyPresent,
    NewVersion,
    Replaced,
}

/// An imported (or already present) model.
#[derive(Debug, Serialize, ToSchema)]
pub struct Imported {
    pub status: ImportStatus,
    #[serde(flatten)]
    pub model: ModelRecord,
}

/// Whether a model was removed or retired.
#[derive(Debug, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum RemovalOutcome {
    Removed,
    Retired,
}

/// What removing a model did.
#[derive(Debug, Serialize, ToSchema)]
pub struct Removal {
    pub outcome: RemovalOutcome,
    #[serde(flatten)]
    pub model: ModelRecord,
}

/// What a criterion measures.
#[derive(Debug, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Measure {
    Length,
    Width,
    Height,
    Volume,
    MeshVolume,
}

/// One size criterion: the model's measure within `tolerance · value` of `value`.
#[derive(Debug, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Criterion {
    pub criterion: Measure,
    /// Metres for lengths, m³ for volumes; above 0.
    pub value: f64,
    /// Relative: 0.1 = ±10 %; not negative.
    pub tolerance: f64,
}

/// The paper's library filter (`POST /models/filter`); every field optional.
#[derive(Debug, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Filter {
    #[serde(default)]
    pub filters: Vec<Criterion>,
    #[serde(default)]
    pub tags: Vec<String>,
    /// Attributes the model must hold with exactly these values.
    #[serde(default)]
    pub attributes: BTreeMap<String, String>,
    pub limit: Option<u64>,
}

/// Where a scan stands.
#[derive(Debug, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ScanStatus {
    Receiving,
    Queued,
    Processing,
    Done,
    Failed,
}

/// How far the daemon's read of a scan has come.
#[derive(Debug, Serialize, ToSchema)]
pub struct ReadProgress {
    pub points_read: u64,
    /// Points the file's header claims (`null` when it does not say).
    pub points_expected: Option<u64>,
    pub voxels: u64,
    /// 0–1.
    pub fraction: Option<f64>,
    pub done: bool,
}

/// One scan with its status, timings and error.
#[derive(Debug, Serialize, ToSchema)]
pub struct ScanRow {
    pub id: String,
    /// The site it belongs to.
    pub site: String,
    /// Arrival order (1, 2, …).
    pub seq: i64,
    pub file_name: String,
    /// `inbox`, `upload`, …
    pub source: String,
    pub path: String,
    pub bytes: i64,
    pub sha256: Option<String>,
    pub points: Option<i64>,
    pub status: ScanStatus,
    pub attempts: i64,
    pub error: Option<String>,
    pub received_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    /// Seconds per stage (`read_secs`, `segment_secs`, …, `total_secs`).
    pub timings: Option<BTreeMap<String, f64>>,
    /// The layout version it produced.
    pub version: Option<i64>,
    /// The worker holding its lease, or that last held it (`host:pid:index`);
    /// absent until a worker takes it.
    pub worker: Option<String>,
    /// The read's progress, once this daemon has started reading it.
    pub progress: Option<ReadProgress>,
}

/// A model's converted file (`GET /models/{id}/file?format=`).
#[derive(Debug, Serialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum ModelFormat {
    Stl,
    Glb,
}
