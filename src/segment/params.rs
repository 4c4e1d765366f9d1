//! The segmentation's settings, each with its default for factory halls.

use serde::{Deserialize, Serialize};

/// Settings of the segmentation, with defaults for factory halls.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SegmentParams {
    /// Fine grid cell for footprints (m).
    pub cell_m: f64,
    /// Coarse cell for floor/ceiling statistics (m).
    pub structure_cell_m: f64,
    /// Points up to this above the floor (below the ceiling) belong to it (m).
    pub floor_margin_m: f64,
    /// Points within this of a wall plane belong to the wall (m).
    pub wall_margin_m: f64,
    pub plane_inlier_m: f64,
    pub plane_iterations: usize,
    pub max_plane_candidates: usize,
    pub max_floor_tilt_deg: f64,
    /// A second floor level must cover at least this area (m²) …
    pub min_floor_level_area_m2: f64,
    /// … and lie within this height of the main floor (m).
    pub max_step_m: f64,
    pub min_ceiling_area_m2: f64,
    pub min_ceiling_height_m: f64,
    pub max_walls: usize,
    pub min_wall_length_m: f64,
    pub min_wall_height_m: f64,
    /// Components closer than this are parts of one machine, whatever was seen
    /// between them: two machines this close leave no walkway (m).
    pub join_gap_m: f64,
    /// Components whose outlines (convex hulls) overlap by at least this share of
    /// the smaller outline are parts of one machine (an L-shaped part beside a box).
    pub merge_hull_overlap: f64,
    /// Components closer than this may be parts of one machine (m) …
    pub merge_gap_m: f64,
    /// … and are merged when less than this share of the floor between them was seen.
    pub merge_max_floor_seen: f64,
    /// Components facing each other across a gap up to this wide, over floor no
    /// station saw at all, are the sides of one machine taller than every
    /// scanner (m); 0 turns this off.
    pub merge_unseen_gap_m: f64,
    /// Columns: reach at least this share of the floor-to-ceiling height …
    pub column_height_share: f64,
    /// … with a footprint of at most this (m²).
    pub max_column_area_m2: f64,
    /// Footprint cell for finding columns (m).
    pub column_cell_m: f64,
    /// Object points with fewer than two others within this are strays (m).
    pub stray_radius_m: f64,
    /// Clutter: clusters lower than this (m), …
    pub min_height_m: f64,
    /// … with a footprint smaller than this (m²), …
    pub min_footprint_m2: f64,
    /// … or with fewer points are dropped.
    pub min_points: usize,
    /// Each region's box reaches this far beyond its cluster's points, to the sides
    /// and up (m): registration then sees the machine's edges that noise, strays
    /// removal or a thin shadow cut off, as in a box a person would draw.
    pub region_margin_m: f64,
    pub seed: u64,
}

impl Default for SegmentParams {
    fn default() -> Self {
        SegmentParams {
            cell_m: 0.05,
            structure_cell_m: 0.5,
            floor_margin_m: 0.04,
            wall_margin_m: 0.06,
            plane_inlier_m: 0.025,
            plane_iterations: 400,
            max_plane_candidates: 40_000,
            max_floor_tilt_deg: 8.0,
            min_floor_level_area_m2: 25.0,
            max_step_m: 0.6,
            min_ceiling_area_m2: 20.0,
            min_ceiling_height_m: 2.5,
            max_walls: 8,
            min_wall_length_m: 5.0,
            min_wall_height_m: 2.0,
            join_gap_m: 0.2,
            merge_hull_overlap: 0.2,
            merge_gap_m: 0.45,
            merge_max_floor_seen: 0.25,
            merge_unseen_gap_m: 2.5,
            column_height_share: 0.8,
            max_column_area_m2: 1.5,
            stray_radius_m: 0.15,
            column_cell_m: 0.1,
            min_height_m: 0.1,
            min_footprint_m2: 0.04,
            min_points: 100,
            region_margin_m: 0.1,
            seed: 1,
        }
    }
}
