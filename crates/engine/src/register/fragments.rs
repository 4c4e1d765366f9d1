//! Fragments of one machine: an open or cluttered structure (a rack of boxes
//! with a gap between its bays, a cell seen through its fence) can come out
//! of segmentation as two neighbouring clusters that no model fits alone.
//! A dummy region and its neighbour (a dummy too, or placed with a model that
//! fits only that fragment) are registered once more as one; when a model
//! then fits the whole better, the part with more points takes that
//! placement and the other becomes a dummy whose points lie inside it (the
//! twin absorbs it as a part).

use super::clusters::{register_clusters, Clusters};
use super::outcome::{RegionInput, RegionOutcome};
use super::params::RegisterParams;
use super::score::Verdict;
use crate::fit::bank::ModelBank;
use scan2twin_geom::cloud::range_images::RangeImages;
use scan2twin_geom::cloud::{Aabb, PointCloud};

/// The gap between two boxes on the floor plan (0 when they overlap), metres.
fn plan_gap_m(a: &Aabb, b: &Aabb) -> f64 {
    let gap = |k: usize| (a.min[k] - b.max[k]).max(b.min[k] - a.max[k]).max(0.0);
    gap(0).hypot(gap(1))
}

/// Whether the union's placement (`joined`) beats its parts: it explains its
/// points at least about as well as a placed part's model explains that
/// part's (a fragment placed with a small model that fits it), and better
/// than a dummy part's best candidate does.
/// `fitness_slack` is how much less the union may explain ([`RegisterParams::join_fitness_slack`]).
fn better_than_parts(
    joined: &RegionOutcome,
    a: &RegionOutcome,
    b: &RegionOutcome,
    fitness_slack: f64,
) -> bool {
    let Some(best) = joined.candidates.first() else {
        return false;
    };
    [a, b].iter().all(|part| match part.candidates.first() {
        None => true,
        Some(p) if part.verdict == Verdict::Dummy => best.fit.score() > p.fit.score(),
        Some(p) => best.fit.fitness >= p.fit.fitness - fitness_slack,
    })
}

/// The pairs of regions to try as one, nearest first: at least one of them a
/// dummy with points, the other with points, their boxes at most `join_m`
/// apart on the plan; (gap, i, j) with i < j.
fn candidate_pairs(
    outcomes: &[RegionOutcome],
    clusters: &Clusters<'_>,
    join_m: f64,
) -> Vec<(f64, usize, usize)> {
    let dummy = |o: &RegionOutcome| o.verdict == Verdict::Dummy && o.points > 0;
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for i in 0..outcomes.len() {
        for j in i + 1..outcomes.len() {
            if !(dummy(&outcomes[i]) || dummy(&outcomes[j]))
                || outcomes[i].points == 0
                || outcomes[j].points == 0
            {
                continue;
            }
            let gap = plan_gap_m(&clusters.regions[i].bounds, &clusters.regions[j].bounds);
            if gap <= join_m {
                pairs.push((gap, i, j));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    pairs
}

/// Registers regions `i` and `j` of `clusters` as one: their boxes' union,
/// their points together.
fn register_union(
    cloud: &PointCloud,
    images: Option<&RangeImages>,
    clusters: &Clusters<'_>,
    (i, j): (usize, usize),
    bank: &ModelBank,
    params: &RegisterParams,
) -> Option<RegionOutcome> {
    let (a, b) = (&clusters.regions[i], &clusters.regions[j]);
    let bounds = Aabb {
        min: std::array::from_fn(|k| a.bounds.min[k].min(b.bounds.min[k])),
        max: std::array::from_fn(|k| a.bounds.max[k].max(b.bounds.max[k])),
    };
    let mut members = clusters.members[i].clone();
    members.extend_from_slice(&clusters.members[j]);
    let union = [RegionInput {
        id: a.id.clone(),
        bounds,
    }];
    let one = Clusters {
        regions: &union,
        members: std::slice::from_ref(&members),
        floor_points: clusters.floor_points,
    };
    register_clusters(cloud, images, &one, bank, params, &[]).pop()
}

/// Tries pairs of neighbouring regions of `clusters`, at least one of them a
/// dummy (boxes at most `params.join_fragments_m` apart on the plan, nearest
/// pairs first, each region in one pair at most), as one region; where the
/// union is placed and beats its parts ([`better_than_parts`]), the part with
/// more points takes it and the other becomes a dummy.
pub fn join_dummy_fragments(
    cloud: &PointCloud,
    images: Option<&RangeImages>,
    clusters: &Clusters<'_>,
    outcomes: &mut [RegionOutcome],
    bank: &ModelBank,
    params: &RegisterParams,
) {
    if params.join_fragments_m <= 0.0 {
        return;
    }
    let pairs = candidate_pairs(outcomes, clusters, params.join_fragments_m);
    let mut used = vec![false; outcomes.len()];
    for (gap, i, j) in pairs {
        if used[i] || used[j] {
            continue;
        }
        let (a, b) = (&clusters.regions[i], &clusters.regions[j]);
        let Some(mut out) = register_union(cloud, images, clusters, (i, j), bank, params) else {
            continue;
        };
        tracing::debug!(a = %a.id, b = %b.id, verdicts = ?(outcomes[i].verdict, outcomes[j].verdict), union = ?out.verdict, union_fit = ?out.candidates.first().map(|c| (c.model.clone(), c.fit.fitness, c.fit.coverage)), "fragments tried as one");
        if out.verdict != Verdict::Placed
            || !better_than_parts(&out, &outcomes[i], &outcomes[j], params.join_fitness_slack)
        {
            continue;
        }
        let keep = if outcomes[j].points > outcomes[i].points {
            j
        } else {
            i
        };
        let (kept, other) = (
            &clusters.regions[keep].id,
            if keep == i { &b.id } else { &a.id },
        );
        tracing::info!(
            region = %kept,
            with = %other,
            gap_m = gap,
            model = %out.candidates[0].model,
            fitness = out.candidates[0].fit.fitness,
            "two neighbouring regions are one machine: the model fits both together better than either alone"
        );
        out.region = kept.clone();
        outcomes[keep] = out;
        // The other part is the machine's too: no placement of its own.
        outcomes[if keep == i { j } else { i }].verdict = Verdict::Dummy;
        used[i] = true;
        used[j] = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plan_gap_is_the_distance_between_boxes_on_the_floor() {
        let a = Aabb {
            min: [0.0, 0.0, 0.0],
            max: [1.0, 1.0, 2.0],
        };
        let right = a.translated([1.3, 0.0, 0.0]);
        assert!((plan_gap_m(&a, &right) - 0.3).abs() < 1e-12);
        let corner = a.translated([1.3, 1.4, 5.0]);
        assert!((plan_gap_m(&a, &corner) - 0.5).abs() < 1e-12);
        let overlapping = a.translated([0.5, 0.5, 0.0]);
        assert_eq!(plan_gap_m(&a, &overlapping), 0.0);
    }
}
