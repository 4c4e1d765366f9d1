//! The layout.json family as the document describes it: [`Layout`] and what
//! it holds, [`Change`], and the answers built on them. The real types live
//! in `scan2twin-geom` (layer 0, which knows no OpenAPI); these mirror their
//! serde shape field by field, under the same schema names. Fields a type
//! skips when empty are optional here; the schemathesis test
//! (`tests/api_schemathesis.rs`) checks real answers against them.

#![allow(dead_code)] // read by the derive, never constructed

use serde::Serialize;
use utoipa::ToSchema;

use super::records::{ModelRecord, VersionInfo};

/// What a placement's registration concluded.
#[derive(Debug, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Placed,
    Uncertain,
    Dummy,
    NotObserved,
    Pending,
}

/// The scan a layout was made from.
#[derive(Debug, Serialize, ToSchema)]
pub struct ScanRef {
    pub file: String,
    pub points: u64,
    pub sha256: String,
    /// The scan's id in the twin (`S-…`).
    pub id: Option<String>,
    /// When the scan was taken or received (RFC 3339).
    pub time: Option<String>,
}

/// How a scan was put into the site frame.
#[derive(Debug, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum AlignStatus {
    Aligned,
    Identity,
    Ambiguous,
}

/// The figures of a scan's site alignment.
#[derive(Debug, Serialize, ToSchema)]
pub struct Alignment {
    pub status: AlignStatus,
    /// RMS distance of the explained scan points to the facilities' surfaces (m).
    pub rmse_m: f64,
    /// Share of the scan's points above the floor the last layout explains.
    pub explained: f64,
}

/// One candidate model's fit, as registration scored it.
#[derive(Debug, Serialize, ToSchema)]
pub struct CandidateScore {
    pub model: String,
    pub rmse_m: f64,
    pub fitness: f64,
    pub coverage: f64,
    /// A model set aside before fitting, and why.
    pub rejected: Option<String>,
}

/// A local alignment's correction at one facility.
#[derive(Debug, Serialize, ToSchema)]
pub struct LocalShift {
    pub shift_m: [f64; 3],
    pub yaw_deg: f64,
    pub neighbours: u64,
}

/// The box of the scan's points at a placement, in its model's frame (m).
#[derive(Debug, Serialize, ToSchema)]
pub struct SeenBox {
    pub min_m: [f64; 3],
    pub max_m: [f64; 3],
    pub points: u64,
}

/// One facility in the layout.
#[derive(Debug, Serialize, ToSchema)]
pub struct Placement {
    /// Stable id across rescans, `F-0001`, ….
    pub facility: String,
    pub region: String,
    pub model: String,
    pub status: Status,
    pub world_from_model: [[f64; 4]; 4],
    pub position_mm: [f64; 3],
    pub yaw_deg: f64,
    pub extent_m: [f64; 3],
    pub rmse_m: f64,
    pub fitness: f64,
    pub coverage: f64,
    pub candidates: Vec<CandidateScore>,
    /// A person confirmed it (absent when not).
    pub confirmed: Option<bool>,
    pub name: Option<String>,
    /// Why it has its status.
    pub reason: Option<String>,
    pub box_centre_m: Option<[f64; 3]>,
    pub symmetry_deg: Option<f64>,
    pub local_shift: Option<LocalShift>,
    pub seen_m: Option<SeenBox>,
}

/// What the scan saw of the building, for aligning the next scan.
#[derive(Debug, Serialize, ToSchema)]
pub struct SiteMap {
    pub cell_m: f64,
    pub origin_m: [f64; 2],
    pub floor_z_m: f64,
    pub floor_normal: Option<[f64; 3]>,
    pub level_pivot_m: Option<[f64; 3]>,
    pub count: u64,
    /// The cells, packed (base64).
    pub cells: String,
}

/// A layout: every facility of a hall as seen in one scan (layout.json).
#[derive(Debug, Serialize, ToSchema)]
pub struct Layout {
    pub units: String,
    pub scan: ScanRef,
    /// The transform that took the scan into the site frame.
    pub site_from_scan: Option<[[f64; 4]; 4]>,
    pub alignment: Option<Alignment>,
    pub placements: Vec<Placement>,
    pub site_map: Option<SiteMap>,
}

/// layout.json with the version it is (`GET /layout`, edits).
#[derive(Debug, Serialize, ToSchema)]
pub struct VersionedLayout {
    #[serde(flatten)]
    pub layout: Layout,
    pub version: VersionInfo,
}

/// What kind of change.
#[derive(Debug, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ChangeKind {
    Added,
    Removed,
    Moved,
    Replaced,
    Manual,
    Appeared,
}

/// One facility's change.
#[derive(Debug, Serialize, ToSchema)]
pub struct Change {
    pub kind: ChangeKind,
    pub facility: String,
    /// The model after the change (before it, for `removed`).
    pub model: String,
    /// For `replaced`: the model that stood there before.
    pub model_before: Option<String>,
    pub translation_m: Option<f64>,
    pub rotation_deg: Option<f64>,
    pub before: Option<[[f64; 4]; 4]>,
    pub after: Option<[[f64; 4]; 4]>,
}

/// A change as stored, with where it came from (`GET /changes`).
#[derive(Debug, Serialize, ToSchema)]
pub struct StoredChange {
    pub seq: i64,
    pub version: i64,
    pub scan: Option<String>,
    pub time: String,
    /// The token's name behind a manual change.
    pub by: Option<String>,
    #[serde(flatten)]
    pub change: Change,
}

/// One facility in one layout version.
#[derive(Debug, Serialize, ToSchema)]
pub struct HistoryEntry {
    pub version: VersionInfo,
    pub placement: Placement,
}

/// `GET /facilities/{id}/history`.
#[derive(Debug, Serialize, ToSchema)]
pub struct History {
    pub facility: String,
    pub history: Vec<HistoryEntry>,
}

/// A facility and, unless it was removed, its current placement (`GET /facilities`).
#[derive(Debug, Serialize, ToSchema)]
pub struct Facility {
    pub id: String,
    pub model: String,
    pub status: String,
    pub first_version: i64,
    pub last_version: i64,
    /// The version in which it was found removed.
    pub removed_version: Option<i64>,
    pub placement: Option<Placement>,
}

/// Points of the box that did not become the scanned model.
#[derive(Debug, Serialize, ToSchema)]
pub struct Removed {
    pub floor: u64,
    pub strays: u64,
    pub neighbours: u64,
}

/// `POST /facilities/{id}/scanned-model`: the model, its points, the new layout version.
#[derive(Debug, Serialize, ToSchema)]
pub struct ScannedReply {
    pub model: ModelRecord,
    pub points: u64,
    pub removed: Removed,
    #[serde(flatten)]
    pub layout: VersionedLayout,
}

/// A person's edit of a facility (`PUT /facilities/{id}`); at least one field.
#[derive(Debug, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FacilityEdit {
    /// `true`: the placement is right as it stands.
    pub confirm: Option<bool>,
    /// Another library model.
    pub model: Option<String>,
    /// A corrected pose.
    pub world_from_model: Option<[[f64; 4]; 4]>,
    /// A corrected position (mm) and/or yaw (degrees), upright.
    pub position_mm: Option<[f64; 3]>,
    pub yaw_deg: Option<f64>,
    pub name: Option<String>,
}
