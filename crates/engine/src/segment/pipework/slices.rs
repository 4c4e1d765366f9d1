//! The object points cut into horizontal slices, the touching cells of each
//! slice as parts, and which parts of the slice below each part rests on —
//! what [`super`]'s climb from the floor reads.

use std::collections::HashMap;

use crate::segment::{SegmentParams, Structure};

/// A part: the touching cells of one slice.
#[derive(Debug, Clone)]
pub(super) struct Part {
    pub(super) slice: u32,
    /// Cell bounds (inclusive) in the slice's grid.
    pub(super) lo: [i32; 2],
    pub(super) hi: [i32; 2],
}

impl Part {
    pub(super) fn width_m(&self, cell_m: f64) -> f64 {
        let dx = (self.hi[0] - self.lo[0] + 1) as f64;
        let dy = (self.hi[1] - self.lo[1] + 1) as f64;
        dx.max(dy) * cell_m
    }
}

/// Cells of object points and the parts they form, slice by slice.
pub(super) struct Slices {
    /// Per object point (in `object`'s order), its cell.
    pub(super) cell_of: Vec<u32>,
    /// Per cell, its part.
    pub(super) part_of: Vec<u32>,
    /// Parts in slice order.
    pub(super) parts: Vec<Part>,
    /// Per part, the parts of the slice below it rests on (sorted, unique).
    pub(super) below: Vec<Vec<u32>>,
    /// Per part, the ceiling's height above the floor at its centre (m; +∞ unseen).
    pub(super) headroom_m: Vec<f64>,
    /// The occupied cells (slice, x, y) and where each is in `cells`.
    pub(super) cells: Vec<(u32, i32, i32)>,
    pub(super) index: HashMap<(u32, i32, i32), u32>,
}

impl Slices {
    pub(super) fn of(
        pts: &[[f32; 3]],
        object: &[usize],
        structure: &Structure,
        params: &SegmentParams,
    ) -> Slices {
        let (cell_m, slice_m) = (params.cell_m, params.pipe_slice_m.max(0.01));
        let mut index: HashMap<(u32, i32, i32), u32> = HashMap::new();
        let mut cells: Vec<(u32, i32, i32)> = Vec::new();
        let cell_of = object
            .iter()
            .map(|&i| {
                let [x, y, z] = pts[i].map(f64::from);
                let above_m = z - structure.floor_z(x, y);
                let key = (
                    (above_m / slice_m).floor().max(0.0) as u32,
                    (x / cell_m).floor() as i32,
                    (y / cell_m).floor() as i32,
                );
                *index.entry(key).or_insert_with(|| {
                    cells.push(key);
                    cells.len() as u32 - 1
                })
            })
            .collect();
        let reach = (params.pipe_link_m / cell_m).round().max(1.0) as i32;
        let (part_of, parts) = parts_of(&cells, &index, reach);
        let below = rests_on(&cells, &index, &part_of, parts.len(), reach);
        let headroom_m = parts
            .iter()
            .map(|p| {
                let centre = |d: usize| (f64::from(p.lo[d] + p.hi[d]) / 2.0 + 0.5) * cell_m;
                let (x, y) = (centre(0), centre(1));
                structure.ceiling_z(x, y) - structure.floor_z(x, y)
            })
            .collect();
        Slices {
            cell_of,
            part_of,
            parts,
            below,
            headroom_m,
            cells,
            index,
        }
    }
}

/// Per cell its part, and the parts (numbered in slice order): the cells of
/// one slice within `reach` cells of each other.
fn parts_of(
    cells: &[(u32, i32, i32)],
    index: &HashMap<(u32, i32, i32), u32>,
    reach: i32,
) -> (Vec<u32>, Vec<Part>) {
    let mut roots: Vec<u32> = (0..cells.len() as u32).collect();
    for (c, &(s, x, y)) in cells.iter().enumerate() {
        for dx in -reach..=reach {
            for dy in -reach..=reach {
                if let Some(&n) = index.get(&(s, x + dx, y + dy)) {
                    union(&mut roots, c as u32, n);
                }
            }
        }
    }
    // Number the parts by (slice, lowest cell) so the order is the slices'.
    let mut order: Vec<u32> = (0..cells.len() as u32).collect();
    order.sort_by_key(|&c| cells[c as usize]);
    let mut number: HashMap<u32, u32> = HashMap::new();
    let mut parts: Vec<Part> = Vec::new();
    let mut part_of = vec![0u32; cells.len()];
    for c in order {
        let root = find(&mut roots, c);
        let (s, x, y) = cells[c as usize];
        let p = *number.entry(root).or_insert_with(|| {
            parts.push(Part {
                slice: s,
                lo: [x, y],
                hi: [x, y],
            });
            parts.len() as u32 - 1
        });
        let part = &mut parts[p as usize];
        part.lo = [part.lo[0].min(x), part.lo[1].min(y)];
        part.hi = [part.hi[0].max(x), part.hi[1].max(y)];
        part_of[c as usize] = p;
    }
    (part_of, parts)
}

/// Per part, the parts of the slice below within `reach` cells of one of its cells.
fn rests_on(
    cells: &[(u32, i32, i32)],
    index: &HashMap<(u32, i32, i32), u32>,
    part_of: &[u32],
    n_parts: usize,
    reach: i32,
) -> Vec<Vec<u32>> {
    let mut below: Vec<Vec<u32>> = vec![Vec::new(); n_parts];
    for (c, &(s, x, y)) in cells.iter().enumerate() {
        if s == 0 {
            continue;
        }
        let part = part_of[c] as usize;
        for dx in -reach..=reach {
            for dy in -reach..=reach {
                if let Some(&n) = index.get(&(s - 1, x + dx, y + dy)) {
                    below[part].push(part_of[n as usize]);
                }
            }
        }
    }
    for b in &mut below {
        b.sort_unstable();
        b.dedup();
    }
    below
}

pub(super) fn find(roots: &mut [u32], mut c: u32) -> u32 {
    while roots[c as usize] != c {
        let up = roots[roots[c as usize] as usize];
        roots[c as usize] = up;
        c = up;
    }
    c
}

pub(super) fn union(roots: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(roots, a), find(roots, b));
    if ra != rb {
        let (lo, hi) = (ra.min(rb), ra.max(rb));
        roots[hi as usize] = lo;
    }
}
