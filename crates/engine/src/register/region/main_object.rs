//! A region's main object: what of a rough region's points is the object the
//! region was drawn around, and what is a neighbour's corner it caught.
//!
//! The points' footprint cells form components ([`components`]); the one with
//! the most points is the main object, and a component joins it when it lies
//! within `join_gap_m` of it (occlusion or thin parts cut it), or when it
//! stands wholly inside the region box, clear of its sides: a neighbour's
//! corner that a rough box caught is cut by the box, while the parts of an
//! open structure (a shelf's frame seen through, its posts and boards apart by
//! more than any join gap over floor the stations saw) lie inside it. That
//! holds for a box drawn around one object, not for one computed around
//! leftover points ([`RegionParams::keep_inside_box`]).

use super::RegionParams;
use crate::segment::clusters::{cell_boxes, components, Grid};

/// `occupied` with every cell next to a `from` cell (8-neighbourhood) set too.
fn reach_from(occupied: &[bool], from: &[bool], grid: &Grid) -> Vec<bool> {
    let mut out = occupied.to_vec();
    for (c, _) in from.iter().enumerate().filter(|(_, &f)| f) {
        let (i, j) = ((c % grid.nx) as i64, (c / grid.nx) as i64);
        for dj in -1..=1 {
            for di in -1..=1 {
                let (a, b) = (i + di, j + dj);
                if a >= 0 && b >= 0 && a < grid.nx as i64 && b < grid.ny as i64 {
                    out[b as usize * grid.nx + a as usize] = true;
                }
            }
        }
    }
    out
}

/// Keeps the region's main object (module doc): the footprint component with
/// the most points and those that join it. `box_xy` is the region box's
/// footprint (region frame, lower and upper corner); `None` for a crop whose
/// box says nothing (then only `join_gap_m` joins). A box drawn around a
/// turned machine also catches corners of its neighbours; they would spoil the
/// descriptor and the fit.
pub(super) fn keep_main_object(
    pts: &mut Vec<[f32; 3]>,
    box_xy: Option<([f32; 2], [f32; 2])>,
    params: &RegionParams,
) {
    let (cell_m, join_gap_m) = (params.cluster_cell_m, params.join_gap_m);
    if pts.is_empty() {
        return;
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in pts.iter() {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k] as f64);
            hi[k] = hi[k].max(p[k] as f64);
        }
    }
    let grid = Grid::new(lo, hi, cell_m);
    let cells: Vec<usize> = pts
        .iter()
        .map(|p| grid.index(p[0] as f64, p[1] as f64).unwrap_or(0))
        .collect();
    let mut occupied = vec![false; grid.nx * grid.ny];
    let mut per_cell = vec![0u32; grid.nx * grid.ny];
    let (mut z_lo, mut z_hi) = (
        vec![f32::INFINITY; grid.nx * grid.ny],
        vec![f32::NEG_INFINITY; grid.nx * grid.ny],
    );
    for (p, &c) in pts.iter().zip(&cells) {
        occupied[c] = true;
        per_cell[c] += 1;
        z_lo[c] = z_lo[c].min(p[2]);
        z_hi[c] = z_hi[c].max(p[2]);
    }
    // A far surface seen at a grazing angle (a fence panel across the hall) has
    // points a cell or more apart: its sparse cells reach one cell further, so
    // it stays one component rather than specks that each fall below
    // `min_points`. Densely seen surfaces (a neighbour close by) do not reach.
    let sparse: Vec<bool> = (0..occupied.len())
        .map(|c| {
            occupied[c]
                && (per_cell[c] as f64)
                    < params.sparse_points_per_m * (z_hi[c] - z_lo[c]).max(0.0) as f64 + 1.0
        })
        .collect();
    let occupied = reach_from(&occupied, &sparse, &grid);
    let (label, count) = components(&occupied, &grid);
    if count <= 1 {
        return;
    }
    let mut points_per = vec![0usize; count as usize + 1];
    for &c in &cells {
        points_per[label[c] as usize] += 1;
    }
    let main = (1..=count as usize)
        .max_by_key(|&k| (points_per[k], std::cmp::Reverse(k)))
        .unwrap_or(1);
    let boxes = cell_boxes(&label, count, &grid);
    let reach = (join_gap_m / cell_m).ceil() as usize;
    // Specks (a stray with a neighbour, a glint) never join, however close:
    // a box gap says little next to a turned machine, whose box covers the region.
    let min_points = (points_per[main] / 100).max(20);
    let mut keep: Vec<bool> = (0..=count as usize)
        .map(|k| match (boxes[k], boxes[main]) {
            (Some(b), Some(m)) => {
                k == main || (points_per[k] >= min_points && b.gap_cells(&m) <= reach)
            }
            _ => false,
        })
        .collect();
    if let Some((lo, hi)) = box_xy {
        // Each component's point extent, to tell what the box cut.
        let mut ext = vec![([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]); count as usize + 1];
        for (p, &c) in pts.iter().zip(&cells) {
            let e = &mut ext[label[c] as usize];
            for k in 0..2 {
                e.0[k] = e.0[k].min(p[k]);
                e.1[k] = e.1[k].max(p[k]);
            }
        }
        for k in 1..=count as usize {
            let (a, b) = ext[k];
            let inside = (0..2)
                .all(|d| a[d] > lo[d] + params.cut_by_box_m && b[d] < hi[d] - params.cut_by_box_m);
            keep[k] |= inside && points_per[k] >= min_points;
        }
    }
    let mut i = 0;
    pts.retain(|_| {
        let k = keep[label[cells[i]] as usize];
        i += 1;
        k
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fence panel seen from across the hall, its points a cell or more
    /// apart, stays with the cell it belongs to; a densely seen neighbour a
    /// few centimetres away does not join.
    #[test]
    fn a_sparsely_seen_panel_stays_with_its_machine() {
        let mut pts = Vec::new();
        for k in 0..300 {
            for h in 0..40 {
                let z = 0.05 * h as f32;
                pts.push([0.01 * k as f32, 0.0, z]); // dense panel along x
                pts.push([0.0, 0.01 * k as f32, z]); // dense panel along y
            }
        }
        let dense = pts.len();
        for k in 0..43 {
            for h in 0..10 {
                // The far panel at x = 3 m: 7 cm between points, as seen grazing.
                pts.push([3.0, 0.07 * k as f32, 0.2 * h as f32]);
            }
        }
        keep_main_object(&mut pts, None, &RegionParams::default());
        assert_eq!(pts.len(), dense + 430, "the sparse panel was dropped");
        // A speck of a densely seen neighbour 8 cm beside the dense panel (too
        // few points to keep on its own) is still cut off.
        for k in 0..10 {
            for h in 0..10 {
                pts.push([-0.08 - 0.01 * k as f32, 1.5, 0.02 * h as f32]);
            }
        }
        keep_main_object(&mut pts, None, &RegionParams::default());
        assert_eq!(pts.len(), dense + 430);
    }

    /// An open shelf seen through: its front rail and, 0.6 m behind, its back
    /// posts are separate components over seen floor. Inside the region box
    /// they are one object; the same back part cut by the box's side is a
    /// neighbour's corner and goes.
    #[test]
    fn an_open_structure_inside_its_box_stays_whole() {
        let mut pts = Vec::new();
        for k in 0..300 {
            for h in 0..30 {
                pts.push([0.01 * k as f32, 0.0, 0.1 * h as f32]); // front rail, 3 m
            }
        }
        let rail = pts.len();
        for k in 0..100 {
            for h in 0..10 {
                pts.push([0.03 * k as f32, 0.6, 0.3 * h as f32]); // back, 0.6 m behind
            }
        }
        let whole = pts.len();
        let params = RegionParams::default();
        let mut shelf = pts.clone();
        keep_main_object(&mut shelf, Some(([-0.1, -0.1], [3.1, 0.7])), &params);
        assert_eq!(shelf.len(), whole, "the shelf's back was cut off");
        let mut no_box = pts.clone();
        keep_main_object(&mut no_box, None, &params);
        assert_eq!(no_box.len(), rail);
        // The box's side at y = 0.6 cuts the back part: a neighbour's.
        keep_main_object(&mut pts, Some(([-0.1, -0.1], [3.1, 0.6])), &params);
        assert_eq!(pts.len(), rail, "a part the box cut joined");
    }
}
