//! Candidate preselection: which library models could stand in a region.
//!
//! A scan sees only part of a machine, so the region's footprint and height are
//! lower bounds on the model's size; a model is a candidate when it is at least
//! as big as what was seen (within the tolerance) and no bigger than the region
//! box allows. Candidates are ranked by how closely their size matches, with
//! unseen size (model bigger than the observation) penalised half as much as a
//! model that is too small, and the top K are kept — the paper's filter + top-K.
//! What was seen is measured at the yaw where the model holds it best
//! ([`Descriptor::seen_in`]): a cell seen along its diagonal is not too long.
//!
//! In 6 DOF (objects in any orientation) footprint and height mean nothing:
//! [`preselect_any_orientation`] compares box diagonals instead — a model must
//! fit in the region, and ranks by how near its diagonal is to the view's — so
//! a loose region (clutter around, a person's rough box) never loses the model.

use super::bank::ModelEntry;
use super::region::Descriptor;

/// Settings of the preselection.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CandidateParams {
    /// How many candidates to register. Default 5 (the paper's).
    pub top_k: usize,
    /// Relative tolerance on each size (0.1 = ±10 %). Default 0.15.
    pub tolerance: f64,
    /// Extra room beyond the region box a model may take (m), for regions drawn tight. Default 0.1.
    pub region_slack_m: f64,
}

impl Default for CandidateParams {
    fn default() -> Self {
        CandidateParams {
            top_k: 5,
            tolerance: 0.15,
            region_slack_m: 0.1,
        }
    }
}

/// Indices into `models` of the best candidates, best first (ties by name).
/// `region_extent` is the region box's x, y, z size.
pub fn preselect(
    desc: &Descriptor,
    region_extent: [f64; 3],
    models: &[std::sync::Arc<ModelEntry>],
    params: &CandidateParams,
) -> Vec<usize> {
    let tol = params.tolerance;
    let region_xy_diag = region_extent[0].hypot(region_extent[1]) + params.region_slack_m;
    let mut ranked: Vec<(f64, usize)> = models
        .iter()
        .enumerate()
        .filter(|(_, m)| {
            let seen = desc.seen_in(m.length_m, m.width_m);
            let big_enough = m.length_m >= seen.length_m * (1.0 - tol) - 0.05
                && m.width_m >= seen.width_m * (1.0 - tol) - 0.05
                && m.height_m >= desc.height_m * (1.0 - tol) - 0.05;
            let fits = m.length_m <= region_xy_diag * (1.0 + tol)
                && m.width_m
                    <= region_extent[0].min(region_extent[1]).max(0.0) * (1.0 + tol)
                        + params.region_slack_m
                && m.height_m <= region_extent[2] * (1.0 + tol) + params.region_slack_m;
            big_enough && fits
        })
        .map(|(i, m)| (deviation(desc, m), i))
        .collect();
    ranked.sort_by(|a, b| {
        a.0.total_cmp(&b.0)
            .then_with(|| models[a.1].name.cmp(&models[b.1].name))
    });
    ranked.truncate(params.top_k);
    ranked.into_iter().map(|(_, i)| i).collect()
}

/// The models the size filter set aside that came closest to the view, at most
/// `max` of them, each with why (a model smaller than what was seen, or bigger
/// than the region allows) — so a placement says which models it never tried.
pub fn set_aside(
    desc: &Descriptor,
    region_extent: [f64; 3],
    models: &[std::sync::Arc<ModelEntry>],
    params: &CandidateParams,
    chosen: &[usize],
    max: usize,
) -> Vec<(usize, String)> {
    let tol = params.tolerance;
    let region_xy_diag = region_extent[0].hypot(region_extent[1]) + params.region_slack_m;
    let short = region_extent[0].min(region_extent[1]).max(0.0);
    let mut out: Vec<(f64, usize, String)> = models
        .iter()
        .enumerate()
        .filter(|(i, _)| !chosen.contains(i))
        .map(|(i, m)| {
            let fit = desc.seen_in(m.length_m, m.width_m);
            let seen = [fit.length_m, fit.width_m, desc.height_m];
            let size = [m.length_m, m.width_m, m.height_m];
            let names = ["length", "width", "height"];
            let small = (0..3).find(|&k| size[k] < seen[k] * (1.0 - tol) - 0.05);
            let reason = if let Some(k) = small {
                format!(
                    "smaller than the view: {} {:.2} m < {:.2} m seen (tolerance {:.0} %)",
                    names[k],
                    size[k],
                    seen[k],
                    tol * 100.0
                )
            } else if m.length_m > region_xy_diag * (1.0 + tol) {
                format!(
                    "longer than the region allows: {:.2} m > {:.2} m",
                    m.length_m, region_xy_diag
                )
            } else if m.width_m > short * (1.0 + tol) + params.region_slack_m {
                format!(
                    "wider than the region allows: {:.2} m > {:.2} m",
                    m.width_m, short
                )
            } else if m.height_m > region_extent[2] * (1.0 + tol) + params.region_slack_m {
                format!(
                    "taller than the region allows: {:.2} m > {:.2} m",
                    m.height_m, region_extent[2]
                )
            } else {
                format!("size ranks below the best {} candidates", params.top_k)
            };
            (deviation(desc, m), i, reason)
        })
        .collect();
    out.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    out.truncate(max);
    out.into_iter().map(|(_, i, r)| (i, r)).collect()
}

fn diagonal(size: [f64; 3]) -> f64 {
    (size[0] * size[0] + size[1] * size[1] + size[2] * size[2]).sqrt()
}

/// [`preselect`] for objects in any orientation (module doc); with the models
/// set aside (at most `max`), each with why.
pub fn preselect_any_orientation(
    desc: &Descriptor,
    region_extent: [f64; 3],
    models: &[std::sync::Arc<ModelEntry>],
    params: &CandidateParams,
    max: usize,
) -> (Vec<usize>, Vec<(usize, String)>) {
    let view = diagonal([desc.length_m, desc.width_m, desc.height_m.max(0.0)]);
    let room = diagonal(region_extent) * (1.0 + params.tolerance) + params.region_slack_m;
    let mut ranked: Vec<(f64, usize)> = Vec::new();
    let mut aside: Vec<(f64, usize, String)> = Vec::new();
    for (i, m) in models.iter().enumerate() {
        let d = diagonal([m.length_m, m.width_m, m.height_m]);
        let miss = (d - view).abs() / d.max(1e-6);
        if d > room {
            aside.push((
                miss,
                i,
                format!("larger than the region allows: diagonal {d:.2} m > {room:.2} m"),
            ));
        } else {
            ranked.push((miss, i));
        }
    }
    let order = |a: &(f64, usize), b: &(f64, usize)| {
        a.0.total_cmp(&b.0)
            .then_with(|| models[a.1].name.cmp(&models[b.1].name))
    };
    ranked.sort_by(order);
    for &(miss, i) in ranked.iter().skip(params.top_k) {
        aside.push((
            miss,
            i,
            format!("size ranks below the best {} candidates", params.top_k),
        ));
    }
    ranked.truncate(params.top_k);
    aside.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    aside.truncate(max);
    (
        ranked.into_iter().map(|(_, i)| i).collect(),
        aside.into_iter().map(|(_, i, why)| (i, why)).collect(),
    )
}

/// Relative size mismatch; height counts double (it is seen best).
fn deviation(desc: &Descriptor, m: &ModelEntry) -> f64 {
    let one = |observed: f64, model: f64| {
        let d = (model - observed) / model.max(1e-6);
        if d >= 0.0 {
            0.5 * d
        } else {
            -d
        }
    };
    let seen = desc.seen_in(m.length_m, m.width_m);
    one(seen.length_m, m.length_m)
        + one(seen.width_m, m.width_m)
        + 2.0 * one(desc.height_m, m.height_m)
}
