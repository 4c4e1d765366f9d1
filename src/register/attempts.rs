//! The attempts at one region: a first registration (the size preselection's
//! candidates, with the coarse phase's early exits), again without the early
//! exits when the fit does not hold what they trusted, and with the models
//! smaller than the view when nothing fits at all; and when still nothing
//! fits, a loose region in 6 DOF through the places its candidates are found
//! at ([`super::loose`]).

use super::bank::ModelBank;
use super::candidates::preselect_smaller;
use super::icp::Dof;
use super::per_region::{register_once, RegionAt};
use super::pipeline::{RegionOutcome, RegisterParams};
use super::region::RegionCloud;
use super::score::Verdict;

/// Registers one region. The coarse phase's early exits
/// (`schedule.settled_fitness`) trust a pose that explains the region's coarse
/// and middle levels; when the fine result then explains less than that (a
/// long rack slid along itself from a footprint guess: the middle level cannot
/// tell 8 cm), or too little of the model is seen to place it, the region is
/// registered again without them and the better outcome kept. When nothing
/// fits, the models smaller than the view are tried too ([`with_smaller_models`]).
pub(super) fn register_one(
    rc: &RegionCloud,
    at: &RegionAt,
    bank: &ModelBank,
    params: &RegisterParams,
    also: &[usize],
) -> RegionOutcome {
    let out = register_one_pass(rc, at, bank, params, also);
    let out = with_smaller_models(out, rc, at, bank, params, also);
    if out.verdict != Verdict::Dummy {
        return out;
    }
    // Nothing fits the region as it stands: in 6 DOF it may hold far more
    // than its object (a loose region), searched at the candidates' scale.
    match super::loose::register_loose(rc, at, bank, params, also) {
        Some(loose) if loose.verdict != Verdict::Dummy => loose,
        _ => out,
    }
}

/// [`register_one`] with the models the size preselection chose (and `also`).
fn register_one_pass(
    rc: &RegionCloud,
    at: &RegionAt,
    bank: &ModelBank,
    params: &RegisterParams,
    also: &[usize],
) -> RegionOutcome {
    let (first, settled) = register_once(rc, at, bank, params, also);
    let settled_fitness = params.schedule.settled_fitness;
    let best = |o: &RegionOutcome| o.candidates.first().map(|c| c.fit);
    // Held: the fit explains what the early exit trusted, and enough of the
    // model is seen to place it (a cell turned by 90° fits its fence, not its robot).
    let held = first.verdict == Verdict::Placed
        && best(&first).is_some_and(|f| f.fitness >= settled_fitness);
    if !settled || held || params.dof == Dof::Six {
        return first;
    }
    let mut full = *params;
    full.schedule.settled_fitness = f64::INFINITY;
    full.schedule.retry = true;
    let turns = full
        .schedule
        .retry_yaw_offsets_deg
        .iter()
        .filter(|a| **a != 0.0)
        .count();
    full.coarse_hypotheses *= 1 + 2 * turns;
    let (second, _) = register_once(rc, at, bank, &full, also);
    let score = |o: &RegionOutcome| best(o).map_or(0.0, |f| f.score());
    tracing::debug!(
        settled_score = score(&first),
        full_score = score(&second),
        "region registered again without the early exits"
    );
    if score(&second) > score(&first) {
        second
    } else {
        first
    }
}

/// When nothing as big as the view fits it (`out` a dummy), the region is
/// registered once more with the models smaller than the view too
/// ([`preselect_smaller`]): a bucket that touches a shelf, or a person's
/// rough box, makes the view bigger than its machine. The better outcome is
/// kept only when it places a model.
fn with_smaller_models(
    out: RegionOutcome,
    rc: &RegionCloud,
    at: &RegionAt,
    bank: &ModelBank,
    params: &RegisterParams,
    also: &[usize],
) -> RegionOutcome {
    if out.verdict != Verdict::Dummy || params.forced_model.is_some() || params.dof == Dof::Six {
        return out;
    }
    let smaller: Vec<usize> = preselect_smaller(
        &rc.descriptor,
        at.bounds.extent(),
        bank.entries(),
        &params.candidates,
    )
    .into_iter()
    .filter(|&i| bank.in_service(i) && !also.contains(&i))
    .collect();
    if smaller.is_empty() {
        return out;
    }
    let tried: Vec<usize> = also.iter().chain(&smaller).copied().collect();
    let mut second = register_one_pass(rc, at, bank, params, &tried);
    let score = |o: &RegionOutcome| o.candidates.first().map_or(0.0, |c| c.fit.score());
    if second.verdict == Verdict::Dummy || score(&second) <= score(&out) {
        return out;
    }
    let names: Vec<&str> = smaller
        .iter()
        .map(|&i| bank.entries()[i].name.as_str())
        .collect();
    tracing::info!(
        model = %second.candidates[0].model,
        tried = ?names,
        "no model as big as the view fits it: a smaller one is placed (the view holds more than its machine)"
    );
    // Tried because of the view, not asked for.
    second.asked.retain(|n| !names.contains(&n.as_str()));
    second
}
