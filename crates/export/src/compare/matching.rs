//! Which as-is facility each planned one is: pairs of indices, in three passes.
//!
//! 1. **By id**: a planned facility whose id the as-is layout holds is that one
//!    (whatever its model: a different one is `other_model`).
//! 2. **By model and position**: the rest, with the as-is facilities nobody
//!    claimed, pair up nearest first (footprint centres) among the same model,
//!    within `match_radius_m`.
//! 3. **Other model**: what is left pairs up nearest first when the footprints
//!    overlap (a machine stands where the plan has another).
//!
//! Greedy nearest-first is what a person does with two plans on a light table,
//! and it is deterministic: ties go to the earlier planned, then as-is, index.

use std::collections::BTreeMap;

use serde::Serialize;

use super::super::plan::Facility;

/// How a pair was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MatchedBy {
    Id,
    Position,
    Overlap,
}

/// A planned facility (index into the plan) paired with an as-is one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pair {
    pub planned: usize,
    pub as_is: usize,
    pub by: MatchedBy,
}

/// The pairs, and what is left on either side (in order).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Matching {
    pub pairs: Vec<Pair>,
    pub missing: Vec<usize>,
    pub unplanned: Vec<usize>,
}

/// Pairs `planned` (with the ids the plan gives, `None` where it gives none)
/// and `as_is`.
pub fn match_facilities(
    planned: &[Facility],
    planned_ids: &[Option<String>],
    as_is: &[Facility],
    match_radius_m: f64,
) -> Matching {
    let mut plan_done = vec![false; planned.len()];
    let mut as_done = vec![false; as_is.len()];
    let mut pairs = Vec::new();
    let by_id: BTreeMap<&str, usize> = as_is
        .iter()
        .enumerate()
        .rev()
        .map(|(i, f)| (f.placement.facility.as_str(), i))
        .collect();
    for (i, id) in planned_ids.iter().enumerate() {
        let Some(&j) = id.as_deref().and_then(|id| by_id.get(id)) else {
            continue;
        };
        if !as_done[j] {
            (plan_done[i], as_done[j]) = (true, true);
            pairs.push(Pair {
                planned: i,
                as_is: j,
                by: MatchedBy::Id,
            });
        }
    }
    let centre_distance = |i: usize, j: usize| {
        let (a, b) = (planned[i].footprint.centre, as_is[j].footprint.centre);
        (a[0] - b[0]).hypot(a[1] - b[1])
    };
    let same_model = |i: usize, j: usize| {
        planned[i].placement.model == as_is[j].placement.model
            && centre_distance(i, j) <= match_radius_m
    };
    greedy(
        &mut pairs,
        &mut plan_done,
        &mut as_done,
        MatchedBy::Position,
        same_model,
        centre_distance,
    );
    let overlapping =
        |i: usize, j: usize| planned[i].footprint.distance_to(&as_is[j].footprint) <= 0.0;
    greedy(
        &mut pairs,
        &mut plan_done,
        &mut as_done,
        MatchedBy::Overlap,
        overlapping,
        centre_distance,
    );
    pairs.sort_by_key(|p| p.planned);
    Matching {
        pairs,
        missing: (0..planned.len()).filter(|&i| !plan_done[i]).collect(),
        unplanned: (0..as_is.len()).filter(|&j| !as_done[j]).collect(),
    }
}

/// Pairs the unpaired nearest first among the pairs `allowed` admits.
fn greedy(
    pairs: &mut Vec<Pair>,
    plan_done: &mut [bool],
    as_done: &mut [bool],
    by: MatchedBy,
    allowed: impl Fn(usize, usize) -> bool,
    distance: impl Fn(usize, usize) -> f64,
) {
    let mut candidates = Vec::new();
    for i in (0..plan_done.len()).filter(|&i| !plan_done[i]) {
        for j in (0..as_done.len()).filter(|&j| !as_done[j]) {
            if allowed(i, j) {
                candidates.push((distance(i, j), i, j));
            }
        }
    }
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    for (_, i, j) in candidates {
        if !plan_done[i] && !as_done[j] {
            (plan_done[i], as_done[j]) = (true, true);
            pairs.push(Pair {
                planned: i,
                as_is: j,
                by,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::resolve;
    use crate::ExportSettings;
    use scan2twin_geom::layout::{Layout, Placement, Pose, Status};

    fn facilities(items: &[(&str, &str, f64, f64)]) -> Vec<Facility> {
        let placements = items
            .iter()
            .map(|(id, model, x, y)| {
                Placement::new(
                    id.to_string(),
                    model.to_string(),
                    Status::Placed,
                    &Pose::from_xyz_yaw([*x, *y, 0.0], 0.0),
                    [2.0, 1.0, 1.0],
                )
            })
            .collect();
        let layout = Layout {
            placements,
            ..Default::default()
        };
        resolve(&layout, None, &ExportSettings::default())
            .unwrap()
            .facilities
    }

    #[test]
    fn ids_first_then_nearest_of_the_model_then_overlap() {
        let plan = facilities(&[
            ("F-1", "press", 0.0, 0.0),
            ("x", "lathe", 10.0, 0.0),
            ("y", "lathe", 20.0, 0.0),
            ("z", "mill", 30.0, 0.0),
            ("w", "saw", 50.0, 0.0),
        ]);
        let ids = vec![Some("F-1".to_string()), None, None, None, None];
        let as_is = facilities(&[
            ("F-9", "lathe", 20.5, 0.0),
            ("F-1", "press", 1.0, 0.0),
            ("F-7", "lathe", 10.2, 0.0),
            ("F-8", "drill", 30.3, 0.0),
            ("F-6", "saw", 60.0, 0.0),
        ]);
        let m = match_facilities(&plan, &ids, &as_is, 3.0);
        let got: Vec<_> = m.pairs.iter().map(|p| (p.planned, p.as_is, p.by)).collect();
        assert_eq!(
            got,
            vec![
                (0, 1, MatchedBy::Id),
                (1, 2, MatchedBy::Position),
                (2, 0, MatchedBy::Position),
                (3, 3, MatchedBy::Overlap)
            ]
        );
        assert_eq!((m.missing, m.unplanned), (vec![4], vec![4]));
    }
}
