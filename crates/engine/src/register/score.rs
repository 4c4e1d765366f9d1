//! How well a placed model explains a region, and the decision between candidates.
//!
//! MSE alone picks the wrong model when sizes are similar (the paper says so),
//! so every candidate gets three numbers:
//! * `rmse_m`: RMS distance of the region points to the placed model, over those within `fit_distance_m`;
//! * `fitness`: the share of region points within `fit_distance_m` of the model (is the scan explained?);
//! * `coverage`: the share of the model's surface the scan should see that it does see
//!   (is the model's shape in the scan?). A sample counts as expected when it faces a
//!   scanner station (or, without stations, does not face down) and lies above the floor;
//!   with the stations' range images ([`Views::occlusion`]) only when a station facing it
//!   could also see it: a side hidden behind a neighbour, or behind the machine's own
//!   near side, is not held against the model. Each expected sample weighs by the
//!   cosine of its incidence from the station that sees it best (a surface seen
//!   edge-on is sampled too sparsely to count against the model). A sample sunk
//!   below a found floor is expected and never seen: the scan shows floor there.
//!
//! The winner has the highest `fitness · coverage`; a close runner-up makes the
//! placement `uncertain`; a winner that explains too little makes it a `dummy`.

use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;

use crate::fit::prepared::PreparedCloud;
use scan2twin_geom::cloud::range_images::RangeImages;

/// Distances and thresholds of scoring and the decision.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScoreParams {
    /// A region point this close to the model is explained (m). Default 0.025.
    pub fit_distance_m: f64,
    /// A model sample this close to a scan point is seen (m). Default 0.03.
    pub cover_distance_m: f64,
    /// Samples this close above the floor are not expected to be seen (m). Default 0.05.
    pub floor_clearance_m: f64,
    /// Samples this far below a found floor count as expected and not seen
    /// (m): a variant 10 % taller than the machine, sunk into the floor, would
    /// otherwise cover the scan as well as the model standing on it. Default 0.03.
    pub sunk_below_m: f64,
    /// Below this fitness nothing fits: the placement is a dummy. Default 0.5.
    pub min_fitness: f64,
    /// Below this coverage the placement is uncertain. Default 0.2.
    pub min_coverage: f64,
    /// A runner-up within this share of the winner's score makes it uncertain. Default 0.03.
    pub close_share: f64,
    /// Region points and model samples scored, at most (evenly strided). Default 5 000.
    pub max_points: usize,
    /// A model sample is hidden from a station whose return towards it came
    /// this much before it (m); 0 expects every sample facing a station, as
    /// without range images. Default 0.15.
    pub hidden_before_m: f64,
    /// The fit and cover distances are at least this many sigmas of the scan's
    /// measured noise ([`Self::scan_noise_m`]). Default 2.5.
    pub noise_sigmas: f64,
    /// That floor is at most this many of the object's fine voxels (its
    /// diagonal / 200): not a carton matched at an AGV's 4 cm. Default 5.
    pub noise_floor_max_voxels: f64,
    /// The scan's surface noise (one sigma, m) as measured on the scan
    /// ([`scan2twin_geom::cloud::noise`]); not a setting. `None`: not measured.
    #[serde(skip)]
    pub scan_noise_m: Option<f64>,
}

impl Default for ScoreParams {
    fn default() -> Self {
        ScoreParams {
            fit_distance_m: 0.025,
            cover_distance_m: 0.03,
            floor_clearance_m: 0.05,
            sunk_below_m: 0.03,
            min_fitness: 0.5,
            min_coverage: 0.2,
            close_share: 0.03,
            max_points: 5000,
            hidden_before_m: 0.15,
            noise_sigmas: 2.5,
            noise_floor_max_voxels: 5.0,
            scan_noise_m: None,
        }
    }
}

/// The three numbers of one candidate at one pose.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Fit {
    pub rmse_m: f64,
    pub fitness: f64,
    pub coverage: f64,
    /// The share of region points a model point explains; `fitness` less the
    /// unseen sides a partial model is credited with (equal for meshes).
    pub explained: f64,
}

impl Fit {
    /// What candidates are ranked by.
    pub fn score(&self) -> f64 {
        self.fitness * self.coverage
    }

    /// What the poses of one candidate are ranked by: for a partial model, a
    /// pose that puts its seen side where the scan shows that side beats one
    /// that only lands inside the machine's volume (a flip, a slide).
    pub fn pose_score(&self) -> f64 {
        self.explained * self.coverage
    }
}

/// A model as scoring sees it.
#[derive(Debug, Clone, Copy)]
pub struct ScoredModel<'a> {
    /// The finest level: region points are explained by it.
    pub fit: &'a PreparedCloud,
    /// A coarser level: coverage is a share, it needs no more detail.
    pub cover: &'a PreparedCloud,
    /// For a point-cloud model (a scanned object: it only shows the sides it
    /// was scanned from), its bounds in the model frame: a region point inside
    /// them that no model point explains lies on a side the model never saw,
    /// and counts as explained for `fitness` (not for `rmse_m`). `None` for meshes.
    pub partial_bounds: Option<([f64; 3], [f64; 3])>,
}

impl<'a> ScoredModel<'a> {
    /// A prepared model as scoring sees it: its finest level explains, its
    /// middle level is covered, a point-cloud model is partial.
    pub fn of(model: &'a crate::fit::bank::PreparedModel) -> Self {
        ScoredModel {
            fit: &model.pyramid.levels[2],
            cover: &model.pyramid.levels[1],
            partial_bounds: model.entry.partial_bounds(),
        }
    }
}

/// The floor a region stands on (region frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Floor {
    /// Its height; the region's lowest point when none was found (m).
    pub z_m: f64,
    /// Whether a floor plane was found (only then is a sample below it sunk).
    pub found: bool,
}

/// Where a region was seen from.
#[derive(Debug, Clone, Copy)]
pub struct Views<'a> {
    /// Scanner stations (region frame).
    pub stations: &'a [[f32; 3]],
    /// The scan's range images and the cloud-local position of the region
    /// frame's zero; `None` without station point ranges (a merged scan).
    pub occlusion: Option<(&'a RangeImages, [f64; 3])>,
}

/// [`fit_seen`] without range images: every sample facing a station is expected.
pub fn fit(
    region: &PreparedCloud,
    model: &ScoredModel<'_>,
    model_from_region: &Isometry3<f64>,
    stations: &[[f32; 3]],
    floor: Floor,
    params: &ScoreParams,
) -> Fit {
    let views = Views {
        stations,
        occlusion: None,
    };
    fit_seen(region, model, model_from_region, &views, floor, params)
}

/// Scores `model_from_region`: fitness and RMSE of the region's points against
/// the model's `fit` level, coverage of its `cover` level by the region's points.
pub fn fit_seen(
    region: &PreparedCloud,
    model: &ScoredModel<'_>,
    model_from_region: &Isometry3<f64>,
    views: &Views<'_>,
    floor: Floor,
    params: &ScoreParams,
) -> Fit {
    // Shares and an RMS are estimated well from a few thousand evenly strided
    // points; scoring every point of a large region would cost more than the ICP.
    let region_points: Vec<[f32; 3]> = region
        .points
        .iter()
        .step_by(region.len().div_ceil(params.max_points).max(1))
        .copied()
        .collect();
    if region_points.is_empty() || model.fit.points.is_empty() {
        return Fit::default();
    }
    let (n_fit, n_unseen, sq) = explained(&region_points, model, model_from_region, params);
    let fitness = (n_fit + n_unseen) as f64 / region_points.len() as f64;
    let rmse_m = if n_fit > 0 {
        (sq / n_fit as f64).sqrt()
    } else {
        0.0
    };
    let (expected, seen) = covered(region, model.cover, model_from_region, views, floor, params);
    let coverage = if expected > 0.0 { seen / expected } else { 0.0 };
    Fit {
        rmse_m,
        fitness,
        coverage,
        explained: n_fit as f64 / region_points.len() as f64,
    }
}

/// Of `region_points` under `model_from_region`: how many the model's `fit`
/// level explains, how many lie unexplained inside a partial model's bounds
/// (a side it never saw), and the sum of the explained ones' squared
/// point-to-plane distances.
fn explained(
    region_points: &[[f32; 3]],
    model: &ScoredModel<'_>,
    model_from_region: &Isometry3<f64>,
    params: &ScoreParams,
) -> (usize, usize, f64) {
    let model_fit = model.fit;
    let (model_points, model_normals, model_tree) =
        (&model_fit.points, &model_fit.normals, &model_fit.tree);
    let to_model = model_from_region.to_homogeneous();
    let fit_d = params.fit_distance_m as f32;
    let grow = params.fit_distance_m;
    let inside = |q: &Point3<f64>| {
        model
            .partial_bounds
            .is_some_and(|(lo, hi)| (0..3).all(|k| q[k] >= lo[k] - grow && q[k] <= hi[k] + grow))
    };
    region_points
        .par_chunks(512)
        .map(|chunk| {
            let (mut n, mut n_unseen) = (0usize, 0usize);
            let mut sq = 0.0f64;
            for p in chunk {
                let q =
                    to_model.transform_point(&Point3::new(p[0] as f64, p[1] as f64, p[2] as f64));
                let near = model_tree.nearest_within(&[q.x as f32, q.y as f32, q.z as f32], fit_d);
                if near.is_none() && inside(&q) {
                    n_unseen += 1;
                }
                if let Some(nb) = near {
                    // Point-to-plane distance to the nearest sample's tangent plane, so the
                    // sample spacing does not inflate the RMSE.
                    let (s, nrm) = (model_points[nb.index], model_normals[nb.index]);
                    let d = (q.x - s[0] as f64) * nrm[0] as f64
                        + (q.y - s[1] as f64) * nrm[1] as f64
                        + (q.z - s[2] as f64) * nrm[2] as f64;
                    n += 1;
                    sq += d * d;
                }
            }
            (n, n_unseen, sq)
        })
        .reduce(|| (0, 0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2))
}

/// The weight of the model's `cover` samples the region should show, and of
/// those it does show. Each expected sample weighs by how squarely its best
/// station sees it (the cosine of its incidence): a station samples a surface
/// at a grazing angle far more sparsely than the cover distance, so a table's
/// top seen edge-on from across the hall cannot say the table is not there.
fn covered(
    region: &PreparedCloud,
    model_cover: &PreparedCloud,
    model_from_region: &Isometry3<f64>,
    views: &Views<'_>,
    floor: Floor,
    params: &ScoreParams,
) -> (f64, f64) {
    let cover_stride = model_cover.len().div_ceil(params.max_points).max(1);
    let region_from_model = model_from_region.inverse();
    let rot = region_from_model.rotation;
    let to_region = region_from_model.to_homogeneous();
    let cover_d = params.cover_distance_m as f32;
    model_cover
        .points
        .par_chunks(512 * cover_stride)
        .zip(model_cover.normals.par_chunks(512 * cover_stride))
        .map(|(pts, nrm)| {
            let (mut expected, mut seen) = (0.0f64, 0.0f64);
            for (p, n) in pts.iter().zip(nrm).step_by(cover_stride) {
                let q =
                    to_region.transform_point(&Point3::new(p[0] as f64, p[1] as f64, p[2] as f64));
                if floor.found && q.z < floor.z_m - params.sunk_below_m {
                    expected += 1.0;
                    continue;
                }
                if q.z < floor.z_m + params.floor_clearance_m {
                    continue;
                }
                let nw = rot * Vector3::new(n[0] as f64, n[1] as f64, n[2] as f64);
                let weight = expected_weight(&q, &nw, views, params);
                if weight <= 0.0 {
                    continue;
                }
                expected += weight;
                if region
                    .tree
                    .nearest_within(&[q.x as f32, q.y as f32, q.z as f32], cover_d)
                    .is_some()
                {
                    seen += weight;
                }
            }
            (expected, seen)
        })
        .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1))
}

/// How much a model sample at `q` (region frame) with normal `nw` is expected
/// to be seen: by the range images where there are any, else by the best
/// station's incidence, else (no stations) whether it does not face down.
fn expected_weight(
    q: &Point3<f64>,
    nw: &Vector3<f64>,
    views: &Views<'_>,
    params: &ScoreParams,
) -> f64 {
    let occlusion = views.occlusion.filter(|_| params.hidden_before_m > 0.0);
    let stations = views.stations;
    if let Some((images, zero)) = occlusion {
        let c = [q.x + zero[0], q.y + zero[1], q.z + zero[2]];
        visible(images, c, nw, params.hidden_before_m)
    } else if stations.is_empty() {
        if nw.z > -0.5 {
            1.0
        } else {
            0.0
        }
    } else {
        stations
            .iter()
            .map(|s| {
                incidence_cos(
                    nw,
                    [s[0] as f64 - q.x, s[1] as f64 - q.y, s[2] as f64 - q.z],
                )
            })
            .fold(0.0, f64::max)
    }
}

/// The cosine between a surface normal `n` and the direction `towards` a
/// station (0 when the surface faces away).
fn incidence_cos(n: &Vector3<f64>, towards: [f64; 3]) -> f64 {
    let t = Vector3::new(towards[0], towards[1], towards[2]);
    let len = t.norm() * n.norm();
    if len > 0.0 {
        (n.dot(&t) / len).max(0.0)
    } else {
        0.0
    }
}

/// How squarely a station that could see a surface at `c` (cloud-local) with
/// normal `n` sees it: the largest incidence cosine over the stations it
/// faces whose ray towards `c` returned near or beyond it, or not at all (out
/// of range, an opening); 0 when returns more than `hidden_before_m` before
/// it from every facing station hide it.
fn visible(images: &RangeImages, c: [f64; 3], n: &Vector3<f64>, hidden_before_m: f64) -> f64 {
    images
        .stations()
        .enumerate()
        .filter_map(|(k, s)| {
            let cos = incidence_cos(n, [s[0] - c[0], s[1] - c[1], s[2] - c[2]]);
            let seen = cos > 0.0
                && images.look(k, c).is_some_and(|l| {
                    l.returned_m
                        .is_none_or(|got| got >= l.range_m - hidden_before_m)
                });
            seen.then_some(cos)
        })
        .fold(0.0, f64::max)
}

/// The verdict on a region's ranked candidates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Placed,
    Uncertain,
    Dummy,
}

/// Decides on candidates sorted best first.
pub fn decide(sorted: &[Fit], params: &ScoreParams) -> Verdict {
    let Some(best) = sorted.first() else {
        return Verdict::Dummy;
    };
    if best.fitness < params.min_fitness {
        return Verdict::Dummy;
    }
    let close = sorted
        .get(1)
        .is_some_and(|r| r.score() >= best.score() * (1.0 - params.close_share));
    if close || best.coverage < params.min_coverage {
        Verdict::Uncertain
    } else {
        Verdict::Placed
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::prepared::PrepareParams;

    /// Points and outward normals on the four sides and the top of the box
    /// `[0, 1]² × [z0, z1]`, every 2 cm.
    fn box_sides(z0: f64, z1: f64) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
        let (mut pts, mut nrm) = (Vec::new(), Vec::new());
        let steps = |a: f64, b: f64| {
            let n = ((b - a) / 0.02).round() as usize;
            (0..=n).map(move |k| a + (b - a) * k as f64 / n as f64)
        };
        for u in steps(0.0, 1.0) {
            for z in steps(z0, z1) {
                for (p, n) in [
                    ([u, 0.0, z], [0.0, -1.0, 0.0]),
                    ([u, 1.0, z], [0.0, 1.0, 0.0]),
                    ([0.0, u, z], [-1.0, 0.0, 0.0]),
                    ([1.0, u, z], [1.0, 0.0, 0.0]),
                ] {
                    pts.push(p.map(|c| c as f32));
                    nrm.push(n);
                }
            }
            for v in steps(0.0, 1.0) {
                pts.push([u as f32, v as f32, z1 as f32]);
                nrm.push([0.0, 0.0, 1.0]);
            }
        }
        (pts, nrm)
    }

    #[test]
    fn a_taller_variant_sunk_into_a_found_floor_covers_less_than_the_model_on_it() {
        let prep = PrepareParams {
            voxel_m: 0.02,
            ..Default::default()
        };
        // The scan: the 1 m box standing on the floor at z = 0, seen above it.
        let (seen, _) = box_sides(0.0, 1.0);
        let region = PreparedCloud::new(&seen, None, &prep);
        let level = |z1: f64| {
            let (p, n) = box_sides(0.0, z1);
            PreparedCloud::new(&p, Some(&n), &prep)
        };
        let (own, taller) = (level(1.0), level(1.1));
        let scored = |m| ScoredModel {
            fit: m,
            cover: m,
            partial_bounds: None,
        };
        let stations = [[3.0f32, 2.5, 1.6], [-2.0, -1.5, 1.6]];
        let params = ScoreParams::default();
        let found = Floor {
            z_m: 0.0,
            found: true,
        };
        // The taller variant sunk 10 cm: its sides run below the floor.
        let sunk = Isometry3::translation(0.0, 0.0, 0.1);
        let on_floor = fit(
            &region,
            &scored(&own),
            &Isometry3::identity(),
            &stations,
            found,
            &params,
        );
        let variant = fit(&region, &scored(&taller), &sunk, &stations, found, &params);
        assert!(on_floor.coverage > 0.95, "{on_floor:?}");
        assert!(
            variant.score() < on_floor.score() * 0.97,
            "{variant:?} vs {on_floor:?}"
        );
        // Without a floor found, the region's lowest point says nothing.
        let lowest = Floor {
            found: false,
            ..found
        };
        let variant = fit(&region, &scored(&taller), &sunk, &stations, lowest, &params);
        assert!(variant.coverage > 0.95, "{variant:?}");
    }

    #[test]
    fn a_top_seen_edge_on_weighs_little_against_the_model() {
        let prep = PrepareParams {
            voxel_m: 0.02,
            ..Default::default()
        };
        let (model_points, normals) = box_sides(0.0, 1.0);
        let model = PreparedCloud::new(&model_points, Some(&normals), &prep);
        // A station 4 m off the +x side, 5 cm above the top: the side is seen
        // squarely, the top at a grazing angle and not sampled at all.
        let seen: Vec<[f32; 3]> = model_points
            .iter()
            .zip(&normals)
            .filter(|(_, n)| n[0] > 0.5)
            .map(|(p, _)| *p)
            .collect();
        let region = PreparedCloud::new(&seen, None, &prep);
        let scored = ScoredModel {
            fit: &model,
            cover: &model,
            partial_bounds: None,
        };
        let floor = Floor {
            z_m: 0.0,
            found: true,
        };
        let f = fit(
            &region,
            &scored,
            &Isometry3::identity(),
            &[[5.0, 0.5, 1.05]],
            floor,
            &ScoreParams::default(),
        );
        assert!(f.coverage > 0.9, "{f:?}");
    }
}
