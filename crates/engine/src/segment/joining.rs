//! Which footprint components are parts of one machine: the rules of
//! [`super::segment`]'s module doc, one pass each over the components.
//! Parts that a shadow separated, the sides of a machine taller than every
//! scanner facing each other across floor nobody saw, parts that almost touch,
//! and parts standing inside (or largely overlapping) another's outline.

use super::clusters::{self, CellBox, Merges};
use super::footprint::Footprint;
use super::merging::{cells_inside, centroid, component_hulls, inside_convex, join_near};
use super::SegmentParams;

/// The components of `fp` joined into machines.
pub(super) fn join_parts(fp: &Footprint, params: &SegmentParams) -> Merges {
    let cell_m = fp.grid.cell_m;
    let reach = (params.merge_gap_m / cell_m).ceil() as usize;
    let mut merges = Merges::new(fp.count);
    join_across_shadows(fp, params, reach, &mut merges);
    join_across_unseen_floor(fp, params, reach, &mut merges);
    // Components almost touching are one machine (occlusion or thin parts cut it).
    join_near(
        &fp.cell_label,
        &fp.grid,
        params.join_gap_m / cell_m,
        &mut merges,
    );
    join_nested_outlines(fp, params, &mut merges);
    merges
}

/// Every pair of components (a < b, 1-based) with both boxes.
fn box_pairs(fp: &Footprint) -> impl Iterator<Item = (u32, u32, CellBox, CellBox)> + '_ {
    let count = fp.count;
    (1..=count).flat_map(move |a| {
        (a + 1..=count).filter_map(move |b| {
            let (Some(ba), Some(bb)) = (fp.boxes[a as usize], fp.boxes[b as usize]) else {
                return None;
            };
            Some((a, b, ba, bb))
        })
    })
}

/// Parts of one machine that a shadow separated: within `reach` cells, and
/// little of the floor between them seen.
fn join_across_shadows(fp: &Footprint, params: &SegmentParams, reach: usize, merges: &mut Merges) {
    for (a, b, ba, bb) in box_pairs(fp) {
        if ba.gap_cells(&bb) > reach {
            continue;
        }
        let seen = clusters::floor_seen_between(
            a,
            b,
            &fp.boxes,
            &fp.cell_label,
            &fp.floor_seen,
            &fp.grid,
            reach,
        );
        if seen < params.merge_max_floor_seen {
            merges.union(a, b);
        }
    }
}

/// Sides of one machine taller than every scanner: facing each other across
/// floor that no station saw (module doc of `floor_seen_in_gap`).
fn join_across_unseen_floor(
    fp: &Footprint,
    params: &SegmentParams,
    reach: usize,
    merges: &mut Merges,
) {
    let wide = (params.merge_unseen_gap_m / fp.grid.cell_m).ceil() as usize;
    for (a, b, ba, bb) in box_pairs(fp) {
        if ba.gap_cells(&bb) <= reach || ba.gap_cells(&bb) > wide {
            continue;
        }
        let seen = clusters::floor_seen_in_gap(ba, bb, &fp.cell_label, &fp.floor_seen, &fp.grid);
        if seen.is_some_and(|s| s < params.merge_unseen_max_floor_seen) {
            merges.union(a, b);
        }
    }
}

/// A component standing inside another's outline is part of it (a robot inside
/// its fence, a tool on a bench whose legs are separate components), and so is
/// one whose outline largely overlaps another's.
fn join_nested_outlines(fp: &Footprint, params: &SegmentParams, merges: &mut Merges) {
    let count = fp.count as usize;
    let hulls: Vec<Vec<[f64; 2]>> = component_hulls(&fp.cell_label, fp.count, &fp.grid);
    let hull_cells: Vec<usize> = (0..=count)
        .map(|a| match fp.boxes[a] {
            Some(b) if hulls[a].len() >= 3 => cells_inside(&fp.grid, b, &[&hulls[a]]),
            _ => 0,
        })
        .collect();
    for a in 1..=count {
        for b in 1..=count {
            if a == b || hulls[a].len() < 3 {
                continue;
            }
            let Some(cb) = centroid(&hulls[b]) else {
                continue;
            };
            if inside_convex(&hulls[a], cb) {
                merges.union(a as u32, b as u32);
                continue;
            }
            let (Some(ba), Some(bb)) = (fp.boxes[a], fp.boxes[b]) else {
                continue;
            };
            if b < a || hulls[b].len() < 3 || ba.gap_cells(&bb) > 0 {
                continue;
            }
            let Some(both) = intersection(ba, bb) else {
                continue;
            };
            let overlap = cells_inside(&fp.grid, both, &[&hulls[a], &hulls[b]]);
            let smaller = hull_cells[a].min(hull_cells[b]).max(1);
            if overlap as f64 >= params.merge_hull_overlap * smaller as f64 {
                merges.union(a as u32, b as u32);
            }
        }
    }
}

/// The cells two boxes share, if any.
fn intersection(a: CellBox, b: CellBox) -> Option<CellBox> {
    let both = CellBox {
        i0: a.i0.max(b.i0),
        j0: a.j0.max(b.j0),
        i1: a.i1.min(b.i1),
        j1: a.j1.min(b.j1),
    };
    (both.i0 <= both.i1 && both.j0 <= both.j1).then_some(both)
}
