//! [`AlignParams`]: the settings of site alignment (`[align]` in the config),
//! with defaults for factory halls.

use super::local::LocalParams;
use super::map::MapParams;
use super::settle::SettleParams;
use super::stations::StationParams;

/// Settings of site alignment, with defaults for factory halls.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AlignParams {
    /// Floor-plan cell of the coarse search (m). Default 0.5.
    pub cell_m: f64,
    /// Yaw ladder of the coarse search (degrees). Default 3.
    pub yaw_step_deg: f64,
    /// Height band above the floor that the plans and the fine step use (m). Default [0.3, 2.5].
    pub band_m: [f64; 2],
    /// A plan cell with points in this band too is structure (walls, columns,
    /// tall racks run through both) and left out on both sides (m). Default [2.5, 4.0].
    pub structure_m: [f64; 2],
    /// Coarse peaks polished on the finer plans. Default 12.
    pub peaks: usize,
    /// Voxel of the scan's band points for the fine step (m). Default 0.05.
    pub source_voxel_m: f32,
    /// At most this many of them. Default 30 000.
    pub max_source_points: usize,
    /// Voxel of the facilities' surfaces (m). Default 0.03.
    pub target_voxel_m: f32,
    /// Correspondence distances of the fine step, coarse to fine (m); the last
    /// ones are below a creeping machine's few centimetres, so only what stayed
    /// holds the scan. Default [0.4, 0.15, 0.06, 0.03].
    pub distances_m: [f64; 4],
    /// A scan point within this of a facility's surface is explained by it (m). Default 0.05.
    pub explained_m: f64,
    /// The identity is kept when its fine plan overlap is at least this share of
    /// the best hypothesis' … Default 0.95.
    pub identity_share: f64,
    /// … and the best refinement of it moves the scan by less than this (m) … Default 0.02.
    pub identity_m: f64,
    /// … and turns it by less than this (degrees). Default 0.1.
    pub identity_deg: f64,
    /// A distinct hypothesis with at least this share of the best one's overlap
    /// makes the alignment ambiguous. Default 0.9.
    pub ambiguity_share: f64,
    /// Hypotheses this far apart in yaw (degrees) or shift (m) are distinct. Default 5, 1.
    pub distinct_deg: f64,
    pub distinct_m: f64,
    /// Settling each station of a multi-station rescan on the site map, before
    /// tracking (`[align.stations]`): a drifting map straightened.
    pub stations: StationParams,
    /// Settling on the facilities that stayed, after tracking.
    pub settle: SettleParams,
    /// Correcting each facility by its neighbourhood after settling (`[align.local]`):
    /// a rescan whose map is bent.
    pub local: LocalParams,
    /// Distinct hypotheses kept beside an aligned scan's best, at most … Default 6.
    pub alternatives: usize,
    /// … with at least this share of its plan overlap. Default 0.3.
    pub alternative_share: f64,
    /// Tracking confirms an alignment when step 1 re-registers at least this
    /// share of the last layout's facilities (and at least two). Default 0.25.
    pub confirm_share: f64,
    /// The site map each layout keeps of its scan (`[align.map]`), aligned on
    /// when no facility of the last layout has a library model.
    pub map: MapParams,
}

impl Default for AlignParams {
    fn default() -> Self {
        AlignParams {
            cell_m: 0.5,
            yaw_step_deg: 3.0,
            band_m: [0.3, 2.5],
            structure_m: [2.5, 4.0],
            peaks: 12,
            source_voxel_m: 0.05,
            max_source_points: 30_000,
            target_voxel_m: 0.03,
            distances_m: [0.4, 0.15, 0.06, 0.03],
            explained_m: 0.05,
            identity_share: 0.95,
            identity_m: 0.02,
            identity_deg: 0.1,
            ambiguity_share: 0.9,
            distinct_deg: 5.0,
            distinct_m: 1.0,
            stations: StationParams::default(),
            settle: SettleParams::default(),
            local: LocalParams::default(),
            alternatives: 6,
            alternative_share: 0.3,
            confirm_share: 0.25,
            map: MapParams::default(),
        }
    }
}
