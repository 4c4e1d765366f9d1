//! From region outcomes to a [`Layout`]: facility ids, statuses, the contract's fields.

use super::outcome::{CandidateFit, RegionOutcome};
use super::score::{ScoreParams, Verdict};
use scan2twin_geom::layout::{
    CandidateScore, FacilityId, Layout, Placement, Pose, ScanRef, Status,
};

impl From<&CandidateFit> for CandidateScore {
    fn from(c: &CandidateFit) -> Self {
        CandidateScore {
            model: c.model.clone(),
            rmse_m: c.fit.rmse_m,
            fitness: c.fit.fitness,
            coverage: c.fit.coverage,
            rejected: None,
        }
    }
}

/// Why a region's placement is a dummy or uncertain (`None` when placed).
fn reason(o: &RegionOutcome, score: &ScoreParams) -> Option<String> {
    let best = o.candidates.first();
    match (o.verdict, best) {
        (Verdict::Placed, _) => None,
        (_, None) if o.considered.is_empty() => Some(match o.set_aside.first() {
            Some((model, why)) => format!(
                "no library model has the size of the view; the nearest, {model}, was set aside: {why}"
            ),
            None => "no library model to try".into(),
        }),
        (_, None) => Some(format!(
            "no candidate reached a fit ({} tried: {})",
            o.considered.len(),
            o.considered.join(", ")
        )),
        (Verdict::Dummy, Some(b)) => Some(format!(
            "no library model fits: the best, {}, explains {:.0} % of the points (at least {:.0} % needed)",
            b.model,
            b.fit.fitness * 100.0,
            score.min_fitness * 100.0
        )),
        (Verdict::Uncertain, Some(b)) => Some(match o.candidates.get(1) {
            Some(r) if r.fit.score() >= b.fit.score() * (1.0 - score.close_share) => format!(
                "a close second candidate: {} scores {:.3} against {:.3} for {}",
                r.model,
                r.fit.score(),
                b.fit.score(),
                b.model
            ),
            _ => format!(
                "too little of the model seen: coverage {:.2} (at least {:.2} for placed)",
                b.fit.coverage, score.min_coverage
            ),
        }),
    }
}

pub use scan2twin_geom::layout::DUMMY_MODEL;

/// One placement per region, facility ids `F-0001`… in region order.
pub fn to_layout(
    outcomes: &[RegionOutcome],
    extents: impl Fn(usize) -> [f64; 3],
    score: &ScoreParams,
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
            let listed = o.set_aside.len();
            p.candidates
                .extend(o.set_aside.iter().enumerate().map(|(k, (model, why))| {
                    // The last one listed also says how many were not.
                    let why = if k + 1 == listed && o.set_aside_more > 0 {
                        format!(
                        "{why}; {} more models were set aside by size or shape and are not listed",
                        o.set_aside_more
                    )
                    } else {
                        why.clone()
                    };
                    CandidateScore {
                        model: model.clone(),
                        rmse_m: 0.0,
                        fitness: 0.0,
                        coverage: 0.0,
                        rejected: Some(why),
                    }
                }));
            p.reason = reason(o, score);
            p
        })
        .collect();
    Layout {
        scan,
        placements,
        ..Layout::default()
    }
}
