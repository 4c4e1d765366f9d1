//! A 3-D KD-tree over a cloud's local `f32` coordinates, built once and reused.
//!
//! A thin wrapper around kiddo's [`kiddo::ImmutableKdTree`] (which copes with
//! many identical coordinates, as on scanned planes). It owns a copy of the
//! points so that callers can ask for a neighbour's position, and it never
//! panics: an empty cloud gives a tree that finds nothing. Every neighbour
//! search takes a cap on the distance ("cap every neighbour search at the
//! largest distance that can still match", DESIGN.md).

use std::num::NonZeroUsize;

use kiddo::SquaredEuclidean;

/// One neighbour found by a query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    /// Index into the points the tree was built from.
    pub index: usize,
    /// Squared Euclidean distance to the query, m².
    pub distance_sq_m2: f32,
}

/// A KD-tree over local coordinates (offsets from a cloud's origin).
pub struct KdTree {
    tree: Option<kiddo::ImmutableKdTree<f32, 3>>,
    points: Vec<[f32; 3]>,
}

impl std::fmt::Debug for KdTree {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("KdTree")
            .field("points", &self.points.len())
            .finish()
    }
}

impl KdTree {
    /// Builds the tree. Non-finite points are kept in `points()` but can never
    /// be found (readers drop them anyway, so this only guards the invariant).
    pub fn build(points: &[[f32; 3]]) -> Self {
        let finite: Vec<[f32; 3]> = points
            .iter()
            .map(|p| {
                if p.iter().all(|c| c.is_finite()) {
                    *p
                } else {
                    [f32::MAX / 4.0; 3]
                }
            })
            .collect();
        let tree = if finite.is_empty() {
            None
        } else {
            kiddo::ImmutableKdTree::new_from_slice(&finite).ok()
        };
        KdTree {
            tree,
            points: points.to_vec(),
        }
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The points the tree was built from, in their original order.
    pub fn points(&self) -> &[[f32; 3]] {
        &self.points
    }

    /// The nearest point no farther than `max_distance_m`, if any.
    pub fn nearest_within(&self, query: &[f32; 3], max_distance_m: f32) -> Option<Neighbour> {
        let tree = self.tree.as_ref()?;
        let found = tree
            .query(query)
            .nearest_one::<SquaredEuclidean<f32>>()
            .execute();
        let index = found.item as usize;
        (found.distance <= max_distance_m * max_distance_m && index < self.points.len()).then_some(
            Neighbour {
                index,
                distance_sq_m2: found.distance,
            },
        )
    }

    /// Up to `k` nearest points, nearest first (no distance cap).
    pub fn k_nearest(&self, query: &[f32; 3], k: usize) -> Vec<Neighbour> {
        let (Some(tree), Some(k)) = (self.tree.as_ref(), NonZeroUsize::new(k)) else {
            return Vec::new();
        };
        let found = tree
            .query(query)
            .nearest_n::<SquaredEuclidean<f32>>(k)
            .execute();
        neighbours(found)
    }

    /// Up to `k` nearest points within `max_distance_m`, nearest first.
    pub fn k_nearest_within(
        &self,
        query: &[f32; 3],
        k: usize,
        max_distance_m: f32,
    ) -> Vec<Neighbour> {
        let (Some(tree), Some(k)) = (self.tree.as_ref(), NonZeroUsize::new(k)) else {
            return Vec::new();
        };
        let found = tree
            .query(query)
            .nearest_n::<SquaredEuclidean<f32>>(k)
            .within(max_distance_m * max_distance_m)
            .execute();
        neighbours(found)
    }

    /// Every point within `radius_m`, nearest first (ties by index, so the
    /// order does not depend on the tree's layout).
    pub fn within_radius(&self, query: &[f32; 3], radius_m: f32) -> Vec<Neighbour> {
        let Some(tree) = self.tree.as_ref() else {
            return Vec::new();
        };
        let found = tree
            .query(query)
            .within::<SquaredEuclidean<f32>>(radius_m * radius_m)
            .execute();
        let mut out = neighbours(found);
        out.sort_by(|a, b| {
            a.distance_sq_m2
                .total_cmp(&b.distance_sq_m2)
                .then(a.index.cmp(&b.index))
        });
        out
    }
}

/// kiddo's answers as [`Neighbour`]s, in the order kiddo gives them.
fn neighbours<P>(
    found: impl IntoIterator<Item = kiddo::QueryResultItem<P, u32, f32>>,
) -> Vec<Neighbour> {
    found
        .into_iter()
        .map(|r| Neighbour {
            index: r.item as usize,
            distance_sq_m2: r.distance,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_tree_finds_nothing() {
        let tree = KdTree::build(&[]);
        assert!(tree.is_empty());
        assert!(tree.nearest_within(&[0.0; 3], 10.0).is_none());
        assert!(tree.k_nearest(&[0.0; 3], 5).is_empty());
        assert!(tree.within_radius(&[0.0; 3], 1.0).is_empty());
    }

    #[test]
    fn finds_nearest_and_respects_cap() {
        let pts: Vec<[f32; 3]> = (0..100).map(|i| [i as f32 * 0.1, 0.0, 0.0]).collect();
        let tree = KdTree::build(&pts);
        let n = tree.nearest_within(&[0.52, 0.0, 0.0], 0.1).unwrap();
        assert_eq!(n.index, 5);
        assert!(tree.nearest_within(&[0.5, 5.0, 0.0], 1.0).is_none());
        let k = tree.k_nearest(&[0.0; 3], 3);
        assert_eq!(k.iter().map(|n| n.index).collect::<Vec<_>>(), vec![0, 1, 2]);
        assert_eq!(tree.within_radius(&[0.0; 3], 0.25).len(), 3);
        assert_eq!(tree.k_nearest_within(&[0.0; 3], 10, 0.15).len(), 2);
    }

    #[test]
    fn many_identical_points_are_fine() {
        let pts = vec![[1.0f32, 2.0, 3.0]; 1000];
        let tree = KdTree::build(&pts);
        assert_eq!(tree.within_radius(&[1.0, 2.0, 3.0], 0.01).len(), 1000);
    }
}
