//! A region's candidates: the forced model, the models given, or the size
//! (and shape) preselection ([`super::candidates`]); the models asked for on
//! top; and those set aside, listed with why.

use super::candidates::{preselect, preselect_any_orientation, set_aside, Shapes};
use super::outcome::RegionAt;
use super::params::RegisterParams;
use super::region::RegionCloud;
use crate::fit::bank::ModelBank;
use crate::fit::icp::Dof;
use scan2twin_geom::model::descriptor::ShapeDescriptor;

/// The models a region tries and those it lists as set aside.
pub(super) struct Chosen {
    /// Bank indices to try: the preselection's in service, then those asked for.
    pub(super) chosen: Vec<usize>,
    /// The names of the models tried only because they were asked for.
    pub(super) asked: Vec<String>,
    /// Models set aside, with why.
    pub(super) set_aside: Vec<(String, String)>,
    /// Models in service neither tried nor listed.
    pub(super) set_aside_more: usize,
}

/// The candidates of a region: the forced model, the models given, or the
/// size (and shape) preselection; then the models `also` asked for.
pub(super) fn choose_candidates(
    rc: &RegionCloud,
    at: &RegionAt,
    bank: &ModelBank,
    params: &RegisterParams,
    also: &[usize],
) -> Chosen {
    let (preselected, aside) = preselected(rc, at, bank, params);
    let mut chosen: Vec<usize> = preselected
        .into_iter()
        .filter(|&i| bank.in_service(i))
        .collect();
    let mut asked = Vec::new();
    for &i in also {
        if i < bank.entries().len() && !chosen.contains(&i) {
            chosen.push(i);
            asked.push(bank.entries()[i].name.clone());
        }
    }
    let set_aside: Vec<(String, String)> = aside
        .into_iter()
        .filter(|(i, _)| bank.in_service(*i) && !chosen.contains(i))
        .map(|(i, why)| (bank.entries()[i].name.clone(), why))
        .collect();
    // The models in service neither tried nor listed (retired ones are neither
    // candidates nor set aside): the placement says how many.
    let set_aside_more = match params.forced_model {
        Some(_) => 0,
        None => (0..bank.entries().len())
            .filter(|&i| bank.in_service(i) && !chosen.contains(&i))
            .count()
            .saturating_sub(set_aside.len()),
    };
    Chosen {
        chosen,
        asked,
        set_aside,
        set_aside_more,
    }
}

/// The models to try (bank indices) and those set aside with why, before
/// what is out of service or asked for is considered.
fn preselected(
    rc: &RegionCloud,
    at: &RegionAt,
    bank: &ModelBank,
    params: &RegisterParams,
) -> (Vec<usize>, Vec<(usize, String)>) {
    let (desc, bounds) = (rc.descriptor, at.bounds);
    match (params.forced_model, at.models, params.dof) {
        (Some(i), _, _) => (vec![i], Vec::new()),
        (None, Some(models), _) => (models.to_vec(), Vec::new()),
        (None, None, Dof::Four) => {
            let view = ShapeDescriptor::of_points(&rc.points, rc.floor_z);
            let shapes = Some(Shapes {
                region: &view,
                models: bank.shapes(),
            });
            let chosen = preselect(
                &desc,
                bounds.extent(),
                bank.entries(),
                shapes,
                &params.candidates,
            );
            let (aside, _) = set_aside(
                &desc,
                bounds.extent(),
                bank.entries(),
                shapes,
                &params.candidates,
                &chosen,
                params.max_set_aside,
            );
            (chosen, aside)
        }
        (None, None, Dof::Six) => preselect_any_orientation(
            &desc,
            bounds.extent(),
            bank.entries(),
            &params.candidates,
            params.max_set_aside,
        ),
    }
}
