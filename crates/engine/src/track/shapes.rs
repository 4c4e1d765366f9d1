//! Placements and model shapes the tracking steps share: a registration
//! outcome as a placement, a model's box and samples (or a dummy's box), and
//! the rule that a pose change the surface does not show is no change.

use crate::register::bank::{Levels, ModelBank, ModelEntry};
use crate::register::layout::to_layout;
use scan2twin_geom::layout::{Layout, Placement, ScanRef, Status};

use super::TrackParams;
use crate::register::symmetry::surface_motion_m;

/// A registration outcome as a placement (its facility id still to be set).
pub(super) fn placement_of(
    out: &crate::register::pipeline::RegionOutcome,
    bank: &ModelBank,
    score: &crate::register::score::ScoreParams,
) -> Option<Placement> {
    let mut one = to_layout(
        std::slice::from_ref(out),
        |i| {
            let e = &bank.entries()[i];
            [e.length_m, e.width_m, e.height_m]
        },
        score,
        ScanRef::default(),
    );
    one.placements.pop()
}

/// A facility found again with the same model whose surface did not move (a
/// symmetric bin found turned by 180° in the search, say) keeps its last pose, as
/// step 1 does: a change the surface does not show is no change.
pub(super) fn keep_unmoved_poses(
    placements: &mut [Placement],
    previous: &Layout,
    bank: &ModelBank,
    params: &TrackParams,
) {
    for p in placements.iter_mut() {
        if p.status == Status::NotObserved {
            continue;
        }
        let Some(before) = previous.facility(&p.facility) else {
            continue;
        };
        if before.model != p.model || before.status == Status::NotObserved {
            continue;
        }
        let Some(i) = bank.entries().iter().position(|e| e.name == p.model) else {
            continue;
        };
        let Ok(model) = bank.prepared(i, Levels::for_size(bank.entries()[i].diagonal_m())) else {
            continue;
        };
        let delta = before.pose().0.inverse() * p.pose().0;
        let moved = surface_motion_m(&model.pyramid.levels[1], &model.pyramid.levels[2], &delta);
        if moved < params.same_surface_m {
            // The previous pose exactly as it was written, not re-derived.
            p.world_from_model = before.world_from_model;
            p.position_mm = before.position_mm;
            p.yaw_deg = before.yaw_deg;
        }
    }
}

/// The box (model frame) of a placement's model: the bank's entry, or for a
/// dummy its box of `extent_m` (footprint centre on the floor).
pub(super) fn box_of(p: &Placement, bank: &ModelBank) -> Option<ModelEntry> {
    if let Some(e) = bank.entries().iter().find(|e| e.name == p.model) {
        return Some(e.as_ref().clone());
    }
    if p.status != Status::Dummy {
        return None;
    }
    let [l, w, h] = p.extent_m;
    if !(l > 0.0 && w > 0.0 && h > 0.0) {
        return None;
    }
    Some(ModelEntry {
        name: p.model.clone(),
        length_m: l,
        width_m: w,
        height_m: h,
        footprint_yaw_deg: 0.0,
        min: [-0.5 * l, -0.5 * w, 0.0],
        max: [0.5 * l, 0.5 * w, h],
        partial: false,
    })
}

/// The box ([`box_of`]) and surface samples (model frame) of a placement's
/// model: the bank's middle level, or for a dummy its box's sides and top
/// sampled every `dummy_step_m` or a little less.
pub(super) fn shape_of(
    p: &Placement,
    bank: &ModelBank,
    dummy_step_m: f64,
) -> Option<(ModelEntry, Vec<[f32; 3]>)> {
    let entry = box_of(p, bank)?;
    if let Some(i) = bank.entries().iter().position(|e| e.name == p.model) {
        let model = bank
            .prepared(i, Levels::for_size(entry.diagonal_m()))
            .ok()?;
        return Some((entry, model.pyramid.levels[1].points.clone()));
    }
    let [l, w, h] = p.extent_m;
    // The box's four sides and top on a grid.
    let step = dummy_step_m;
    let grid = |a: f64, b: f64| -> Vec<(f64, f64)> {
        let (na, nb) = ((a / step).ceil() as usize, (b / step).ceil() as usize);
        (0..=na)
            .flat_map(|i| {
                (0..=nb).map(move |j| {
                    (
                        a * i as f64 / na.max(1) as f64,
                        b * j as f64 / nb.max(1) as f64,
                    )
                })
            })
            .collect()
    };
    let mut s = Vec::new();
    for (u, z) in grid(l, h) {
        s.push([(u - 0.5 * l) as f32, (-0.5 * w) as f32, z as f32]);
        s.push([(u - 0.5 * l) as f32, (0.5 * w) as f32, z as f32]);
    }
    for (v, z) in grid(w, h) {
        s.push([(-0.5 * l) as f32, (v - 0.5 * w) as f32, z as f32]);
        s.push([(0.5 * l) as f32, (v - 0.5 * w) as f32, z as f32]);
    }
    for (u, v) in grid(l, w) {
        s.push([(u - 0.5 * l) as f32, (v - 0.5 * w) as f32, h as f32]);
    }
    Some((entry, s))
}
