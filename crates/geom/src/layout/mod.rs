//! The layout: which facility stands where, as a library model with a pose.
//!
//! These types are the `layout.json` of the public contract (DESIGN.md) and are
//! shared by registration, tracking, the store and the exports. [`diff`] compares
//! two layouts facility by facility; [`pose`] holds the small rigid-transform
//! helpers that everything written out uses (row-major 4×4 `world_from_model`).

pub mod diff;
pub mod facility;
pub mod overlap;
pub mod pose;
pub mod seen;
pub mod site_map;

use serde::{Deserialize, Serialize};

pub use diff::{diff, Change, ChangeKind, Diff, DiffParams};
pub use facility::FacilityId;
pub use pose::Pose;
pub use seen::{AxisShift, SeenBox};
pub use site_map::SiteMap;

/// The model name of a dummy placement (a box of the region's size).
pub const DUMMY_MODEL: &str = "dummy";

/// What a placement's registration concluded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// The model fits and no other candidate comes close.
    Placed,
    /// A close second candidate, or too little coverage to be sure.
    Uncertain,
    /// No library model fits: a box of the region's size, for a person to enrich.
    Dummy,
    /// A known facility the scan did not see enough of; it keeps its last pose.
    NotObserved,
    /// An unknown object seen once: kept on the plan, reported `appeared`, and a
    /// facility (`added`) only when the next scan that sees its place sees it again.
    Pending,
}

/// The scan a layout was made from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ScanRef {
    pub file: String,
    pub points: u64,
    pub sha256: String,
    /// The scan's id in the twin (`S-…`), when it came through the daemon or was given one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<String>,
    /// When the scan was taken or received (RFC 3339).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<String>,
}

/// One candidate model's fit, as registration scored it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CandidateScore {
    pub model: String,
    pub rmse_m: f64,
    pub fitness: f64,
    pub coverage: f64,
    /// A model set aside before fitting (its figures are zero), and why.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rejected: Option<String>,
}

/// One facility in the layout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    /// Stable id across rescans, `F-0001`, ….
    pub facility: String,
    /// The region the facility was found in.
    #[serde(default)]
    pub region: String,
    /// Library model name (`dummy` for a dummy box).
    pub model: String,
    pub status: Status,
    /// Row-major 4×4 rigid transform from model to world coordinates, metres.
    pub world_from_model: [[f64; 4]; 4],
    /// Translation of `world_from_model` in millimetres (for planners).
    pub position_mm: [f64; 3],
    /// Rotation about z in degrees, (−180, 180].
    pub yaw_deg: f64,
    /// The model's length, width, height in metres.
    pub extent_m: [f64; 3],
    #[serde(default)]
    pub rmse_m: f64,
    #[serde(default)]
    pub fitness: f64,
    #[serde(default)]
    pub coverage: f64,
    #[serde(default)]
    pub candidates: Vec<CandidateScore>,
    /// A person confirmed this placement (or chose its model or pose) through the
    /// API; tracking keeps its model from then on.
    #[serde(default, skip_serializing_if = "is_false")]
    pub confirmed: bool,
    /// A person's name for the facility (e.g. for a dummy awaiting a model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Why a dummy, why uncertain.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// The centre of the model's box in the model's frame (m): the diff measures
    /// a move between box centres, which stay put whichever symmetric pose a
    /// model is given (its origin does not).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub box_centre_m: Option<[f64; 3]>,
    /// Turning the model by a multiple of this (degrees) about the vertical axis
    /// through its box centre leaves its surface the same: 90 for a square bin,
    /// 180 for a plain box; absent when only a full turn does. The diff reduces
    /// turns by it: a scan cannot tell such poses apart.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub symmetry_deg: Option<f64>,
    /// The local alignment's correction at this facility: a rescan whose map is
    /// bent (an AGV's drifting SLAM) was shifted and turned here by this beyond
    /// the one site transform, as its neighbourhood showed; absent when none was applied.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub local_shift: Option<LocalShift>,
    /// The box of the scan's points around the placement, in the model's frame
    /// ([`seen`]): the next scan's is compared with it, so a model that only
    /// resembles the machine is not moved where the machine did not move.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seen_m: Option<SeenBox>,
}

/// A local alignment's correction at one facility (see [`Placement::local_shift`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LocalShift {
    /// How far the correction moved the facility's box centre (site frame, m).
    pub shift_m: [f64; 3],
    /// How far it turned it about the vertical (degrees).
    pub yaw_deg: f64,
    /// How many neighbouring facilities that stayed showed the correction.
    pub neighbours: usize,
}

fn is_false(b: &bool) -> bool {
    !*b
}

impl Placement {
    /// A placement whose derived fields (`position_mm`, `yaw_deg`) follow from the pose.
    pub fn new(
        facility: String,
        model: String,
        status: Status,
        pose: &Pose,
        extent_m: [f64; 3],
    ) -> Self {
        Placement {
            facility,
            region: String::new(),
            model,
            status,
            world_from_model: pose.to_rows(),
            position_mm: pose.translation().map(|v| v * 1000.0),
            yaw_deg: pose.yaw_deg(),
            extent_m,
            rmse_m: 0.0,
            fitness: 0.0,
            coverage: 0.0,
            candidates: Vec::new(),
            confirmed: false,
            name: None,
            reason: None,
            box_centre_m: None,
            symmetry_deg: None,
            local_shift: None,
            seen_m: None,
        }
    }

    /// Where the facility stands: its model's box centre in the site frame (the
    /// pose's origin when the box is not known).
    pub fn centre_m(&self) -> [f64; 3] {
        self.pose().apply(self.box_centre_m.unwrap_or([0.0; 3]))
    }

    /// The placement with the region it was found in and registration's fit figures.
    pub fn with_fit(mut self, region: &str, rmse_m: f64, fitness: f64, coverage: f64) -> Self {
        self.region = region.to_string();
        self.rmse_m = rmse_m;
        self.fitness = fitness;
        self.coverage = coverage;
        self
    }

    pub fn pose(&self) -> Pose {
        Pose::from_rows(&self.world_from_model)
    }

    /// Moves the placement to `pose`, with its derived fields.
    pub fn set_pose(&mut self, pose: &Pose) {
        self.world_from_model = pose.to_rows();
        self.position_mm = pose.translation().map(|v| v * 1000.0);
        self.yaw_deg = pose.yaw_deg();
    }
}

/// How a scan was put into the site frame (`alignment` of layout.json).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AlignStatus {
    /// Moved into the site frame by `site_from_scan`.
    Aligned,
    /// Already in the site frame (or a first scan, which defines it).
    Identity,
    /// Two distinct poses explain the scan about equally: not used.
    Ambiguous,
}

/// The figures of a scan's site alignment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Alignment {
    pub status: AlignStatus,
    /// RMS distance of the explained scan points to the facilities' surfaces (m).
    pub rmse_m: f64,
    /// Share of the scan's points above the floor that the last layout's
    /// facilities explain at the chosen pose (moved machines, walls and clutter are not).
    #[serde(default)]
    pub explained: f64,
}

/// A layout: every facility of a hall as seen in one scan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Layout {
    pub units: String,
    #[serde(default)]
    pub scan: ScanRef,
    /// The rigid transform that took the scan into the site frame (row-major 4×4);
    /// identity for a first scan or a scan already in it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub site_from_scan: Option<[[f64; 4]; 4]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alignment: Option<Alignment>,
    pub placements: Vec<Placement>,
    /// What the scan saw of the building and everything in it, for aligning
    /// the next scan where no facility has a library model (`site_map`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub site_map: Option<SiteMap>,
}

impl Default for Layout {
    fn default() -> Self {
        Layout {
            units: "m".into(),
            scan: ScanRef::default(),
            site_from_scan: None,
            alignment: None,
            placements: Vec::new(),
            site_map: None,
        }
    }
}

impl Layout {
    /// The placement of facility `id`, if any.
    pub fn facility(&self, id: &str) -> Option<&Placement> {
        self.placements.iter().find(|p| p.facility == id)
    }
}
