//! A fast grid for the segmentation's per-point floor and ceiling passes:
//! [`CellExtremes`], the lowest or highest z per coarse floor cell in a dense
//! array instead of a `BTreeMap` probed twice per point. (The stray test runs
//! on [`crate::cloud::filters::has_neighbours`]' hash grid.)

/// The lowest (or highest) z per floor cell of `cell_m`, in a dense array
/// over the points' footprint; `None` when that array would be too large.
pub struct CellExtremes {
    i0: i64,
    j0: i64,
    nx: usize,
    ny: usize,
    cell_m: f64,
    z: Vec<f32>,
}

/// Cells of the dense array at most (a 2 km square at 0.5 m).
const MAX_CELLS: usize = 16 << 20;

impl CellExtremes {
    pub fn new(points: &[[f32; 3]], cell_m: f64, lowest: bool) -> Option<CellExtremes> {
        let key = |v: f32| (v as f64 / cell_m).floor() as i64;
        let (mut lo, mut hi) = ([i64::MAX; 2], [i64::MIN; 2]);
        for p in points {
            for a in 0..2 {
                let k = key(p[a]);
                lo[a] = lo[a].min(k);
                hi[a] = hi[a].max(k);
            }
        }
        if points.is_empty() {
            return None;
        }
        let nx = usize::try_from(hi[0].checked_sub(lo[0])?.checked_add(1)?).ok()?;
        let ny = usize::try_from(hi[1].checked_sub(lo[1])?.checked_add(1)?).ok()?;
        if nx.checked_mul(ny)? > MAX_CELLS {
            return None;
        }
        let init = if lowest {
            f32::INFINITY
        } else {
            f32::NEG_INFINITY
        };
        let mut grid = CellExtremes {
            i0: lo[0],
            j0: lo[1],
            nx,
            ny,
            cell_m,
            z: vec![init; nx * ny],
        };
        for p in points {
            let c = grid.index(p);
            let e = &mut grid.z[c];
            if (lowest && p[2] < *e) || (!lowest && p[2] > *e) {
                *e = p[2];
            }
        }
        Some(grid)
    }

    fn index(&self, p: &[f32; 3]) -> usize {
        let i = (p[0] as f64 / self.cell_m).floor() as i64 - self.i0;
        let j = (p[1] as f64 / self.cell_m).floor() as i64 - self.j0;
        (i.clamp(0, self.nx as i64 - 1) as usize) * self.ny
            + j.clamp(0, self.ny as i64 - 1) as usize
    }

    /// The extreme z of `p`'s cell.
    pub fn at(&self, p: &[f32; 3]) -> f32 {
        self.z[self.index(p)]
    }
}
