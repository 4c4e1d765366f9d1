//! Steps 2 and 4 of tracking: the clusters the tracked facilities do not explain.
//!
//! The scan is segmented; a cluster whose points lie mostly inside the boxes of
//! facilities tracked in step 1 is theirs. The rest are registered with the full
//! pipeline, and each facility that step 1 lost is matched to the cluster that
//! its own model fits (a machine moved across the hall keeps its id); clusters
//! left over become new facilities.
//!
//! When registration did not rank a lost facility's model (a look-alike won, or
//! nothing fitted), [`search_by_hypotheses`] tries that model on the leftover
//! clusters from their boxes in four quarter turns, and [`search_turned`] tries
//! it at its old place turned in steps (a machine turned in place whose cluster
//! was too odd for the size filter).

use rayon::prelude::*;

use super::boxes::PlacedBox;
use super::crop::CropIndex;
use super::{refine, TrackParams};

use crate::register::bank::ModelBank;
use crate::register::bank::ModelEntry;
use crate::register::pipeline::{RegionInput, RegionOutcome};
use crate::register::score::Verdict;
use crate::segment::Segmentation;
use scan2twin_geom::cloud::{Aabb, PointCloud};
use scan2twin_geom::layout::{Layout, Pose};

/// A region step 1 left unexplained.
#[derive(Debug, Clone)]
pub struct Unexplained {
    pub region: RegionInput,
    /// Most of its cluster lies in tracked boxes (at least `explained_share`):
    /// what is left may be a lost facility that moved beside a tracked one, so it
    /// is registered for lost facilities to claim, but never becomes a new one.
    pub claim_only: bool,
    /// The cluster's points, and how many of them lie outside tracked boxes.
    pub points: usize,
    pub outside: usize,
    /// The indices of those outside points: what is registered.
    pub members: Vec<usize>,
}

/// Unexplained clusters as regions to register: the points of a cluster outside
/// `boxes`, when there are at least `min_points[0]` of them, cut down to their
/// box grown by `grow_m` (down to the cluster's floor). A cluster with at
/// least `explained_share` of its points inside, or fewer than `min_points[1]`
/// outside (a machine barely seen), is [`Unexplained::claim_only`].
pub fn unexplained_regions(
    cloud: &PointCloud,
    seg: &Segmentation,
    boxes: &[PlacedBox],
    explained_share: f64,
    min_points: [usize; 2],
    grow_m: f64,
) -> Vec<Unexplained> {
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); seg.regions.len()];
    for (i, &l) in seg.labels.iter().enumerate() {
        if l != crate::segment::LABEL_STRUCTURE && l != crate::segment::LABEL_CLUTTER {
            if let Some(m) = members.get_mut(l as usize - 1) {
                m.push(i);
            }
        }
    }
    let mut out = Vec::new();
    for (region, pts) in seg.regions.iter().zip(&members) {
        let rbox = region.aabb();
        let near: Vec<&PlacedBox> = boxes.iter().filter(|b| overlaps(&b.world, &rbox)).collect();
        let members: Vec<usize> = pts
            .iter()
            .copied()
            .filter(|&i| !near.iter().any(|b| b.contains(cloud.world(i))))
            .collect();
        let outside: Vec<[f64; 3]> = members.iter().map(|&i| cloud.world(i)).collect();
        if pts.is_empty() {
            continue;
        }
        let unexplained = outside.len() as f64 / pts.len() as f64;
        if outside.len() < min_points[0] {
            continue;
        }
        let bounds = if outside.len() == pts.len() {
            rbox
        } else {
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            for w in &outside {
                for k in 0..3 {
                    lo[k] = lo[k].min(w[k]);
                    hi[k] = hi[k].max(w[k]);
                }
            }
            // Down to the floor, so region preparation finds it.
            lo[2] = lo[2].min(rbox.min[2]);
            Aabb { min: lo, max: hi }.expanded(grow_m)
        };
        out.push(Unexplained {
            region: RegionInput {
                id: region.id.clone(),
                bounds,
            },
            claim_only: unexplained <= 1.0 - explained_share || outside.len() < min_points[1],
            points: pts.len(),
            outside: outside.len(),
            members,
        });
    }
    out
}

fn overlaps(a: &Aabb, b: &Aabb) -> bool {
    (0..3).all(|k| a.min[k] <= b.max[k] && b.min[k] <= a.max[k])
}

/// One lost facility's claim on a registered cluster.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Claim {
    /// Index into the lost facilities.
    pub lost: usize,
    /// Index into the outcomes.
    pub outcome: usize,
    /// Index into the outcome's candidates.
    pub candidate: usize,
}

/// A lost facility's own model may claim a cluster with less than the usual
/// fitness when it is this well seen there: noisy scans (an AGV's lidar, 1.5 cm)
/// leave points off the surface, while the model's own coverage stays high.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WellSeen {
    pub min_fitness: f64,
    pub min_coverage: f64,
}

/// A lost facility as [`match_lost`] sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Lost {
    pub model: String,
    pub last: Pose,
    /// Its model is a scanned one (module doc of [`crate::register::score`]):
    /// its fitness is not comparable with a complete model's, so it is held
    /// near the best candidate's coverage instead of its score.
    pub partial: bool,
}

/// Matches lost facilities (their model names and last poses) to outcomes whose
/// candidates include that model with a fit near the best one's: the facility's
/// own model winning counts first, then nearness to the last pose. Each facility
/// and each outcome is used once.
pub fn match_lost(
    lost: &[Lost],
    outcomes: &[RegionOutcome],
    min_fitness: f64,
    well_seen: WellSeen,
    near_best_share: f64,
) -> Vec<Claim> {
    let mut options: Vec<(bool, f64, Claim)> = Vec::new();
    for (
        l,
        Lost {
            model,
            last,
            partial,
        },
    ) in lost.iter().enumerate()
    {
        for (o, out) in outcomes.iter().enumerate() {
            let best = out.candidates.first().map_or(0.0, |c| c.fit.score());
            let best_coverage = out
                .candidates
                .iter()
                .map(|c| c.fit.coverage)
                .fold(0.0, f64::max);
            for (c, cand) in out.candidates.iter().enumerate() {
                let fits = cand.fit.fitness >= min_fitness
                    || (cand.fit.fitness >= well_seen.min_fitness
                        && cand.fit.coverage >= well_seen.min_coverage);
                if &cand.model != model {
                    continue;
                }
                let near_best = if *partial {
                    cand.fit.coverage >= near_best_share * best_coverage
                } else {
                    cand.fit.score() >= near_best_share * best
                };
                if !fits || !near_best {
                    tracing::debug!(model = %model, region = %out.region, fitness = cand.fit.fitness, coverage = cand.fit.coverage, best_score = best, "a lost facility's own model fits a cluster too poorly to claim it");
                    continue;
                }
                let d = last.translation_to(&Pose(cand.world_from_model));
                let is_best = c == 0 && out.verdict != Verdict::Dummy;
                options.push((
                    is_best,
                    d,
                    Claim {
                        lost: l,
                        outcome: o,
                        candidate: c,
                    },
                ));
            }
        }
    }
    options.sort_by(|a, b| {
        b.0.cmp(&a.0)
            .then(a.1.total_cmp(&b.1))
            .then(a.2.lost.cmp(&b.2.lost))
            .then(a.2.outcome.cmp(&b.2.outcome))
    });
    let (mut lost_used, mut out_used) = (vec![false; lost.len()], vec![false; outcomes.len()]);
    let mut claims = Vec::new();
    for (_, _, c) in options {
        if lost_used[c.lost] || out_used[c.outcome] {
            continue;
        }
        lost_used[c.lost] = true;
        out_used[c.outcome] = true;
        claims.push(c);
    }
    claims.sort_by_key(|c| c.lost);
    claims
}

/// Step 2b (see [`super::track`]): `(facility index, outcome index, result)` per find.
#[allow(clippy::too_many_arguments)]
pub fn search_by_hypotheses(
    cloud: &PointCloud,
    index: &CropIndex,
    previous: &Layout,
    lost: &[usize],
    outcomes: &[RegionOutcome],
    used: &[bool],
    bank: &ModelBank,
    params: &TrackParams,
) -> Vec<(usize, usize, refine::Refined)> {
    let mut tries: Vec<(usize, usize, usize, Pose)> = Vec::new();
    for &k in lost {
        let p = &previous.placements[k];
        let Some(mi) = bank.entries().iter().position(|e| e.name == p.model) else {
            continue;
        };
        let e = &bank.entries()[mi];
        for (o, out) in outcomes.iter().enumerate() {
            let plausible = used.get(o) == Some(&false)
                && out.points >= params.min_new_points
                && fits_cluster_box(e, out.box_extent_m, params);
            if !plausible {
                continue;
            }
            let boxed = Pose(out.box_world_from_model);
            let [bx, by, bz] = boxed.translation();
            let centre = [0.5 * (e.min[0] + e.max[0]), 0.5 * (e.min[1] + e.max[1])];
            for quarter in 0..4 {
                let yaw = boxed.yaw_deg() - e.footprint_yaw_deg + 90.0 * quarter as f64;
                let turn = Pose::from_xyz_yaw([0.0; 3], yaw);
                let c = turn.apply([centre[0], centre[1], 0.0]);
                let pose = Pose::from_xyz_yaw([bx - c[0], by - c[1], bz - e.min[2]], yaw);
                tries.push((k, o, mi, pose));
            }
        }
    }
    let results: Vec<(usize, usize, refine::Refined)> = tries
        .par_iter()
        .filter_map(|(k, o, mi, pose)| {
            let r = refine::refine_from(cloud, index, *mi, pose, bank, params, true).ok()?;
            // The facility's own model, where registration found nothing better:
            // the pipeline's bar for a fit, not step 1's.
            let out = &outcomes[*o];
            let beaten = out.verdict != Verdict::Dummy
                && out
                    .candidates
                    .first()
                    .is_some_and(|c| c.fit.score() >= r.fit.score());
            (r.fit.fitness >= params.register.score.min_fitness
                && r.fit.coverage >= params.min_coverage
                && !beaten)
                .then_some((*k, *o, r))
        })
        .collect();
    let mut ranked = results;
    ranked.sort_by(|a, b| {
        b.2.fit
            .pose_score()
            .total_cmp(&a.2.fit.pose_score())
            .then(a.0.cmp(&b.0))
            .then(a.1.cmp(&b.1))
    });
    let mut out: Vec<(usize, usize, refine::Refined)> = Vec::new();
    for (k, o, r) in ranked {
        if out.iter().any(|f| f.0 == k || f.1 == o) {
            continue;
        }
        out.push((k, o, r));
    }
    out.sort_by_key(|f| f.0);
    out
}

/// Whether `e` is about the size of a cluster's box `[l, w, h]`, to be tried
/// on it: each side at least a share of the box's less a slack, and not much
/// higher ([`TrackParams::hypothesis_min_side_share`] and the fields after it).
/// Registration's candidate filter measures the view at the model's yaw, not
/// its box, so this is a check of its own.
fn fits_cluster_box(e: &ModelEntry, [l, w, h]: [f64; 3], params: &TrackParams) -> bool {
    // A scanned model shows only the sides it was seen from: a view from
    // elsewhere may measure larger than it.
    let least = if e.partial {
        params.hypothesis_min_side_share_partial
    } else {
        params.hypothesis_min_side_share
    };
    let slack = params.hypothesis_side_slack_m;
    e.length_m >= least * l - slack
        && e.width_m >= least * w - slack
        && e.height_m >= params.hypothesis_min_side_share * h - slack
        && e.height_m
            <= params.hypothesis_max_height_share * h + params.hypothesis_max_height_slack_m
}

/// Step 2c (see [`super::track`]): `(facility index, result)` per facility found turned in place.
pub fn search_turned(
    cloud: &PointCloud,
    index: &CropIndex,
    previous: &Layout,
    lost: &[usize],
    bank: &ModelBank,
    params: &TrackParams,
) -> Vec<(usize, refine::Refined)> {
    let step = params.turn_step_deg.clamp(1.0, 90.0);
    let turns = (360.0 / step).round() as usize;
    let tries: Vec<(usize, usize, Pose)> = lost
        .iter()
        .filter_map(|&k| {
            let p = &previous.placements[k];
            let mi = bank.entries().iter().position(|e| e.name == p.model)?;
            Some((k, mi, p.pose()))
        })
        .flat_map(|(k, mi, last)| {
            let e = &bank.entries()[mi];
            let c = last.apply([
                0.5 * (e.min[0] + e.max[0]),
                0.5 * (e.min[1] + e.max[1]),
                0.0,
            ]);
            (1..turns).map(move |j| {
                let about = Pose::from_xyz_yaw([c[0], c[1], 0.0], step * j as f64);
                let back = Pose::from_xyz_yaw([-c[0], -c[1], 0.0], 0.0);
                (k, mi, about.compose(&back).compose(&last))
            })
        })
        .collect();
    let mut results: Vec<(usize, refine::Refined)> = tries
        .par_iter()
        .filter_map(|(k, mi, pose)| {
            let r = refine::refine_from(cloud, index, *mi, pose, bank, params, true).ok()?;
            (r.fit.fitness >= params.min_fitness && r.fit.coverage >= params.min_coverage)
                .then_some((*k, r))
        })
        .collect();
    results.sort_by(|a, b| {
        a.0.cmp(&b.0)
            .then(b.1.fit.pose_score().total_cmp(&a.1.fit.pose_score()))
    });
    results.dedup_by_key(|r| r.0);
    results
}
