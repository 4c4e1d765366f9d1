//! Point filters that need a neighbourhood search.

use super::kdtree::KdTree;

/// Which points have at least `min_neighbours` other points within `radius_m`
/// (stray returns and isolated noise do not). Parallel; deterministic.
pub fn has_neighbours(points: &[[f32; 3]], radius_m: f32, min_neighbours: usize) -> Vec<bool> {
    use rayon::prelude::*;
    if points.is_empty() {
        return Vec::new();
    }
    let tree = KdTree::build(points);
    points
        .par_iter()
        .map(|p| tree.k_nearest_within(p, min_neighbours + 1, radius_m).len() > min_neighbours)
        .collect()
}
