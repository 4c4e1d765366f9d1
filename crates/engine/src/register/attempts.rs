//! The attempts at one region: a first registration (the size preselection's
//! candidates, with the coarse phase's early exits), again without the early
//! exits when the fit does not hold what they trusted, and with the models
//! ranked next, those smaller than the view and those sized for its upper
//! part when nothing fits at all; and
//! when still nothing fits, a loose region in 6 DOF through the places its
//! candidates are found at ([`super::loose`]).

use super::candidates::{preselect, preselect_smaller, CandidateParams, Shapes};
use super::outcome::{sort_fits, RegionAt, RegionOutcome};
use super::params::RegisterParams;
use super::per_region::register_once;
use super::region::{Descriptor, RegionCloud};
use super::score::{decide, Fit, Verdict};
use crate::fit::bank::ModelBank;
use crate::fit::descriptor::describe;
use crate::fit::icp::Dof;
use scan2twin_geom::model::descriptor::ShapeDescriptor;

/// Registers one region. The coarse phase's early exits
/// (`schedule.settled_fitness`) trust a pose that explains the region's coarse
/// and middle levels; when the fine result then explains less than that (a
/// long rack slid along itself from a footprint guess: the middle level cannot
/// tell 8 cm), or too little of the model is seen to place it, the region is
/// registered again without them and the better outcome kept. When nothing
/// fits, the models ranked next and those smaller than the view are tried
/// too ([`widened`]).
pub(super) fn register_one(
    rc: &RegionCloud,
    at: &RegionAt,
    bank: &ModelBank,
    params: &RegisterParams,
    also: &[usize],
) -> RegionOutcome {
    let out = register_one_pass(rc, at, bank, params, also);
    let out = widened(out, rc, at, bank, params, also);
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

/// When nothing the preselection chose fits (`out` a dummy), the region is
/// registered once more with the models ranked next by size and shape (a
/// library of near-duplicates fills the best K with one family's variants,
/// and a view that holds more than its machine ranks its own model low) and
/// with the models smaller than the view ([`preselect_smaller`]: a bucket
/// that touches a shelf, or a person's rough box, makes the view bigger than
/// its machine), and with the models sized for the view's upper part when
/// that is clearly smaller ([`upper_view`]). Only those new models are
/// registered; their fits join the first pass's and the decision is taken
/// again over all of them.
fn widened(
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
    let k = params.candidates.top_k;
    let tried = |i: usize| {
        let name = &bank.entries()[i].name;
        also.contains(&i) || out.considered.contains(name) || out.asked.contains(name)
    };
    let view = ShapeDescriptor::of_points(&rc.points, rc.floor_z);
    let shapes = Some(Shapes {
        region: &view,
        models: bank.shapes(),
    });
    let wide = CandidateParams {
        top_k: 2 * k,
        ..params.candidates
    };
    let extent = at.bounds.extent();
    let next = preselect(&rc.descriptor, extent, bank.entries(), shapes, &wide);
    let smaller = preselect_smaller(&rc.descriptor, extent, bank.entries(), &params.candidates);
    let upper = upper_view(rc, &params.candidates).map_or_else(Vec::new, |up| {
        preselect(&up, extent, bank.entries(), None, &params.candidates)
    });
    let mut new: Vec<usize> = Vec::new();
    for i in next.into_iter().chain(smaller).chain(upper) {
        if bank.in_service(i) && !tried(i) && !new.contains(&i) {
            new.push(i);
        }
    }
    if new.is_empty() {
        return out;
    }
    let at_new = RegionAt {
        models: Some(&new),
        ..*at
    };
    let second = register_one_pass(rc, &at_new, bank, params, &[]);
    let merged = merge(out, second, bank, params);
    if merged.verdict != Verdict::Dummy {
        let names: Vec<&str> = new
            .iter()
            .map(|&i| bank.entries()[i].name.as_str())
            .collect();
        if names.contains(&merged.candidates[0].model.as_str()) {
            tracing::info!(
                model = %merged.candidates[0].model,
                tried = ?names,
                "none of the best {k} candidates by size fits the view: a model ranked next, smaller than the view or sized for its upper part, is placed"
            );
        }
    }
    merged
}

/// The view's part above [`CandidateParams::upper_view_from_share`] of its
/// height (a third by default), when its footprint is
/// clearly smaller than the whole view's: a low neighbour within the join gap
/// (a table against a rack, a pallet beside a machine) widens the view to
/// both, and among a large library's many models smaller than that view the
/// tall machine's own is not among the nearest in size — but its upper part
/// stands alone (a 3.92 × 0.88 m shelf with a table against it is seen
/// 3.93 × 1.88 m, and 3.93 × 0.89 m above 0.8 m).
fn upper_view(rc: &RegionCloud, params: &CandidateParams) -> Option<Descriptor> {
    let whole = &rc.descriptor;
    let cut_z = rc.floor_z + params.upper_view_from_share * whole.height_m;
    let upper: Vec<[f32; 3]> = rc
        .points
        .iter()
        .filter(|p| f64::from(p[2]) > cut_z)
        .copied()
        .collect();
    if upper.len() < params.upper_view_min_points {
        return None;
    }
    let up = describe(&upper, rc.floor_z);
    let area = |d: &Descriptor| d.length_m * d.width_m;
    (area(&up) <= params.upper_view_area_share * area(whole)).then_some(up)
}

/// The first pass's outcome with a second pass's candidates (models it had
/// not tried) joined and the decision taken again.
fn merge(
    first: RegionOutcome,
    second: RegionOutcome,
    bank: &ModelBank,
    params: &RegisterParams,
) -> RegionOutcome {
    let mut out = first;
    let new = second.considered;
    out.candidates.extend(second.candidates);
    sort_fits(&mut out.candidates);
    let sorted: Vec<Fit> = out.candidates.iter().map(|c| c.fit).collect();
    out.verdict = decide(&sorted, &params.score);
    out.set_aside.retain(|(m, _)| !new.contains(m));
    out.considered.extend(new);
    let untried = bank
        .entries()
        .iter()
        .enumerate()
        .filter(|(i, e)| {
            bank.in_service(*i) && !out.considered.contains(&e.name) && !out.asked.contains(&e.name)
        })
        .count();
    out.set_aside_more = untried.saturating_sub(out.set_aside.len());
    let (a, b) = (&mut out.stage_secs, second.stage_secs);
    a.preselect += b.preselect;
    a.region += b.region;
    a.models += b.models;
    a.coarse += b.coarse;
    a.fine += b.fine;
    out
}
