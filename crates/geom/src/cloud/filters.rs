//! Point filters that need a neighbourhood search.
//!
//! [`has_neighbours`] (the stray test of every region) runs on a hash grid of
//! radius-sized cells: a point's neighbours within the radius lie in its own
//! and the 26 surrounding cells, and the count stops as soon as it is reached.
//! That answers exactly what a KD-tree's k-nearest-within query would (the
//! tests compare the two) at a fraction of its cost on dense crops.

use rayon::prelude::*;

use super::kdtree::KdTree;
use super::voxel::{cell_of, KeyMap};

/// The 27 cells about a point's cell, its own first.
const NEIGHBOUR_CELLS: [[i64; 3]; 27] = {
    let mut out = [[0i64; 3]; 27];
    let mut k = 1;
    let mut n = 0;
    while n < 27 {
        let d = [n as i64 % 3 - 1, (n as i64 / 3) % 3 - 1, n as i64 / 9 - 1];
        if !(d[0] == 0 && d[1] == 0 && d[2] == 0) {
            out[k] = d;
            k += 1;
        }
        n += 1;
    }
    out
};

/// Which points have at least `min_neighbours` other points within `radius_m`
/// (distance ≤ radius, squared in `f32`; stray returns and isolated noise do
/// not). Non-finite points have none. Parallel; deterministic.
pub fn has_neighbours(points: &[[f32; 3]], radius_m: f32, min_neighbours: usize) -> Vec<bool> {
    if points.is_empty() {
        return Vec::new();
    }
    if !(radius_m > 0.0 && radius_m.is_finite()) {
        return has_neighbours_by_tree(points, radius_m, min_neighbours);
    }
    let finite = |p: &[f32; 3]| p.iter().all(|c| c.is_finite());
    let mut order: Vec<([i64; 3], u32)> = points
        .par_iter()
        .enumerate()
        .filter(|(_, p)| finite(p))
        .map(|(i, p)| (cell_of(p, radius_m, 0.0), i as u32))
        .collect();
    order.par_sort_unstable();
    let mut ranges: KeyMap<(u32, u32)> = KeyMap::default();
    let mut start = 0usize;
    while start < order.len() {
        let key = order[start].0;
        let end = start + order[start..].partition_point(|(k, _)| *k == key);
        ranges.insert(key, (start as u32, end as u32));
        start = end;
    }
    let r2 = radius_m * radius_m;
    points
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            if !finite(p) {
                return false;
            }
            if min_neighbours == 0 {
                return true;
            }
            let c = cell_of(p, radius_m, 0.0);
            let mut found = 0usize;
            // The point's own cell first: on a dense surface it alone holds
            // enough neighbours, and the count stops there.
            for [dx, dy, dz] in NEIGHBOUR_CELLS {
                let Some(&(s, e)) = ranges.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) else {
                    continue;
                };
                for &(_, j) in &order[s as usize..e as usize] {
                    if j as usize == i {
                        continue;
                    }
                    let q = &points[j as usize];
                    let d = [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
                    if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= r2 {
                        found += 1;
                        if found >= min_neighbours {
                            return true;
                        }
                    }
                }
            }
            false
        })
        .collect()
}

/// [`has_neighbours`] by a KD-tree query (any radius, also infinite).
fn has_neighbours_by_tree(points: &[[f32; 3]], radius_m: f32, min_neighbours: usize) -> Vec<bool> {
    let tree = KdTree::build(points);
    points
        .par_iter()
        .map(|p| {
            p.iter().all(|c| c.is_finite())
                && tree.k_nearest_within(p, min_neighbours + 1, radius_m).len() > min_neighbours
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_answers_what_the_tree_does() {
        let mut rng = crate::rng::Rng::new(5);
        // Clumps, a sparse scatter and exact duplicates, around a non-zero offset.
        let mut pts: Vec<[f32; 3]> = (0..6000)
            .map(|i| {
                let spread = if i % 3 == 0 { 2.0 } else { 0.3 };
                let centre = (i % 7) as f64;
                [
                    (centre + rng.range(-spread, spread)) as f32 - 3.0,
                    (rng.range(-spread, spread) + 10.0) as f32,
                    rng.range(0.0, spread) as f32,
                ]
            })
            .collect();
        pts.extend_from_within(..50);
        for radius_m in [0.02, 0.05, 0.1, 0.3] {
            for min in [0, 1, 3, 8] {
                assert_eq!(
                    has_neighbours(&pts, radius_m, min),
                    has_neighbours_by_tree(&pts, radius_m, min),
                    "radius {radius_m} min {min}"
                );
            }
        }
        assert!(has_neighbours(&[], 0.1, 3).is_empty());
        assert_eq!(
            has_neighbours(&[[0.0; 3], [f32::NAN, 0.0, 0.0]], 0.1, 0),
            vec![true, false]
        );
    }
}
