//! What the library says about one model: the record every command prints.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::cloud::Aabb;
use crate::units::UpAxis;

/// One catalogued model. Serialises to the JSON object `library list|filter|import`
/// print: `name, path, sha256, format, unit, up, tags, triangles, points, length,
/// width, height, volume, mesh_volume, surface_area, footprint_yaw_deg, bounds`
/// (plus `id` and `unit_m`), and `version`, `retired`, `superseded_by` (when
/// set), `attributes` (the planner attributes, see [`super::attributes`]).
/// Lengths are metres, volumes m³, areas m².
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelRecord {
    /// Catalogue id; stable for the life of the entry.
    pub id: i64,
    /// Library name: the file stem, or `stem-2`, `stem-3`… when the stem was taken.
    pub name: String,
    /// Absolute path of the model file as imported.
    pub path: PathBuf,
    /// SHA-256 of the file's bytes, lower-case hex. Unique: one entry per file content.
    pub sha256: String,
    /// Format and variant as the reader names it, e.g. `"STL binary"`.
    pub format: String,
    /// The length unit applied on import (`mm`, `cm`, `m`, `in`, `ft`, or `"<x> m"`).
    pub unit: String,
    /// Metres per file unit that was applied.
    pub unit_m: f64,
    /// The file's up axis that was applied.
    pub up: UpAxis,
    /// Sorted, without duplicates.
    pub tags: Vec<String>,
    /// Planner attributes (`type`, `display_name`, `layer`, `colour`,
    /// `surface_type`, `plantsim_class`, free keys), by key.
    #[serde(default)]
    pub attributes: BTreeMap<String, String>,
    /// 1 for a model's first file; a changed file under a name that layouts use
    /// is version 2, 3, … (named `stem@2`, …), see [`super::versions`].
    #[serde(default = "first_version")]
    pub version: u32,
    /// A retired model is kept so that old layouts still resolve it, but it is no
    /// registration candidate and not in `list`/`filter`.
    #[serde(default)]
    pub retired: bool,
    /// The version that replaced this one, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub superseded_by: Option<String>,
    pub triangles: u64,
    /// Mesh vertices, or points of a point-cloud model.
    pub points: u64,
    /// Longer side of the upright minimum-area footprint rectangle.
    #[serde(rename = "length")]
    pub length_m: f64,
    /// Shorter side of the footprint rectangle.
    #[serde(rename = "width")]
    pub width_m: f64,
    /// z extent.
    #[serde(rename = "height")]
    pub height_m: f64,
    /// `length · width · height`.
    #[serde(rename = "volume")]
    pub box_volume_m3: f64,
    /// Enclosed volume; `null` unless the mesh is closed and consistently oriented.
    #[serde(rename = "mesh_volume")]
    pub mesh_volume_m3: Option<f64>,
    /// `null` for point-cloud models.
    #[serde(rename = "surface_area")]
    pub surface_area_m2: Option<f64>,
    /// Direction of the footprint's length side from +x, degrees in (−90, 90].
    pub footprint_yaw_deg: f64,
    /// Axis-aligned bounds in the model frame (metres, z up).
    pub bounds: Aabb,
    /// When the entry was made (UTC, RFC 3339). Not serialised: listings stay
    /// byte-identical for the same imports.
    #[serde(skip)]
    pub created: String,
}

fn first_version() -> u32 {
    1
}
