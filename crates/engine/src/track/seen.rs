//! The box of the scan's points at a placement, in its model's frame
//! ([`SeenBox`], module doc of [`scan2twin_geom::layout::seen`]): taken for
//! every placement after a scan ([`observe`]) and, on the next scan, at the
//! last pose, where it tells a machine that stayed from one that crept even
//! when its model only resembles it (tracking's hold step).

use super::crop::CropIndex;
use super::refine::crop_around;
use super::TrackParams;
use crate::register::bank::{ModelBank, ModelEntry};
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::layout::{Layout, Placement, Pose, SeenBox, Status, DUMMY_MODEL};

/// How the seen box is taken and compared (`[track.seen]`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SeenParams {
    /// Points within the model's box grown by this count (m): a creep of up to
    /// this still shows both ends. Default 0.12.
    pub grow_m: f64,
    /// Points this close above the model's base are left out (floor contact, m). Default 0.05.
    pub base_clearance_m: f64,
    /// This share of the points is left out at each end of every axis (strays). Default 0.01.
    pub trim: f64,
    /// Fewer points than this give no box. Default 50.
    pub min_points: usize,
    /// Bounds that moved less than this are still; both ends of an axis must
    /// agree within it for a move (m). Default 0.015.
    pub tolerance_m: f64,
    /// The points' box overrides a pose found by ICP only when that pose
    /// turned the model by at most this (degrees): a turn changes the box. Default 2.
    pub max_turn_deg: f64,
    /// A pose ICP found at most this far from the last one is put back when
    /// the points do not show the move: the slide of a model that only
    /// resembles the machine, where the middle of the points' box stayed
    /// within `tolerance_m` though its ends are seen otherwise (m). Default 0.04.
    pub max_slide_m: f64,
}

impl Default for SeenParams {
    fn default() -> Self {
        SeenParams {
            grow_m: 0.12,
            base_clearance_m: 0.05,
            trim: 0.01,
            min_points: 50,
            tolerance_m: 0.015,
            max_turn_deg: 2.0,
            max_slide_m: 0.04,
        }
    }
}

/// The box of the scan's object points around `entry` placed at `pose`, in
/// the model's frame; `None` when too few points stand there.
pub fn seen_at(
    cloud: &PointCloud,
    index: &CropIndex,
    entry: &ModelEntry,
    pose: &Pose,
    params: &TrackParams,
) -> Option<SeenBox> {
    let (rc, world_from_region) = crop_around(cloud, index, entry, pose, params).ok()?;
    let p = &params.seen;
    let model_from_region = pose.0.inverse() * world_from_region;
    let (lo, hi) = (entry.min, entry.max);
    let inside: Vec<[f64; 3]> = rc
        .points
        .iter()
        .map(|q| {
            let m =
                model_from_region * nalgebra::Point3::new(q[0] as f64, q[1] as f64, q[2] as f64);
            [m.x, m.y, m.z]
        })
        .filter(|m| {
            (0..2).all(|k| m[k] >= lo[k] - p.grow_m && m[k] <= hi[k] + p.grow_m)
                && m[2] >= lo[2] + p.base_clearance_m
                && m[2] <= hi[2] + p.grow_m
        })
        .collect();
    SeenBox::of(&inside, p.trim, p.min_points)
}

/// Sets every placement's `seen_m` from `cloud` (site frame): dummies, and
/// facilities the scan did not see, get none.
pub fn observe(cloud: &PointCloud, layout: &mut Layout, bank: &ModelBank, params: &TrackParams) {
    let index = CropIndex::build(cloud, params.crop_cell_m);
    for p in layout.placements.iter_mut() {
        p.seen_m = observed(cloud, &index, p, bank, params);
    }
}

fn observed(
    cloud: &PointCloud,
    index: &CropIndex,
    p: &Placement,
    bank: &ModelBank,
    params: &TrackParams,
) -> Option<SeenBox> {
    if p.model == DUMMY_MODEL || matches!(p.status, Status::NotObserved | Status::Dummy) {
        return None;
    }
    let entry = bank.entries().iter().find(|e| e.name == p.model)?;
    seen_at(cloud, index, entry, &p.pose(), params)
}
