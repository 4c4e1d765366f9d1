//! The segmentation's settings, each with its default for factory halls.

use serde::{Deserialize, Serialize};

/// Settings of the segmentation, with defaults for factory halls (the
/// `[segment]` section of the configuration; a key left out keeps its default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SegmentParams {
    /// Fine grid cell for footprints (m). Default 0.05.
    pub cell_m: f64,
    /// A scan whose footprint grid would hold more cells than this gets coarser
    /// cells instead (bounded memory on very large sites). Default 64000000.
    pub max_footprint_cells: usize,
    /// Coarse cell for floor/ceiling statistics (m). Default 0.5.
    pub structure_cell_m: f64,
    /// Per coarse cell, the points within this of its lowest (highest) point
    /// vote for the floor (ceiling) (m). Default 0.15.
    pub extreme_band_m: f64,
    /// Points up to this above the floor (below the ceiling) belong to it (m). Default 0.04.
    pub floor_margin_m: f64,
    /// Points down to this many `floor_margin_m` below the floor are floor
    /// points too (deeper ones are building: a pit, noise). Default 3.
    pub floor_depth_margins: f64,
    /// Points within this of a wall plane belong to the wall (m). Default 0.06.
    pub wall_margin_m: f64,
    /// A point within this of a plane is one of its inliers (m). Default 0.025.
    pub plane_inlier_m: f64,
    /// Plane hypotheses tried per plane (RANSAC iterations). Default 400.
    pub plane_iterations: usize,
    /// Plane searches score hypotheses on at most this many points (evenly
    /// thinned). Default 40000.
    pub max_plane_candidates: usize,
    /// The floor, its levels and the ceiling may tilt at most this (degrees). Default 8.
    pub max_floor_tilt_deg: f64,
    /// A floor, floor level or ceiling plane needs at least this many inliers. Default 50.
    pub min_horizontal_plane_points: usize,
    /// At most this many floor levels (steps, platforms) besides the main floor. Default 3.
    pub max_floor_levels: usize,
    /// A second floor level must cover at least this area (m²) … Default 25.
    pub min_floor_level_area_m2: f64,
    /// … and lie within this height of the main floor (m). Default 0.6.
    pub max_step_m: f64,
    /// The ceiling must cover at least this area (m²) … Default 20.
    pub min_ceiling_area_m2: f64,
    /// … and stand at least this high above the floor (m). Default 2.5.
    pub min_ceiling_height_m: f64,
    /// Walls found at most. Default 8.
    pub max_walls: usize,
    /// A wall may tilt at most this from vertical (degrees). Default 3.
    pub max_wall_tilt_deg: f64,
    /// A wall plane needs at least this many inliers. Default 200.
    pub min_wall_plane_points: usize,
    /// A wall is at least this long (m) … Default 5.
    pub min_wall_length_m: f64,
    /// … and this high (m), … Default 2.
    pub min_wall_height_m: f64,
    /// … and spans at least this share of the floor-to-ceiling height. Default 0.7.
    pub min_wall_height_share: f64,
    /// A wall's length and height are measured between these quantiles of its
    /// inliers (the share ignored at each end: strays). Default 0.01.
    pub wall_extent_trim_share: f64,
    /// A wall's inliers hold at least this share of the `structure_cell_m`
    /// cells of its length × height: a surface, not a pipe along the ceiling
    /// with its risers in one plane. Default 0.4.
    pub min_wall_cover_share: f64,
    /// Components closer than this are parts of one machine, whatever was seen
    /// between them: two machines this close leave no walkway (m). Default 0.2.
    pub join_gap_m: f64,
    /// Components whose outlines (convex hulls) overlap by at least this share of
    /// the smaller outline are parts of one machine (an L-shaped part beside a box). Default 0.2.
    pub merge_hull_overlap: f64,
    /// Components closer than this may be parts of one machine (m) … Default 0.45.
    pub merge_gap_m: f64,
    /// … and are merged when less than this share of the floor between them
    /// was seen. Default 0.25.
    pub merge_max_floor_seen: f64,
    /// Floor cells with floor points count as seen together with this many
    /// cells around them (the floor's point spacing; cells). Default 2.
    pub floor_seen_spread_cells: usize,
    /// Components facing each other across a gap up to this wide, over floor no
    /// station saw at all, are the sides of one machine taller than every
    /// scanner (m); 0 turns this off. Default 2.5.
    pub merge_unseen_gap_m: f64,
    /// At most this share of the floor in such a gap seen, and it counts as
    /// unseen (a few cells of spilled floor points at the walls' feet). Default 0.05.
    pub merge_unseen_max_floor_seen: f64,
    /// Columns: reach at least this share of the floor-to-ceiling height … Default 0.8.
    pub column_height_share: f64,
    /// … with a footprint of at most this (m²). Default 1.5.
    pub max_column_area_m2: f64,
    /// Footprint cell for finding columns (m). Default 0.1.
    pub column_cell_m: f64,
    /// Columns: a column's cell holds points over at least this share of its
    /// height (a machine's top under a pipe along the ceiling is no column). Default 0.5.
    pub column_fill_share: f64,
    /// Object points with fewer than `stray_min_neighbours` others within this
    /// are strays (m). Default 0.15.
    pub stray_radius_m: f64,
    /// … (the number of others). Default 2.
    pub stray_min_neighbours: usize,
    /// Pipework (`pipework/`): a part resting on nothing seen this high above
    /// the floor, or a pipe rising this high into the ceiling, is pipework, ducts
    /// or trays, never a facility (m); 0 turns the step off. Default 0 (off)
    /// until every rescan kind is measured with it on over several seeds; 2 for
    /// piped plants. In a simulated hall it takes only stray points hanging
    /// 2–3 m up (about 50 of 5 M), yet that once tipped the settling of the
    /// site alignment (6.3 → 38.5 mm; `align::settle` no longer hangs on it).
    pub overhead_from_m: f64,
    /// Pipework: the object points are cut into horizontal slices this high (m). Default 0.1.
    pub pipe_slice_m: f64,
    /// Pipework: cells of one slice this close are one part, and a part rests on
    /// the parts of the slice below this close to it (m). Default 0.1.
    pub pipe_link_m: f64,
    /// Pipework: a part at most this wide (and at most `pipe_width_share` of the
    /// widest part below it) is a pipe's cross-section (m). Default 0.5.
    pub pipe_max_width_m: f64,
    /// Pipework: a pipe's cross-section is at most this share of the widest
    /// part below it. Default 0.6.
    pub pipe_width_share: f64,
    /// Pipework: a pipe rising at least this far into a part reaching
    /// `pipe_spread_m` beyond the unit it rose from turns along the ceiling:
    /// both are pipework (m). Default 0.5.
    pub pipe_min_run_m: f64,
    /// Pipework: how far beyond its unit a part on a pipe reaches to be
    /// pipework turned along the ceiling (m). Default 0.3.
    pub pipe_spread_m: f64,
    /// Pipework: a pipe ending this close under a ceiling that was seen, or
    /// under pipework, rises into it (m). Default 0.3.
    pub pipe_gap_m: f64,
    /// Clutter: clusters lower than this (m), … Default 0.1.
    pub min_height_m: f64,
    /// … with a footprint smaller than this (m²), … Default 0.04.
    pub min_footprint_m2: f64,
    /// … or with fewer points are dropped. Default 100.
    pub min_points: usize,
    /// Each region's box reaches this far beyond its cluster's points, to the sides
    /// and up (m): registration then sees the machine's edges that noise, strays
    /// removal or a thin shadow cut off, as in a box a person would draw. Default 0.1.
    pub region_margin_m: f64,
    /// Seed of the plane searches' random draws (deterministic per seed). Default 1.
    pub seed: u64,
}

impl Default for SegmentParams {
    fn default() -> Self {
        SegmentParams {
            cell_m: 0.05,
            max_footprint_cells: 64_000_000,
            structure_cell_m: 0.5,
            extreme_band_m: 0.15,
            floor_margin_m: 0.04,
            floor_depth_margins: 3.0,
            wall_margin_m: 0.06,
            plane_inlier_m: 0.025,
            plane_iterations: 400,
            max_plane_candidates: 40_000,
            max_floor_tilt_deg: 8.0,
            min_horizontal_plane_points: 50,
            max_floor_levels: 3,
            min_floor_level_area_m2: 25.0,
            max_step_m: 0.6,
            min_ceiling_area_m2: 20.0,
            min_ceiling_height_m: 2.5,
            max_walls: 8,
            max_wall_tilt_deg: 3.0,
            min_wall_plane_points: 200,
            min_wall_length_m: 5.0,
            min_wall_height_m: 2.0,
            min_wall_height_share: 0.7,
            wall_extent_trim_share: 0.01,
            min_wall_cover_share: 0.4,
            join_gap_m: 0.2,
            merge_hull_overlap: 0.2,
            merge_gap_m: 0.45,
            merge_max_floor_seen: 0.25,
            floor_seen_spread_cells: 2,
            merge_unseen_gap_m: 2.5,
            merge_unseen_max_floor_seen: 0.05,
            column_height_share: 0.8,
            max_column_area_m2: 1.5,
            stray_radius_m: 0.15,
            stray_min_neighbours: 2,
            column_cell_m: 0.1,
            column_fill_share: 0.5,
            overhead_from_m: 0.0,
            pipe_slice_m: 0.1,
            pipe_link_m: 0.1,
            pipe_max_width_m: 0.5,
            pipe_width_share: 0.6,
            pipe_min_run_m: 0.5,
            pipe_spread_m: 0.3,
            pipe_gap_m: 0.3,
            min_height_m: 0.1,
            min_footprint_m2: 0.04,
            min_points: 100,
            region_margin_m: 0.1,
            seed: 1,
        }
    }
}
