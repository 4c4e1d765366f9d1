//! Tracking: a previous layout carried onto a new scan, facility ids kept.
//!
//! Owns the `register --initial` step of DESIGN.md ("Tracking"); registration
//! itself, segmentation and the diff are left to `register`, `segment` and `layout`.
//!
//! 1. [`refine`]: every known facility is re-registered from its last pose, by
//!    ICP inside a margin around it (in parallel). Most machines do not move, so
//!    this is the cheap common case; it is accepted when the score holds.
//! 2. [`search`]: the scan is segmented and clusters the accepted facilities do
//!    not explain are registered; a facility step 1 lost is matched to a cluster
//!    its own model fits (moved across the hall, same id); failing that, its
//!    model is tried on the leftover clusters' boxes and turned at its old place.
//!    A dummy claims the cluster standing where it stood.
//! 3. [`visibility`]: a facility still missing is `removed` only when the scan
//!    saw its former place empty; occluded or out of range it is `not_observed`
//!    and keeps its last pose.
//! 4. Clusters nobody explains become new facilities, `F-<highest + 1>`, ….
//!
//! A refined pose whose change the model's surface does not show (a round bin
//! turning under ICP) keeps the last pose, so noise never becomes a move.
//! The diff ([`scan2twin_geom::layout::diff`]) then compares the layouts by facility id.

pub mod boxes;
mod building;
pub mod crop;
pub mod new_objects;
pub mod refine;
pub mod search;
pub mod seen;
mod shapes;
mod tracker;
pub mod visibility;

use serde::Serialize;

use crate::register::bank::ModelBank;
use crate::register::pipeline::RegisterParams;
use crate::segment::SegmentParams;
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::layout::{Layout, Placement};
use visibility::{PlaceEvidence, VisibilityParams};

/// Everything tracking can be told, with defaults for factory halls.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackParams {
    /// The box around a last pose is the model's box grown by this (m); a refined
    /// pose that moved farther is not accepted. Default 0.3.
    pub margin_m: f64,
    /// ICP correspondence distances at the middle and the fine level (m). Default [0.15, 0.03].
    pub icp_distances_m: [f64; 2],
    /// Step 1 accepts a refined pose with at least this fitness … Default 0.8.
    pub min_fitness: f64,
    /// … and this coverage. Default 0.15.
    pub min_coverage: f64,
    /// … turned by at most this (degrees). Default 15.
    pub max_turn_deg: f64,
    /// A refined pose that moves the model's surface less than this on average
    /// (point to plane, m) keeps the last pose: the change is not observable (symmetric
    /// models turn freely under ICP). Default 0.003.
    pub same_surface_m: f64,
    /// A facility found within `margin_m` of its last pose keeps that pose when
    /// the scan fits it there about as well: fitness at most `[0]` lower (on
    /// a view of few points, at most `hold_std_errors` standard errors of the
    /// share, if that is more) and RMSE at most a share `[1]` higher than at the
    /// pose found (a move needs evidence, not a noisy view's bias). Default [0.02, 0.25].
    pub hold_last_pose: [f64; 2],
    /// … that many standard errors (binomial, of the fitness on the view's points). Default 3.
    pub hold_std_errors: f64,
    /// A facility lost near its old place is tried turned by multiples of this (degrees). Default 15.
    pub turn_step_deg: f64,
    /// A cluster is explained when this share of its points lies in tracked boxes. Default 0.7.
    pub explained_share: f64,
    /// Tracked boxes are grown by this for explaining clusters (m). Default 0.15.
    pub explain_grow_m: f64,
    /// Fewer unexplained points than this in a cluster make no new facility. Default 300.
    pub min_new_points: usize,
    /// A lost facility may still claim a cluster with this many (a machine moved
    /// where it is barely seen). Default 100.
    pub min_claim_points: usize,
    /// … or one mostly inside tracked boxes, when its model covers at least
    /// this share there. Default 0.3.
    pub claim_only_min_coverage: f64,
    /// A lost facility's own model claims a cluster below the usual fitness
    /// when at least this fitness and this coverage (a noisy scan). Default [0.35, 0.5].
    pub claim_well_seen: [f64; 2],
    /// A lost facility claims a cluster where its model's score is at least this
    /// share of the cluster's best. Default 0.8.
    pub claim_share: f64,
    /// A lost facility's model is tried on a leftover cluster's box when its
    /// length, width and height are each at least this share of the box's,
    /// less `hypothesis_side_slack_m` … Default 0.85.
    pub hypothesis_min_side_share: f64,
    /// … for a scanned model's length and width, this share (it shows only the
    /// sides it was seen from: a view from elsewhere may measure larger). Default 0.6.
    pub hypothesis_min_side_share_partial: f64,
    /// … the slack of those sizes (m). Default 0.05.
    pub hypothesis_side_slack_m: f64,
    /// … and its height at most this share of the box's … Default 1.15.
    pub hypothesis_max_height_share: f64,
    /// … plus this (m). Default 0.1.
    pub hypothesis_max_height_slack_m: f64,
    /// The box of a cluster's unexplained points, and of a claimed cluster's
    /// residual, is grown by this before it is registered (m). Default 0.1.
    pub residual_grow_m: f64,
    /// Cell of the grid that crops the scan around each facility (m; machine
    /// sized boxes visit few cells). Default 1.
    pub crop_cell_m: f64,
    /// A dummy's box is sampled (its sides and top, for step 3) on a grid of
    /// about this (m). Default 0.1.
    pub dummy_sample_step_m: f64,
    /// Registration of unexplained clusters (also dof, score and region settings
    /// of step 1): the `[register]` settings, not a `[track]` table of its own.
    /// Default `RegisterParams::default()`.
    #[serde(skip)]
    pub register: RegisterParams,
    /// Segmentation of the scan in step 2: the `[segment]` settings, not a
    /// `[track]` table of its own. Default `SegmentParams::default()`.
    #[serde(skip)]
    pub segment: SegmentParams,
    /// Step 3's test of a former place (`[track.visibility]`). Default
    /// `VisibilityParams::default()` (each field's default on its doc).
    pub visibility: VisibilityParams,
    /// What a rescan's new objects are (`[track.new_objects]`): transients
    /// dropped, the rest pending until seen again.
    pub new_objects: new_objects::NewObjectParams,
    /// The box of the scan's points at each placement (`[track.seen]`).
    pub seen: seen::SeenParams,
}

impl TrackParams {
    /// These settings for tracking on `cloud`: registration's for that scan
    /// ([`RegisterParams::for_scan`]).
    pub fn for_scan(&self, cloud: &PointCloud) -> TrackParams {
        TrackParams {
            register: self.register.for_scan(cloud),
            ..self.clone()
        }
    }
}

impl Default for TrackParams {
    fn default() -> Self {
        TrackParams {
            margin_m: 0.3,
            icp_distances_m: [0.15, 0.03],
            min_fitness: 0.8,
            min_coverage: 0.15,
            max_turn_deg: 15.0,
            same_surface_m: 0.003,
            hold_last_pose: [0.02, 0.25],
            hold_std_errors: 3.0,
            turn_step_deg: 15.0,
            explained_share: 0.7,
            explain_grow_m: 0.15,
            min_new_points: 300,
            min_claim_points: 100,
            claim_only_min_coverage: 0.3,
            claim_well_seen: [0.35, 0.5],
            claim_share: 0.8,
            hypothesis_min_side_share: 0.85,
            hypothesis_min_side_share_partial: 0.6,
            hypothesis_side_slack_m: 0.05,
            hypothesis_max_height_share: 1.15,
            hypothesis_max_height_slack_m: 0.1,
            residual_grow_m: 0.1,
            crop_cell_m: 1.0,
            dummy_sample_step_m: 0.1,
            register: RegisterParams::default(),
            segment: SegmentParams::default(),
            visibility: VisibilityParams::default(),
            new_objects: new_objects::NewObjectParams::default(),
            seen: seen::SeenParams::default(),
        }
    }
}

/// How tracking resolved one facility.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "how")]
pub enum Resolution {
    /// Re-registered from its last pose (step 1).
    Tracked,
    /// Lost in step 1, found in an unexplained cluster (step 2).
    Found { region: String },
    /// Its former place was seen empty (step 3): not in the new layout.
    Removed { evidence: PlaceEvidence },
    /// Its former place was not seen well enough (step 3): kept at its last pose.
    NotObserved { evidence: Option<PlaceEvidence> },
    /// A cluster nobody explained (step 4).
    Added { region: String },
}

/// One facility's tracking result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FacilityTrack {
    pub facility: String,
    pub model: String,
    pub resolution: Resolution,
    /// Step 1's score at the refined pose (zero when the box was empty).
    pub step1_fitness: f64,
    pub step1_coverage: f64,
    /// Step 1's pose change (m, degrees), when it ran.
    pub step1_translation_m: Option<f64>,
    pub step1_rotation_deg: Option<f64>,
    /// Step 1's mean surface motion (point to plane from the last pose, m), when it ran.
    pub step1_moved_surface_m: Option<f64>,
    pub step1_secs: f64,
}

impl FacilityTrack {
    /// A facility's record before step 1 ran on it (no figures yet).
    pub fn new(facility: &str, model: &str, resolution: Resolution) -> Self {
        FacilityTrack {
            facility: facility.to_string(),
            model: model.to_string(),
            resolution,
            step1_fitness: 0.0,
            step1_coverage: 0.0,
            step1_translation_m: None,
            step1_rotation_deg: None,
            step1_moved_surface_m: None,
            step1_secs: 0.0,
        }
    }
}

/// An unexplained cluster registered in step 2, and who took it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SearchedRegion {
    pub region: String,
    pub points: usize,
    /// The registration's best model and its fit (none when nothing fitted).
    pub best_model: Option<String>,
    pub fitness: f64,
    pub coverage: f64,
    /// The facility that claimed it (a lost one or a new one), if any.
    pub facility: Option<String>,
}

/// Seconds per step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct TrackTimings {
    /// Step 1 for every facility, including the crop index.
    pub refine_secs: f64,
    pub segment_secs: f64,
    /// Registration of the unexplained clusters (steps 2 and 4).
    pub search_secs: f64,
    pub visibility_secs: f64,
    pub total_secs: f64,
}

/// The new layout and how each facility got there.
#[derive(Debug, Clone)]
pub struct TrackOutcome {
    /// Sorted by facility id; `scan` is left empty for the caller to fill.
    pub layout: Layout,
    /// Previous facilities in their order, then the added ones.
    pub facilities: Vec<FacilityTrack>,
    /// The clusters step 1 left unexplained, in segmentation order.
    pub searched: Vec<SearchedRegion>,
    /// The facilities the hold step put back to their last pose, as ICP had
    /// placed them. Their held poses no longer show the alignment's residual;
    /// ICP's do, and settling reads them (`Twin`'s rescan).
    pub held: Vec<Placement>,
    pub timings: TrackTimings,
}

/// Carries `previous` onto `cloud` (module doc). Never panics on an empty cloud
/// or layout: every known facility then ends `not_observed`.
pub fn track(
    cloud: &PointCloud,
    previous: &Layout,
    bank: &ModelBank,
    params: &TrackParams,
) -> TrackOutcome {
    let span = tracing::info_span!("track", facilities = previous.placements.len());
    let _enter = span.enter();
    let params = params.for_scan(cloud);
    tracker::Tracker::new(cloud, previous, bank, &params).run()
}

/// How many facilities of `previous` step 1 re-registers from their last poses
/// in `cloud` (the cheap first step of [`track`] alone): what tells a right site
/// alignment from a wrong one.
pub fn count_tracked(
    cloud: &PointCloud,
    previous: &Layout,
    bank: &ModelBank,
    params: &TrackParams,
) -> usize {
    let params = params.for_scan(cloud);
    tracker::Tracker::new(cloud, previous, bank, &params).count_tracked()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::register::bank::{MemorySamples, ModelEntry, ModelSamples};
    use scan2twin_geom::layout::{Placement, Pose, Status};

    /// The bank entry of a 1 m cube standing on its base, centred on the origin (`cube`).
    pub(crate) fn cube_entry() -> ModelEntry {
        ModelEntry {
            name: "cube".into(),
            length_m: 1.0,
            width_m: 1.0,
            height_m: 1.0,
            footprint_yaw_deg: 0.0,
            min: [-0.5, -0.5, 0.0],
            max: [0.5, 0.5, 1.0],
            partial: false,
        }
    }

    /// A bank of one model: a 1 m cube's four walls ([`cube_entry`]), sampled every 1 cm.
    pub(crate) fn cube_bank() -> ModelBank {
        let entry = cube_entry();
        let mut points = Vec::new();
        for i in 0..=100 {
            for j in 0..=100 {
                let (u, v) = (-0.5 + i as f32 * 0.01, j as f32 * 0.01);
                points.extend([[u, -0.5, v], [u, 0.5, v], [-0.5, u, v], [0.5, u, v]]);
            }
        }
        let samples = MemorySamples(
            [(
                "cube".to_string(),
                ModelSamples {
                    points,
                    normals: None,
                },
            )]
            .into_iter()
            .collect(),
        );
        ModelBank::new(vec![entry], Box::new(samples))
    }

    fn layout() -> Layout {
        let mut dummy = Placement::new(
            "F-0002".into(),
            "dummy".into(),
            Status::Dummy,
            &Pose::from_xyz_yaw([5.0, 5.0, 0.0], 0.0),
            [1.0, 1.0, 1.0],
        );
        dummy.region = "R2".into();
        Layout {
            placements: vec![
                Placement::new(
                    "F-0001".into(),
                    "cube".into(),
                    Status::Placed,
                    &Pose::from_xyz_yaw([1.0, 2.0, 0.0], 30.0),
                    [1.0, 1.0, 1.0],
                ),
                dummy,
            ],
            ..Default::default()
        }
    }

    #[test]
    fn an_empty_scan_observes_nothing_and_removes_nothing() {
        let previous = layout();
        let out = track(
            &PointCloud::default(),
            &previous,
            &cube_bank(),
            &TrackParams::default(),
        );
        assert_eq!(out.layout.placements.len(), 2);
        assert!(out
            .layout
            .placements
            .iter()
            .all(|p| p.status == Status::NotObserved));
        for (a, b) in previous.placements.iter().zip(&out.layout.placements) {
            assert_eq!(a.facility, b.facility);
            assert_eq!(a.world_from_model, b.world_from_model);
        }
        let d = scan2twin_geom::layout::diff(&previous, &out.layout, &Default::default());
        assert!(d.changes.is_empty(), "{:?}", d.changes);
    }

    #[test]
    fn an_empty_layout_tracks_nothing() {
        let out = track(
            &PointCloud::default(),
            &Layout::default(),
            &cube_bank(),
            &TrackParams::default(),
        );
        assert!(out.layout.placements.is_empty() && out.facilities.is_empty());
    }
}
