//! From region outcomes to a [`Layout`]: facility ids, statuses, the contract's fields.

use super::pipeline::{CandidateFit, RegionOutcome};
use super::score::Verdict;
use crate::layout::{CandidateScore, FacilityId, Layout, Placement, Pose, ScanRef, Status};

impl From<&CandidateFit> for CandidateScore {
    fn from(c: &CandidateFit) -> Self {
        CandidateScore {
            model: c.model.clone(),
            rmse_m: c.fit.rmse_m,
            fitness: c.fit.fitness,
            coverage: c.fit.coverage,
        }
    }
}

/// The model name of a dummy placement (a box of the region's size).
pub const DUMMY_MODEL: &str = "dummy";

/// One placement per region, facility ids `F-0001`… in region order.
pub fn to_layout(
    outcomes: &[RegionOutcome],
    extents: impl Fn(usize) -> [f64; 3],
    scan: ScanRef,
) -> Layout {
    let placements = outcomes
        .iter()
        .enumerate()
        .map(|(k, o)| {
            let facility = FacilityId(k as u32 + 1).to_string();
            let mut p = match (o.verdict, o.candidates.first()) {
                (Verdict::Dummy, _) | (_, None) => {
                    let mut p = Placement::new(
                        facility,
                        DUMMY_MODEL.into(),
                        Status::Dummy,
                        &Pose(o.box_world_from_model),
                        o.box_extent_m,
                    );
                    if let Some(best) = o.candidates.first() {
                        p.rmse_m = best.fit.rmse_m;
                        p.fitness = best.fit.fitness;
                        p.coverage = best.fit.coverage;
                    }
                    p
                }
                (verdict, Some(best)) => {
                    let status = if verdict == Verdict::Placed {
                        Status::Placed
                    } else {
                        Status::Uncertain
                    };
                    let mut p = Placement::new(
                        facility,
                        best.model.clone(),
                        status,
                        &Pose(best.world_from_model),
                        extents(best.model_index),
                    );
                    p.rmse_m = best.fit.rmse_m;
                    p.fitness = best.fit.fitness;
                    p.coverage = best.fit.coverage;
                    p
                }
            };
            p.region = o.region.clone();
            p.candidates = o.candidates.iter().map(CandidateScore::from).collect();
            p
        })
        .collect();
    Layout {
        scan,
        placements,
        ..Layout::default()
    }
}
