//! The cluster bookkeeping of [`super::segment`]: joining components that
//! almost touch, cells inside outlines, columns out, outlines of components.

use std::collections::{HashMap, HashSet};
use std::hash::BuildHasherDefault;

use super::clusters::{self, Grid, Merges};
use super::{SegmentParams, Structure, LABEL_STRUCTURE};
use scan2twin_geom::cloud::voxel::{floor_i64, KeyHasher};

type CellMap<V> = HashMap<(i64, i64), V, BuildHasherDefault<KeyHasher>>;
type CellSet = HashSet<(i64, i64), BuildHasherDefault<KeyHasher>>;

/// Joins components with cells whose centres lie within `radius_cells` of each other.
pub(super) fn join_near(label: &[u32], grid: &Grid, radius_cells: f64, merges: &mut Merges) {
    let r = radius_cells.floor() as i64;
    if r < 2 {
        return; // 8-connected components are already apart by more than this
    }
    let r2 = radius_cells * radius_cells;
    for (c, &l) in label.iter().enumerate() {
        if l == 0 {
            continue;
        }
        let (i, j) = ((c % grid.nx) as i64, (c / grid.nx) as i64);
        for dj in -r..=r {
            for di in -r..=r {
                let (a, b) = (i + di, j + dj);
                if (di * di + dj * dj) as f64 > r2
                    || a < 0
                    || b < 0
                    || a >= grid.nx as i64
                    || b >= grid.ny as i64
                {
                    continue;
                }
                let m = label[b as usize * grid.nx + a as usize];
                if m != 0 && m != l {
                    merges.union(l, m);
                }
            }
        }
    }
}

/// Number of grid cells of `b` whose centres lie inside every polygon of `polys`.
pub(super) fn cells_inside(grid: &Grid, b: clusters::CellBox, polys: &[&Vec<[f64; 2]>]) -> usize {
    let mut n = 0;
    for j in b.j0..=b.j1 {
        for i in b.i0..=b.i1 {
            let p = [
                grid.min[0] + (i as f64 + 0.5) * grid.cell_m,
                grid.min[1] + (j as f64 + 0.5) * grid.cell_m,
            ];
            if polys.iter().all(|h| inside_convex(h, p)) {
                n += 1;
            }
        }
    }
    n
}

/// Drops object points in footprint cells that reach from the floor nearly to
/// the ceiling (columns, pipes) and are filled over `column_fill_share` of that
/// height, with a one-cell border, before clustering: a
/// column beside a machine would otherwise join its cluster. Machines do not
/// reach the ceiling. Returns how many points were dropped.
pub(super) fn drop_column_cells(
    pts: &[[f32; 3]],
    object: &mut Vec<usize>,
    labels: &mut [u32],
    structure: &Structure,
    params: &SegmentParams,
) -> usize {
    if structure.ceiling.is_none() || object.is_empty() {
        return 0;
    }
    let cell = params.column_cell_m;
    let key = |p: &[f32; 3]| (floor_i64(p[0] as f64 / cell), floor_i64(p[1] as f64 / cell));
    // Keyed with the voxel filters' fast hasher rather than SipHash: it runs
    // once per object point. Nothing is written out in the maps' order.
    // Per cell: lowest and highest point, and which 16ths of the floor-to-ceiling
    // height hold a point (a 5 m room: 31 cm bins, each hit on any scan of a column).
    let mut span: CellMap<(f32, f32, u16)> = CellMap::default();
    let room_at = |x: f64, y: f64| (structure.floor_z(x, y), structure.ceiling_z(x, y));
    for &i in object.iter() {
        let p = &pts[i];
        let (floor_z, ceiling_z) = room_at(p[0] as f64, p[1] as f64);
        let bin = ((p[2] as f64 - floor_z) / (ceiling_z - floor_z) * 16.0).clamp(0.0, 15.0) as u32;
        let e = span.entry(key(p)).or_insert((p[2], p[2], 0));
        e.0 = e.0.min(p[2]);
        e.1 = e.1.max(p[2]);
        e.2 |= 1 << bin;
    }
    let mut column: CellSet = CellSet::default();
    for (&(i, j), &(lo, hi, bins)) in &span {
        let (x, y) = ((i as f64 + 0.5) * cell, (j as f64 + 0.5) * cell);
        let (floor_z, ceiling_z) = room_at(x, y);
        let room = ceiling_z - floor_z;
        let tall = room.is_finite() && (hi - lo) as f64 >= params.column_height_share * room;
        // Filled, not a machine's top under a pipe along the ceiling.
        let filled = f64::from(bins.count_ones())
            >= params.column_fill_share * (hi - lo) as f64 / room * 16.0;
        if tall && filled {
            for dj in -1..=1 {
                for di in -1..=1 {
                    column.insert((i + di, j + dj));
                }
            }
        }
    }
    if column.is_empty() {
        return 0;
    }
    let before = object.len();
    object.retain(|&i| {
        let inside = column.contains(&key(&pts[i]));
        if inside {
            labels[i] = LABEL_STRUCTURE;
        }
        !inside
    });
    before - object.len()
}

/// Convex hull of each component's cell centres (index = component id).
pub(super) fn component_hulls(label: &[u32], count: u32, grid: &Grid) -> Vec<Vec<[f64; 2]>> {
    let mut cells: Vec<Vec<[f64; 2]>> = vec![Vec::new(); count as usize + 1];
    for (c, &l) in label.iter().enumerate() {
        if l != 0 {
            let (i, j) = (c % grid.nx, c / grid.nx);
            cells[l as usize].push([
                grid.min[0] + (i as f64 + 0.5) * grid.cell_m,
                grid.min[1] + (j as f64 + 0.5) * grid.cell_m,
            ]);
        }
    }
    cells
        .iter()
        .map(|c| scan2twin_geom::footprint::convex_hull(c))
        .collect()
}

pub(super) fn centroid(poly: &[[f64; 2]]) -> Option<[f64; 2]> {
    if poly.is_empty() {
        return None;
    }
    let n = poly.len() as f64;
    Some(
        poly.iter()
            .fold([0.0, 0.0], |s, p| [s[0] + p[0] / n, s[1] + p[1] / n]),
    )
}

/// Whether `p` lies inside a convex polygon (either winding).
pub(super) fn inside_convex(poly: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut sign = 0.0f64;
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        let cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
        if cross.abs() < 1e-12 {
            continue;
        }
        if sign == 0.0 {
            sign = cross.signum();
        } else if cross.signum() != sign {
            return false;
        }
    }
    sign != 0.0
}
