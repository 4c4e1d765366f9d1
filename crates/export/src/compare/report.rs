//! What `compare` reports: per facility its kind and deviation, the counts,
//! and the KPIs of plan and as-is side by side. This is the JSON of
//! `compare --out REPORT.json` (docs/compare.md).

use serde::Serialize;

use scan2twin_geom::layout::{Placement, Pose};

use super::super::kpis::Kpis;
use super::matching::MatchedBy;
use super::plan::PlanFormat;

/// What became of one facility.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EntryKind {
    /// Where the plan has it, within the tolerances.
    Matched,
    /// The plan's facility, farther from its planned pose than a tolerance.
    Deviates,
    /// Planned, not there.
    Missing,
    /// There, not in the plan.
    Unplanned,
    /// Where the plan has one model (or under its id) stands another.
    OtherModel,
}

/// A pose as planners read it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlacedAt {
    pub position_mm: [f64; 3],
    pub yaw_deg: f64,
}

impl PlacedAt {
    pub fn of(pose: &Pose) -> PlacedAt {
        PlacedAt {
            position_mm: pose.translation().map(|v| v * 1000.0),
            yaw_deg: pose.yaw_deg(),
        }
    }
}

/// How far the as-is pose is from the planned one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Deviation {
    /// As-is model origin minus planned, site frame (mm).
    pub offset_mm: [f64; 3],
    /// Length of `offset_mm`.
    pub translation_mm: f64,
    /// As-is yaw minus planned, (−180, 180] (degrees, counter-clockwise).
    pub yaw_deg: f64,
    /// The whole relative rotation's angle (equals |yaw| for upright poses).
    pub rotation_deg: f64,
}

/// One line of the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Entry {
    pub kind: EntryKind,
    /// The as-is facility's id (the plan's for a missing one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub facility: Option<String>,
    /// The id the plan gives, when it gives one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub planned_facility: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub planned_model: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub matched_by: Option<MatchedBy>,
    /// Where the planned facility is in the plan's file (`row 5`, `INSERT 2A`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub planned: Option<PlacedAt>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub as_is: Option<PlacedAt>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub deviation: Option<Deviation>,
}

/// How many facilities of each kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Summary {
    pub matched: usize,
    pub deviates: usize,
    pub missing: usize,
    pub unplanned: usize,
    pub other_model: usize,
}

/// As-is minus planned of the KPIs planners watch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct KpiDelta {
    pub occupied_area_m2: f64,
    /// `null` when either side has no floor area.
    pub floor_utilisation: Option<f64>,
    /// `null` when either side has fewer than two facilities.
    pub min_clearance_m: Option<f64>,
    /// Pairs below the aisle width, as-is minus planned.
    pub below_min_clearance: i64,
}

/// The KPIs of both sides on the same floor, and their difference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KpiComparison {
    pub planned: Kpis,
    pub as_is: Kpis,
    pub delta: KpiDelta,
}

impl KpiComparison {
    pub fn new(planned: Kpis, as_is: Kpis) -> KpiComparison {
        let both = |a: Option<f64>, b: Option<f64>| Some(a? - b?);
        let delta = KpiDelta {
            occupied_area_m2: as_is.occupied_area_m2 - planned.occupied_area_m2,
            floor_utilisation: both(as_is.floor_utilisation, planned.floor_utilisation),
            min_clearance_m: both(
                as_is.min_clearance.as_ref().map(|c| c.clearance_m),
                planned.min_clearance.as_ref().map(|c| c.clearance_m),
            ),
            below_min_clearance: as_is.below_min_clearance.len() as i64
                - planned.below_min_clearance.len() as i64,
        };
        KpiComparison {
            planned,
            as_is,
            delta,
        }
    }
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// The plan's file, its format and the unit its coordinates were read in.
    pub planned: String,
    pub plan_format: PlanFormat,
    pub plan_unit: String,
    /// The as-is layout's file.
    pub as_is: String,
    pub tolerance_mm: f64,
    pub tolerance_deg: f64,
    pub summary: Summary,
    /// Planned facilities in the plan's order, then the unplanned in the layout's.
    pub facilities: Vec<Entry>,
    pub kpis: KpiComparison,
}

/// The deviation of `as_is` from `planned`, choosing among the poses the as-is
/// model's symmetry makes equivalent (`symmetry_deg` about its box centre) the
/// one nearest the plan's turn: a scan cannot tell them apart.
pub fn deviation(planned: &Pose, as_is: &Placement) -> Deviation {
    let pose = as_is.pose();
    let centre = as_is.box_centre_m.unwrap_or([0.0; 3]);
    let turns = match as_is.symmetry_deg {
        Some(s) if s > 0.0 && s < 360.0 => (360.0 / s).round().max(1.0) as usize,
        _ => 1,
    };
    let step_deg = 360.0 / turns as f64;
    let about_centre = |k: usize| {
        let to = Pose::from_xyz_yaw(centre, 0.0);
        let turn = Pose::from_xyz_yaw([0.0; 3], k as f64 * step_deg);
        pose.compose(&to).compose(&turn).compose(&to.inverse())
    };
    let best = (0..turns)
        .map(about_centre)
        .min_by(|a, b| {
            wrap_deg(a.yaw_deg() - planned.yaw_deg())
                .abs()
                .total_cmp(&wrap_deg(b.yaw_deg() - planned.yaw_deg()).abs())
        })
        .unwrap_or(pose);
    let (a, p) = (best.translation(), planned.translation());
    let offset_mm = [0, 1, 2].map(|k| (a[k] - p[k]) * 1000.0);
    Deviation {
        offset_mm,
        translation_mm: offset_mm.iter().map(|v| v * v).sum::<f64>().sqrt(),
        yaw_deg: wrap_deg(best.yaw_deg() - planned.yaw_deg()),
        rotation_deg: planned.rotation_to_deg(&best),
    }
}

/// An angle in (−180, 180].
pub fn wrap_deg(a: f64) -> f64 {
    let w = a.rem_euclid(360.0);
    if w > 180.0 {
        w - 360.0
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scan2twin_geom::layout::Status;

    #[test]
    fn a_half_turned_symmetric_box_does_not_deviate() {
        let planned = Pose::from_xyz_yaw([1.0, 2.0, 0.0], 10.0);
        // A 2 × 1 m box whose origin is a corner: its centre is (1, 0.5) in its frame.
        let centre = planned.apply([1.0, 0.5, 0.0]);
        let flipped = Pose::from_xyz_yaw([0.0; 3], 190.0);
        let origin = [
            centre[0] - flipped.apply([1.0, 0.5, 0.0])[0],
            centre[1] - flipped.apply([1.0, 0.5, 0.0])[1],
            0.0,
        ];
        let mut p = Placement::new(
            "F-1".into(),
            "box".into(),
            Status::Placed,
            &Pose::from_xyz_yaw(origin, 190.0),
            [2.0, 1.0, 1.0],
        );
        p.box_centre_m = Some([1.0, 0.5, 0.5]);
        let d = deviation(&planned, &p);
        assert!(
            d.rotation_deg > 179.0,
            "without symmetry it is a half turn: {d:?}"
        );
        p.symmetry_deg = Some(180.0);
        let d = deviation(&planned, &p);
        assert!(d.translation_mm < 1e-6 && d.rotation_deg < 1e-6, "{d:?}");
    }

    #[test]
    fn a_move_and_a_turn_are_reported_as_made() {
        let planned = Pose::from_xyz_yaw([1.0, 2.0, 0.0], 179.0);
        let p = Placement::new(
            "F-1".into(),
            "m".into(),
            Status::Placed,
            &Pose::from_xyz_yaw([1.3, 1.9, 0.0], -178.0),
            [1.0; 3],
        );
        let d = deviation(&planned, &p);
        assert!((d.offset_mm[0] - 300.0).abs() < 1e-6 && (d.offset_mm[1] + 100.0).abs() < 1e-6);
        assert!(
            (d.yaw_deg - 3.0).abs() < 1e-9 && (d.rotation_deg - 3.0).abs() < 1e-9,
            "{d:?}"
        );
    }
}
