//! Ground truth written beside a simulated scan: `name.gt.json` (where every model
//! really stands) and, for a rescan, `name.changes.json` (what really changed).
//!
//! The shapes follow DESIGN.md's layout.json and diff.json where they overlap
//! (`facility`, `model`, `world_from_model`, `position_mm`, `yaw_deg`, `extent_m`;
//! `kind`, `translation_m`, `rotation_deg`, `before`, `after`), so a test can hold
//! the output of `register` and `diff` directly against them.

use serde::{Deserialize, Serialize};

use super::footprint::Footprint;
use super::pose::{self, RowMajor4};
use super::scanner::SimScan;
use super::scene::{PlacedModel, Scene, Transient, TransientKind};
use super::variant::ScanVariant;

/// The content of `name.gt.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    pub units: String,
    pub hall_m: [f64; 3],
    /// Seed the scan's noise was drawn with.
    pub seed: u64,
    pub stations: Vec<[f64; 3]>,
    /// Hall columns, centres on the floor.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub columns: Vec<[f64; 2]>,
    pub placements: Vec<TruePlacement>,
}

/// Where one facility really stands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruePlacement {
    pub facility: String,
    pub model: String,
    pub world_from_model: RowMajor4,
    /// The model origin in world coordinates, millimetres (as layout.json).
    pub position_mm: [f64; 3],
    pub yaw_deg: f64,
    /// The model's length ≥ width (upright minimum-area footprint rectangle) and height.
    pub extent_m: [f64; 3],
    /// World-space bounds of the placed model (a region that holds it).
    pub world_min_m: [f64; 3],
    pub world_max_m: [f64; 3],
    /// Scan points that landed on this model, when written with a scan.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<u64>,
    /// The scan saw a variant of `model` here (an approximate model), not the model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scan_variant: Option<ScanVariant>,
}

impl TruePlacement {
    pub fn of(object: &PlacedModel, points: Option<u64>) -> TruePlacement {
        let t = pose::translation(&object.world_from_model);
        let model_outline = Footprint::of_mesh(&object.mesh, &pose::IDENTITY);
        let [length, width] = model_outline.min_area_sides();
        let height = object.mesh.bounds().map(|b| b.extent()[2]).unwrap_or(0.0);
        let (world_min_m, world_max_m) = object.world_bounds();
        TruePlacement {
            facility: object.facility.clone(),
            model: object.model.clone(),
            world_from_model: object.world_from_model,
            position_mm: t.map(|v| v * 1000.0),
            yaw_deg: pose::yaw_deg(&object.world_from_model),
            extent_m: [length, width, height],
            world_min_m,
            world_max_m,
            points,
            scan_variant: object.variant.as_ref().map(|v| v.spec.clone()),
        }
    }
}

impl GroundTruth {
    /// The truth as a layout (every machine `placed` at its true pose): the
    /// previous layout of tracking tests and benchmarks that start from the truth.
    pub fn layout(&self) -> scan2twin_geom::layout::Layout {
        use scan2twin_geom::layout::{Layout, Placement, Pose, Status};
        Layout {
            placements: self
                .placements
                .iter()
                .map(|t| {
                    Placement::new(
                        t.facility.clone(),
                        t.model.clone(),
                        Status::Placed,
                        &Pose::from_rows(&t.world_from_model),
                        t.extent_m,
                    )
                })
                .collect(),
            ..Default::default()
        }
    }

    /// The truth of `scene`; with `scan`, also how many points each model got.
    pub fn of_scene(scene: &Scene, scan: Option<&SimScan>) -> GroundTruth {
        let counts = scan.map(|s| s.points_per_object(scene.objects.len()));
        GroundTruth {
            units: "m".into(),
            hall_m: scene.hall.size_m,
            seed: scene.seed,
            stations: scene.stations.clone(),
            columns: scene.hall.columns.clone(),
            placements: scene
                .objects
                .iter()
                .enumerate()
                .map(|(k, o)| TruePlacement::of(o, counts.as_ref().map(|c| c[k])))
                .collect(),
        }
    }
}

/// The content of `name.changes.json`: the diff that `scan2twin diff` should find.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Changes {
    pub from: String,
    pub to: String,
    /// Sorted by facility id.
    pub changes: Vec<TrueChange>,
    /// Facilities that did not move, sorted.
    pub unchanged: Vec<String>,
    /// People and carts in the rescan: scanned, but no changes (a diff reports
    /// them as nothing, or at most `appeared`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub transients: Vec<TrueTransient>,
    /// Facilities standing (at least partly) outside what the rescan's
    /// stations cover (a rescan of half the hall): unchanged, sorted; a diff
    /// must not report them changed. Empty when the rescan covers the hall.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub unseen: Vec<String>,
}

/// A transient of the rescan, by its world-space bounds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrueTransient {
    pub kind: TransientKind,
    /// Centre of its bounds, metres.
    pub centre_m: [f64; 3],
    /// Size of its axis-aligned bounds, metres.
    pub extent_m: [f64; 3],
}

impl TrueTransient {
    pub fn of(t: &Transient) -> TrueTransient {
        let (lo, hi) = t.world_bounds();
        TrueTransient {
            kind: t.kind,
            centre_m: std::array::from_fn(|k| 0.5 * (lo[k] + hi[k])),
            extent_m: std::array::from_fn(|k| hi[k] - lo[k]),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ChangeKind {
    Added,
    Removed,
    Moved,
}

/// Which kind of motion a `moved` change was made with, so tests can hold each to
/// its own tolerance (a creep of 5 cm is the hard case for a diff).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Motion {
    /// To a new free place at least `min_move_m` away, any heading.
    LargeMove,
    /// Turned about the vertical axis through its footprint centre.
    Turn,
    /// Shifted by a few centimetres, heading kept.
    Creep,
}

/// One true change.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrueChange {
    pub kind: ChangeKind,
    pub facility: String,
    pub model: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion: Option<Motion>,
    /// How far the model origin moved (the translation of `after` minus `before`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub translation_m: Option<f64>,
    /// Angle of the rotation from `before` to `after`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub before: Option<RowMajor4>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub after: Option<RowMajor4>,
}

/// Pretty JSON with a trailing newline: the same value gives the same bytes.
pub fn to_json<T: Serialize>(value: &T) -> Result<String, serde_json::Error> {
    let mut s = serde_json::to_string_pretty(value)?;
    s.push('\n');
    Ok(s)
}
