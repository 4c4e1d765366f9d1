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
//! When the region's and the models' shape descriptors are known (a library
//! stores one per model, [`scan2twin_geom::model::descriptor`]), the rank adds their
//! distance times [`CandidateParams::shape_weight`], so among many models of
//! about the same size (a 1 000-model library's variants and look-alikes) the
//! ones shaped like the view are fitted. Every model costs one comparison of a
//! few numbers; none is read before it is chosen.
//!
//! In 6 DOF (objects in any orientation) footprint and height mean nothing:
//! [`preselect_any_orientation`] compares box diagonals instead — a model must
//! fit in the region, and ranks by how near its diagonal is to the view's — so
//! a loose region (clutter around, a person's rough box) never loses the model.

use super::region::Descriptor;
use crate::fit::bank::ModelEntry;
use scan2twin_geom::model::descriptor::ShapeDescriptor;

/// The shape of what a region holds and of every model, when known: what
/// ranks candidates of the same size (module doc).
#[derive(Debug, Clone, Copy)]
pub struct Shapes<'a> {
    pub region: &'a ShapeDescriptor,
    /// Per model (the same order as the models), `None` when unknown.
    pub models: &'a [Option<ShapeDescriptor>],
}

impl Shapes<'_> {
    /// The shape distance of model `i` to the view; 0 when either is unknown.
    fn distance(&self, i: usize) -> f64 {
        match self.models.get(i) {
            Some(Some(m)) => self.region.distance(m),
            _ => 0.0,
        }
    }
}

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
    /// Weight of the shape descriptors' distance (0–1) in the rank, against
    /// the relative size mismatch; 0 ranks by size only. Default 0 (size
    /// only, as before descriptors): with 0.5 a 300-model library of
    /// near-duplicates chose a variant over the true model in 3 of 30 machines
    /// (README), so the weight is not on until that is solved.
    pub shape_weight: f64,
    /// A model may fall this much short of the view's length, width and height
    /// beyond the tolerance and still hold it (m): the view's mixed pixels and
    /// strays at its edges. Default 0.05.
    pub view_slack_m: f64,
    /// When nothing fits, the view's upper part is sized on its own
    /// ([`super::attempts`]): it starts at this share of the view's height
    /// above the floor (share). Default 1/3.
    pub upper_view_from_share: f64,
    /// … is a view of its own when its footprint is at most this share of the
    /// whole view's (share). Default 0.8.
    pub upper_view_area_share: f64,
    /// … and holds at least this many points. Default 200.
    pub upper_view_min_points: usize,
}

impl Default for CandidateParams {
    fn default() -> Self {
        CandidateParams {
            top_k: 5,
            tolerance: 0.15,
            region_slack_m: 0.1,
            shape_weight: 0.0,
            view_slack_m: 0.05,
            upper_view_from_share: 1.0 / 3.0,
            upper_view_area_share: 0.8,
            upper_view_min_points: 200,
        }
    }
}

/// Indices into `models` of the best candidates, best first (ties by name).
/// `region_extent` is the region box's x, y, z size.
pub fn preselect(
    desc: &Descriptor,
    region_extent: [f64; 3],
    models: &[std::sync::Arc<ModelEntry>],
    shapes: Option<Shapes<'_>>,
    params: &CandidateParams,
) -> Vec<usize> {
    let mut ranked: Vec<(f64, usize)> = models
        .iter()
        .enumerate()
        .filter(|(_, m)| big_enough(desc, m, params) && fits_region(m, region_extent, params))
        .map(|(i, m)| (rank(desc, m, shapes, i, params), i))
        .collect();
    best_k(&mut ranked, models, params.top_k)
}

/// The models the region's box holds that are smaller than what was seen,
/// nearest in size first, at most `top_k`: what a view that holds more than
/// its machine (a bucket against a shelf, clutter in a rough region) is
/// registered with when no model as big as the view fits.
pub fn preselect_smaller(
    desc: &Descriptor,
    region_extent: [f64; 3],
    models: &[std::sync::Arc<ModelEntry>],
    params: &CandidateParams,
) -> Vec<usize> {
    let mut ranked: Vec<(f64, usize)> = models
        .iter()
        .enumerate()
        .filter(|(_, m)| !big_enough(desc, m, params) && fits_region(m, region_extent, params))
        .map(|(i, m)| (deviation(desc, m), i))
        .collect();
    best_k(&mut ranked, models, params.top_k)
}

/// The `k` lowest ranks' indices, ties by name.
fn best_k(
    ranked: &mut Vec<(f64, usize)>,
    models: &[std::sync::Arc<ModelEntry>],
    k: usize,
) -> Vec<usize> {
    ranked.sort_by(|a, b| {
        a.0.total_cmp(&b.0)
            .then_with(|| models[a.1].name.cmp(&models[b.1].name))
    });
    ranked.truncate(k);
    ranked.iter().map(|&(_, i)| i).collect()
}

/// The model is at least as big as what was seen, within the tolerance.
fn big_enough(desc: &Descriptor, m: &ModelEntry, params: &CandidateParams) -> bool {
    let tol = params.tolerance;
    let seen = desc.seen_in(m.length_m, m.width_m);
    let slack_m = params.view_slack_m;
    m.length_m >= seen.length_m * (1.0 - tol) - slack_m
        && m.width_m >= seen.width_m * (1.0 - tol) - slack_m
        && m.height_m >= desc.height_m * (1.0 - tol) - slack_m
}

/// The model is no bigger than the region's box allows.
fn fits_region(m: &ModelEntry, region_extent: [f64; 3], params: &CandidateParams) -> bool {
    let tol = params.tolerance;
    let region_xy_diag = region_extent[0].hypot(region_extent[1]) + params.region_slack_m;
    m.length_m <= region_xy_diag * (1.0 + tol)
        && m.width_m
            <= region_extent[0].min(region_extent[1]).max(0.0) * (1.0 + tol) + params.region_slack_m
        && m.height_m <= region_extent[2] * (1.0 + tol) + params.region_slack_m
}

/// The models the preselection set aside that came closest to the view, at
/// most `max` of them, each with why (a model smaller than what was seen,
/// bigger than the region allows, or ranked below the best K by size and
/// shape) — so a placement says which models it never tried — and how many
/// more were set aside and not listed.
pub fn set_aside(
    desc: &Descriptor,
    region_extent: [f64; 3],
    models: &[std::sync::Arc<ModelEntry>],
    shapes: Option<Shapes<'_>>,
    params: &CandidateParams,
    chosen: &[usize],
    max: usize,
) -> (Vec<(usize, String)>, usize) {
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
            let small = (0..3).find(|&k| size[k] < seen[k] * (1.0 - tol) - params.view_slack_m);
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
            } else if let Some(sh) = shapes.filter(|_| params.shape_weight > 0.0) {
                format!(
                    "size and shape rank below the best {} candidates (size mismatch {:.2}, shape distance {:.2})",
                    params.top_k,
                    deviation(desc, m),
                    sh.distance(i)
                )
            } else {
                format!("size ranks below the best {} candidates", params.top_k)
            };
            (rank(desc, m, shapes, i, params), i, reason)
        })
        .collect();
    out.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let more = out.len().saturating_sub(max);
    out.truncate(max);
    (out.into_iter().map(|(_, i, r)| (i, r)).collect(), more)
}

/// The rank of model `i` for a view (lower is better): size mismatch plus
/// the weighted shape distance.
fn rank(
    desc: &Descriptor,
    m: &ModelEntry,
    shapes: Option<Shapes<'_>>,
    i: usize,
    params: &CandidateParams,
) -> f64 {
    deviation(desc, m) + shapes.map_or(0.0, |s| params.shape_weight * s.distance(i))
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

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::register::region::describe;
    use scan2twin_geom::mesh::{parametric, primitives::cuboid, Mesh, ModelShape};
    use scan2twin_geom::model::samples::{sample_shape, SampleParams};

    fn samples(mesh: &Mesh) -> Vec<[f32; 3]> {
        sample_shape(
            &ModelShape::Mesh(mesh.clone()),
            0.02,
            3,
            &SampleParams::default(),
        )
        .unwrap()
        .points
    }

    fn entry(name: &str, mesh: &Mesh) -> ModelEntry {
        let b = mesh.bounds().unwrap();
        let e = b.extent();
        ModelEntry {
            name: name.into(),
            length_m: e[0].max(e[1]),
            width_m: e[0].min(e[1]),
            height_m: e[2],
            footprint_yaw_deg: if e[0] >= e[1] { 0.0 } else { 90.0 },
            min: b.min,
            max: b.max,
            partial: false,
        }
    }

    fn scaled(mesh: &Mesh, f: [f64; 3]) -> Mesh {
        let mut m = mesh.clone();
        m.map_vertices(|p| [p[0] * f[0], p[1] * f[1], p[2] * f[2]]);
        m
    }

    /// The rack among its own scaled and stretched copies, a closed cabinet
    /// of exactly its box (the ShelfD/ShelfE case) and a machine tool
    /// stretched to its size; the scan did not see its back face.
    fn near_duplicates() -> (Vec<(String, Mesh)>, Descriptor, ShapeDescriptor) {
        let rack = parametric::rack();
        let mut models = vec![
            (
                "cabinet".to_string(),
                cuboid([-1.5, -0.5, 0.0], [1.5, 0.5, 2.5]),
            ),
            (
                "machine_tool_long".to_string(),
                scaled(&parametric::machine_tool(), [1.2, 0.4, 1.14]),
            ),
        ];
        for p in [-30, -20, -10, -5, 5, 10, 20, 30] {
            let s = 1.0 + p as f64 / 100.0;
            models.push((format!("rack_scaled{p:+}"), scaled(&rack, [s, s, s])));
            for (axis, label) in ["x", "y", "z"].iter().enumerate() {
                let mut f = [1.0; 3];
                f[axis] = s;
                models.push((format!("rack_stretch{label}{p:+}"), scaled(&rack, f)));
            }
        }
        let view: Vec<[f32; 3]> = samples(&rack)
            .into_iter()
            .filter(|p| p[1] > -0.45)
            .collect();
        models.push(("rack".to_string(), rack));
        (
            models,
            describe(&view, 0.0),
            ShapeDescriptor::of_points(&view, 0.0),
        )
    }

    #[test]
    fn a_view_bigger_than_its_machine_gets_the_smaller_models_that_fit_the_region() {
        // A 2 × 1 × 1.5 m machine with a bucket against its side: seen 2.6 m long.
        let machine = cuboid([-1.0, -0.5, 0.0], [1.0, 0.5, 1.5]);
        let mut view = samples(&machine);
        view.extend(samples(&cuboid([1.0, -0.2, 0.0], [1.6, 0.2, 0.6])));
        let desc = describe(&view, 0.0);
        let models = [
            ("machine", machine),
            ("long_one", cuboid([-1.4, -0.5, 0.0], [1.4, 0.5, 1.5])),
            (
                "too_big_for_the_region",
                cuboid([-3.0, -1.0, 0.0], [3.0, 1.0, 1.5]),
            ),
            ("tiny", cuboid([-0.1, -0.1, 0.0], [0.1, 0.1, 0.2])),
        ];
        let entries: Vec<Arc<ModelEntry>> =
            models.iter().map(|(n, m)| Arc::new(entry(n, m))).collect();
        let params = CandidateParams::default();
        let extent = [2.9, 1.3, 1.8];
        let normal = preselect(&desc, extent, &entries, None, &params);
        let names = |v: &[usize]| v.iter().map(|&i| models[i].0).collect::<Vec<_>>();
        assert_eq!(
            names(&normal),
            ["long_one"],
            "the size says the view is 2.6 m"
        );
        let smaller = preselect_smaller(&desc, extent, &entries, &params);
        assert_eq!(
            names(&smaller),
            ["machine", "tiny"],
            "nearest in size first; none bigger than the region"
        );
    }

    #[test]
    fn the_true_model_stays_in_the_top_k_among_near_duplicates_and_beats_a_same_box_look_alike() {
        let (models, desc, view) = near_duplicates();
        let entries: Vec<Arc<ModelEntry>> =
            models.iter().map(|(n, m)| Arc::new(entry(n, m))).collect();
        let shapes: Vec<Option<ShapeDescriptor>> = models
            .iter()
            .map(|(_, m)| Some(ShapeDescriptor::of_points(&samples(m), 0.0)))
            .collect();
        let extent = [3.4, 1.4, 2.8];
        // The shape term is off by default (near-duplicate variants are not yet
        // told apart at scale, benches/library_scale); this is what it does on.
        let params = CandidateParams {
            shape_weight: 0.5,
            ..CandidateParams::default()
        };
        let with = Some(Shapes {
            region: &view,
            models: &shapes,
        });
        let chosen = preselect(&desc, extent, &entries, with, &params);
        let names: Vec<&str> = chosen.iter().map(|&i| entries[i].name.as_str()).collect();
        assert_eq!(names.len(), params.top_k);
        assert!(names.contains(&"rack"), "{names:?}");
        let at = |n: &str| names.iter().position(|&m| m == n);
        // The cabinet has the rack's box: only the shape keeps it behind.
        assert!(
            at("cabinet").is_none_or(|c| c > at("rack").unwrap()),
            "{names:?}"
        );
        let size_only = preselect(&desc, extent, &entries, None, &params);
        let first = &entries[size_only[0]].name;
        assert_ne!(
            first, "rack",
            "size alone ties the rack with its box twin ({first})"
        );
        // Everything not chosen is accounted for: listed or counted.
        let (aside, more) = set_aside(&desc, extent, &entries, with, &params, &chosen, 5);
        assert_eq!(aside.len() + more + chosen.len(), entries.len());
        assert!(aside.iter().all(|(i, _)| !chosen.contains(i)));
    }
}
