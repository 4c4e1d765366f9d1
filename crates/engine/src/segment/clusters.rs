//! Clusters of what stands on the floor: connected components of the points'
//! footprint on a fine 2-D grid, with parts that occlusion cut apart merged again.
//!
//! Machines stand upright, so their footprints separate them even where a table
//! top overhangs its own legs. Two neighbouring components are the same machine
//! when the floor between them was never seen (the gap is a shadow); when the
//! scan saw floor between them they are two machines, however close.

use scan2twin_geom::cloud::voxel::floor_i64;

/// A dense 2-D grid over the xy bounds of the object points.
pub struct Grid {
    pub min: [f64; 2],
    pub cell_m: f64,
    pub nx: usize,
    pub ny: usize,
}

impl Grid {
    pub fn new(min: [f64; 2], max: [f64; 2], cell_m: f64) -> Grid {
        let nx = (((max[0] - min[0]) / cell_m).floor() as usize + 1).max(1);
        let ny = (((max[1] - min[1]) / cell_m).floor() as usize + 1).max(1);
        Grid {
            min,
            cell_m,
            nx,
            ny,
        }
    }

    pub fn index(&self, x: f64, y: f64) -> Option<usize> {
        let i = floor_i64((x - self.min[0]) / self.cell_m);
        let j = floor_i64((y - self.min[1]) / self.cell_m);
        if i < 0 || j < 0 || i >= self.nx as i64 || j >= self.ny as i64 {
            return None;
        }
        Some(j as usize * self.nx + i as usize)
    }
}

/// Labels occupied cells with 8-connected component ids (0 = empty). Returns the count.
pub fn components(occupied: &[bool], grid: &Grid) -> (Vec<u32>, u32) {
    let mut label = vec![0u32; occupied.len()];
    let mut next = 0u32;
    let mut stack = Vec::new();
    for start in 0..occupied.len() {
        if !occupied[start] || label[start] != 0 {
            continue;
        }
        next += 1;
        label[start] = next;
        stack.push(start);
        while let Some(c) = stack.pop() {
            let (i, j) = ((c % grid.nx) as i64, (c / grid.nx) as i64);
            for dj in -1..=1 {
                for di in -1..=1 {
                    let (a, b) = (i + di, j + dj);
                    if a < 0 || b < 0 || a >= grid.nx as i64 || b >= grid.ny as i64 {
                        continue;
                    }
                    let n = b as usize * grid.nx + a as usize;
                    if occupied[n] && label[n] == 0 {
                        label[n] = next;
                        stack.push(n);
                    }
                }
            }
        }
    }
    (label, next)
}

/// A union-find over component ids.
pub struct Merges {
    parent: Vec<u32>,
}

impl Merges {
    pub fn new(n: u32) -> Self {
        Merges {
            parent: (0..=n).collect(),
        }
    }

    pub fn find(&mut self, mut a: u32) -> u32 {
        while self.parent[a as usize] != a {
            let p = self.parent[self.parent[a as usize] as usize];
            self.parent[a as usize] = p;
            a = p;
        }
        a
    }

    /// Joins two sets; the smaller id becomes the root so results do not depend on order.
    pub fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            let (lo, hi) = (ra.min(rb), ra.max(rb));
            self.parent[hi as usize] = lo;
        }
    }
}

/// The xy bounds of a component, in grid cells, inclusive.
#[derive(Debug, Clone, Copy)]
pub struct CellBox {
    pub i0: usize,
    pub j0: usize,
    pub i1: usize,
    pub j1: usize,
}

impl CellBox {
    pub fn gap_cells(&self, other: &CellBox) -> usize {
        let gx = (other.i0 as i64 - self.i1 as i64)
            .max(self.i0 as i64 - other.i1 as i64)
            .max(0);
        let gy = (other.j0 as i64 - self.j1 as i64)
            .max(self.j0 as i64 - other.j1 as i64)
            .max(0);
        gx.max(gy) as usize
    }
}

/// Cell bounds of every component (index = component id; entry 0 unused).
pub fn cell_boxes(label: &[u32], count: u32, grid: &Grid) -> Vec<Option<CellBox>> {
    let mut boxes: Vec<Option<CellBox>> = vec![None; count as usize + 1];
    for (c, &l) in label.iter().enumerate() {
        if l == 0 {
            continue;
        }
        let (i, j) = (c % grid.nx, c / grid.nx);
        let b = boxes[l as usize].get_or_insert(CellBox {
            i0: i,
            j0: j,
            i1: i,
            j1: j,
        });
        b.i0 = b.i0.min(i);
        b.j0 = b.j0.min(j);
        b.i1 = b.i1.max(i);
        b.j1 = b.j1.max(j);
    }
    boxes
}

/// Whether the empty cells between two components were seen as floor.
/// Looks at the cells inside both boxes grown by `reach` cells that belong to
/// neither component; returns the share of them with floor points.
pub fn floor_seen_between(
    a: u32,
    b: u32,
    boxes: &[Option<CellBox>],
    label: &[u32],
    floor_seen: &[bool],
    grid: &Grid,
    reach: usize,
) -> f64 {
    let (Some(ba), Some(bb)) = (boxes[a as usize], boxes[b as usize]) else {
        return 1.0;
    };
    let i0 = ba.i0.saturating_sub(reach).max(bb.i0.saturating_sub(reach));
    let j0 = ba.j0.saturating_sub(reach).max(bb.j0.saturating_sub(reach));
    let i1 = (ba.i1 + reach).min(bb.i1 + reach).min(grid.nx - 1);
    let j1 = (ba.j1 + reach).min(bb.j1 + reach).min(grid.ny - 1);
    if i0 > i1 || j0 > j1 {
        return 1.0;
    }
    let (mut empty, mut seen) = (0usize, 0usize);
    for j in j0..=j1 {
        for i in i0..=i1 {
            let c = j * grid.nx + i;
            if label[c] != 0 {
                continue;
            }
            empty += 1;
            if floor_seen[c] {
                seen += 1;
            }
        }
    }
    if empty == 0 {
        return 0.0;
    }
    seen as f64 / empty as f64
}

/// The share of floor seen strictly between two boxes that face each other
/// across a gap: separated along one axis and overlapping along the other by
/// at least half the shorter side. `None` when they do not face each other.
/// Two walls of one solid machine taller than every scanner face each other
/// over floor no station can see (it is under the machine).
pub fn floor_seen_in_gap(
    a: CellBox,
    b: CellBox,
    label: &[u32],
    floor_seen: &[bool],
    grid: &Grid,
) -> Option<f64> {
    let facing = |a0: usize, a1: usize, b0: usize, b1: usize| {
        let (lo, hi) = (a0.max(b0), a1.min(b1));
        let shorter = (a1 - a0).min(b1 - b0) + 1;
        (hi >= lo && 2 * (hi - lo + 1) >= shorter).then_some((lo, hi))
    };
    let (is, js) = if a.i1 < b.i0 || b.i1 < a.i0 {
        let (left, right) = if a.i1 < b.i0 { (a, b) } else { (b, a) };
        (
            (left.i1 + 1, right.i0.checked_sub(1)?),
            facing(a.j0, a.j1, b.j0, b.j1)?,
        )
    } else if a.j1 < b.j0 || b.j1 < a.j0 {
        let (low, high) = if a.j1 < b.j0 { (a, b) } else { (b, a) };
        (
            facing(a.i0, a.i1, b.i0, b.i1)?,
            (low.j1 + 1, high.j0.checked_sub(1)?),
        )
    } else {
        return None;
    };
    let (mut empty, mut seen) = (0usize, 0usize);
    for j in js.0..=js.1.min(grid.ny - 1) {
        for i in is.0..=is.1.min(grid.nx - 1) {
            let c = j * grid.nx + i;
            if label[c] == 0 {
                empty += 1;
                seen += usize::from(floor_seen[c]);
            }
        }
    }
    Some(if empty == 0 {
        0.0
    } else {
        seen as f64 / empty as f64
    })
}
