//! A first scan: every region registered (a person's, or segmentation's), and
//! the layout built from the outcomes. A segmented region that no model fits
//! but that lies mostly inside the box of a machine placed beside it is a part
//! of that machine (a pallet jack's handle split from its forks), not a
//! facility of its own: it is dropped, and said.

use std::sync::Arc;
use std::time::Instant;

use super::{ScanInput, ScanPoints, ScanReport, StageTimings, Twin};
use scan2twin_engine::register::bank::ModelBank;
use scan2twin_engine::register::layout::to_layout;
use scan2twin_engine::register::pipeline::{register_regions, register_segmented, RegionOutcome};
use scan2twin_engine::register::score::Verdict;
use scan2twin_engine::segment::{segment, Region};
use scan2twin_engine::track::boxes::PlacedBox;
use scan2twin_engine::track::TrackParams;
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::layout::{Pose, ScanRef, DUMMY_MODEL};

impl Twin {
    /// A first scan: the given regions, or automatic segmentation, each registered.
    pub(super) fn register_first(
        &self,
        cloud: &PointCloud,
        scan: &ScanInput,
        scan_ref: ScanRef,
        timings: &mut StageTimings,
    ) -> ScanReport {
        let t = Instant::now();
        let mut points = ScanPoints::default();
        let (outcomes, regions) = match &scan.regions {
            Some(regions) => {
                let outcomes = register_regions(cloud, regions, &self.bank, &self.params.register);
                let regions = regions
                    .iter()
                    .map(|r| Region {
                        id: r.id.clone(),
                        min: r.bounds.min,
                        max: r.bounds.max,
                        points: 0,
                    })
                    .collect();
                timings.register_secs = t.elapsed().as_secs_f64();
                (outcomes, regions)
            }
            None => {
                let seg = segment(cloud, &self.params.segment);
                timings.segment_secs = t.elapsed().as_secs_f64();
                let t = Instant::now();
                let mut outcomes =
                    register_segmented(cloud, &seg, &self.bank, &self.params.register);
                timings.register_secs = t.elapsed().as_secs_f64();
                let parts = parts_of_placed(
                    cloud,
                    &seg.labels,
                    &outcomes,
                    &self.bank,
                    &self.params.track,
                );
                let mut labels = seg.labels;
                let regions = drop_parts(&parts, &mut outcomes, seg.regions, &mut labels);
                points.labels = Some(labels);
                points.floor = seg.floor_points;
                (outcomes, regions)
            }
        };
        let entries = self.bank.entries();
        let mut layout = to_layout(
            &outcomes,
            |i| {
                entries
                    .get(i)
                    .map_or([0.0; 3], |e| [e.length_m, e.width_m, e.height_m])
            },
            &self.params.register.score,
            scan_ref,
        );
        if scan.regions.is_none() {
            // Segmentation found them: a person in an aisle is not a facility.
            let new_objects = &self.params.track.new_objects;
            layout.placements.retain(|p| {
                let why = (p.model == DUMMY_MODEL).then(|| new_objects.transient(p.extent_m));
                if let Some(Some(why)) = why {
                    tracing::info!(region = %p.region, extent_m = ?p.extent_m, why, "a region is not a facility");
                    return false;
                }
                true
            });
        }
        ScanReport {
            layout,
            diff: None,
            regions,
            facilities: Vec::new(),
            timings: *timings,
            points: Arc::new(points),
        }
    }
}

/// The regions and outcomes without the `parts` (index, owner index); the
/// parts' points are labelled as their owner's, the others renumbered.
fn drop_parts(
    parts: &[(usize, usize)],
    outcomes: &mut Vec<RegionOutcome>,
    regions: Vec<Region>,
    labels: &mut [u32],
) -> Vec<Region> {
    if parts.is_empty() {
        return regions;
    }
    let dropped = |k: usize| parts.iter().find(|(p, _)| *p == k).map(|(_, o)| *o);
    // New 1-based label of every kept region.
    let mut new_label = vec![0u32; regions.len()];
    let mut next = 0u32;
    for (k, l) in new_label.iter_mut().enumerate() {
        if dropped(k).is_none() {
            next += 1;
            *l = next;
        }
    }
    for l in labels.iter_mut() {
        let k = *l as usize;
        if *l == scan2twin_engine::segment::LABEL_STRUCTURE
            || *l == scan2twin_engine::segment::LABEL_CLUTTER
            || k > regions.len()
        {
            continue;
        }
        let owner = dropped(k - 1).unwrap_or(k - 1);
        *l = new_label[owner];
    }
    let mut k = 0;
    outcomes.retain(|_| {
        k += 1;
        dropped(k - 1).is_none()
    });
    regions
        .into_iter()
        .enumerate()
        .filter(|(k, _)| dropped(*k).is_none())
        .map(|(_, r)| r)
        .collect()
}

/// The dummy outcomes (index, and the index of the outcome that owns it)
/// whose region's points lie, by at least `explained_share`, inside the box
/// (grown by `explain_grow_m`) of a model placed in another region.
fn parts_of_placed(
    cloud: &PointCloud,
    labels: &[u32],
    outcomes: &[RegionOutcome],
    bank: &ModelBank,
    params: &TrackParams,
) -> Vec<(usize, usize)> {
    let boxes: Vec<(usize, PlacedBox)> = outcomes
        .iter()
        .enumerate()
        .filter(|(_, o)| o.verdict != Verdict::Dummy)
        .filter_map(|(k, o)| {
            let best = o.candidates.first()?;
            let entry = bank.entries().get(best.model_index)?;
            Some((
                k,
                PlacedBox::new(entry, &Pose(best.world_from_model), params.explain_grow_m),
            ))
        })
        .collect();
    // One pass over the points: per dummy region, its points and how many of
    // them each placed box holds.
    let dummy: Vec<bool> = outcomes
        .iter()
        .map(|o| o.verdict == Verdict::Dummy)
        .collect();
    if boxes.is_empty() || !dummy.contains(&true) {
        return Vec::new();
    }
    let mut total = vec![0usize; outcomes.len()];
    let mut inside = vec![vec![0usize; boxes.len()]; outcomes.len()];
    for (p, &label) in cloud.points.iter().zip(labels) {
        let k = (label as usize).wrapping_sub(1);
        if !dummy.get(k).copied().unwrap_or(false) {
            continue;
        }
        total[k] += 1;
        let w = std::array::from_fn(|a| cloud.origin[a] + p[a] as f64);
        if let Some(n) = boxes.iter().position(|(_, b)| b.contains(w)) {
            inside[k][n] += 1;
        }
    }
    let mut parts = Vec::new();
    for (k, o) in outcomes.iter().enumerate() {
        let Some((n, &most)) = inside[k].iter().enumerate().max_by_key(|(_, c)| **c) else {
            continue;
        };
        if !dummy[k] || total[k] == 0 {
            continue;
        }
        if most as f64 >= params.explained_share * total[k] as f64 {
            let owner = &outcomes[boxes[n].0];
            tracing::info!(
                region = %o.region,
                points = total[k],
                share = most as f64 / total[k] as f64,
                part_of = %owner.region,
                model = owner.candidates.first().map_or("", |c| c.model.as_str()),
                "a region no model fits lies inside a placed machine's box: a part of it, not a facility"
            );
            parts.push((k, boxes[n].0));
        }
    }
    parts
}

#[cfg(test)]
mod tests {
    use super::*;
    use scan2twin_engine::register::pipeline::empty_outcome;
    use scan2twin_engine::segment::{LABEL_CLUTTER, LABEL_STRUCTURE};
    use scan2twin_geom::cloud::Aabb;

    fn region(id: &str) -> Region {
        Region {
            id: id.into(),
            min: [0.0; 3],
            max: [1.0; 3],
            points: 0,
        }
    }

    #[test]
    fn a_dropped_part_goes_to_its_owner_and_the_other_regions_are_renumbered() {
        let regions = vec![region("R1"), region("R2"), region("R3")];
        let mut outcomes: Vec<RegionOutcome> = ["R1", "R2", "R3"]
            .iter()
            .map(|id| RegionOutcome {
                region: id.to_string(),
                ..empty_outcome(&Aabb {
                    min: [0.0; 3],
                    max: [1.0; 3],
                })
            })
            .collect();
        // R1 is a part of R3.
        let mut labels = vec![1, 2, 3, LABEL_STRUCTURE, LABEL_CLUTTER, 1];
        let kept = drop_parts(&[(0, 2)], &mut outcomes, regions, &mut labels);
        let ids: Vec<&str> = kept.iter().map(|r| r.id.as_str()).collect();
        assert_eq!(ids, ["R2", "R3"]);
        let ids: Vec<&str> = outcomes.iter().map(|o| o.region.as_str()).collect();
        assert_eq!(ids, ["R2", "R3"]);
        assert_eq!(labels, [2, 1, 2, LABEL_STRUCTURE, LABEL_CLUTTER, 2]);
    }
}
