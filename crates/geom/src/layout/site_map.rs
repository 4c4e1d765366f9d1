//! The site map: what a layout's scan saw of the building and everything in
//! it, kept compactly in `layout.json` so the next scan can be aligned to the
//! site even where no facility has a library model (an empty hall, a room of
//! dummies) — walls, columns, racks and dummies are a site too.
//!
//! The map is a floor plan of `cell_m` cells. Each occupied cell keeps the
//! centroid of its points in plan (to 1/256 of a cell, so a wall is not moved
//! to a cell centre) and the lowest and highest height above the floor its
//! points reach (2.5 cm steps). That is enough to rebuild the vertical
//! surfaces and the tops of what stood there ([`SiteMap::surface_points`]),
//! at 8 bytes a cell: a 30 × 20 m hall is ~10–30 KB.

use base64::Engine as _;
use serde::{Deserialize, Serialize};

/// One occupied plan cell, or one slab of its height (a cell may have several
/// records, one per slab, each with its centroid and marks).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapCell {
    /// The cell's index on the plan grid (x, y).
    pub index: [i16; 2],
    /// The points' centroid within the cell, in 1/256 of a cell from its corner.
    pub centroid: [u8; 2],
    /// Lowest and highest point above the floor, in [`Z_STEP_M`] steps.
    pub z_steps: [u8; 2],
}

/// Height resolution of a cell's low and high marks (m).
pub const Z_STEP_M: f64 = 0.025;
const RECORD_BYTES: usize = 8;

/// The site map of a layout (module doc). `cells` is the base64 of the cells'
/// 8-byte records (little-endian `i16` x, `i16` y, `u8` centroid x, y, `u8`
/// low, high), sorted by index and marks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SiteMap {
    /// Plan cell (m).
    pub cell_m: f64,
    /// Site-frame x, y of the corner of cell (0, 0) (m).
    pub origin_m: [f64; 2],
    /// The floor's height in the site frame (m); heights are above it.
    pub floor_z_m: f64,
    /// The floor's unit normal in the site frame when it is not level (a site
    /// whose first scan was not levelled); absent = straight up. The cells are
    /// then of the site levelled: turned about `level_pivot_m` until this
    /// normal points up.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub floor_normal: Option<[f64; 3]>,
    /// The site-frame point the levelling turns about (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub level_pivot_m: Option<[f64; 3]>,
    /// How many cells `cells` holds.
    pub count: usize,
    pub cells: String,
}

/// A site map that does not decode.
#[derive(Debug, thiserror::Error)]
pub enum SiteMapError {
    #[error("site map: cells are not base64: {0}")]
    Base64(#[from] base64::DecodeError),
    #[error("site map: {bytes} bytes of cells for {count} cells of {RECORD_BYTES} bytes")]
    Length { bytes: usize, count: usize },
}

impl SiteMap {
    /// A map of `cells` (sorted and de-duplicated here).
    pub fn new(cell_m: f64, origin_m: [f64; 2], floor_z_m: f64, mut cells: Vec<MapCell>) -> Self {
        cells.sort_by_key(|c| (c.index, c.z_steps));
        cells.dedup_by_key(|c| (c.index, c.z_steps));
        let mut bytes = Vec::with_capacity(cells.len() * RECORD_BYTES);
        for c in &cells {
            bytes.extend_from_slice(&c.index[0].to_le_bytes());
            bytes.extend_from_slice(&c.index[1].to_le_bytes());
            bytes.extend_from_slice(&c.centroid);
            bytes.extend_from_slice(&c.z_steps);
        }
        SiteMap {
            cell_m,
            origin_m,
            floor_z_m,
            floor_normal: None,
            level_pivot_m: None,
            count: cells.len(),
            cells: base64::engine::general_purpose::STANDARD.encode(bytes),
        }
    }

    /// The cells, sorted by index and marks.
    pub fn decode(&self) -> Result<Vec<MapCell>, SiteMapError> {
        let bytes = base64::engine::general_purpose::STANDARD.decode(&self.cells)?;
        if bytes.len() != self.count * RECORD_BYTES {
            return Err(SiteMapError::Length {
                bytes: bytes.len(),
                count: self.count,
            });
        }
        Ok(bytes
            .chunks_exact(RECORD_BYTES)
            .map(|r| MapCell {
                index: [
                    i16::from_le_bytes([r[0], r[1]]),
                    i16::from_le_bytes([r[2], r[3]]),
                ],
                centroid: [r[4], r[5]],
                z_steps: [r[6], r[7]],
            })
            .collect())
    }

    /// A cell's centroid in the site frame (x, y in m).
    pub fn centre_of(&self, c: &MapCell) -> [f64; 2] {
        let at = |k: usize| {
            self.origin_m[k]
                + (c.index[k] as f64 + (c.centroid[k] as f64 + 0.5) / 256.0) * self.cell_m
        };
        [at(0), at(1)]
    }

    /// Points on what the map saw, in the site frame: per cell its low and
    /// high mark and points every `step_m` between (the vertical surfaces),
    /// at the cell's centroid.
    pub fn surface_points(&self, cells: &[MapCell], step_m: f64) -> Vec<[f64; 3]> {
        let mut out = Vec::with_capacity(cells.len() * 4);
        for c in cells {
            let [x, y] = self.centre_of(c);
            let lo = c.z_steps[0] as f64 * Z_STEP_M;
            let hi = c.z_steps[1] as f64 * Z_STEP_M;
            let mut h = lo;
            while h < hi {
                out.push([x, y, self.floor_z_m + h]);
                h += step_m.max(Z_STEP_M);
            }
            out.push([x, y, self.floor_z_m + hi]);
        }
        out
    }

    /// This map with `older`'s cells added where this one saw nothing within
    /// `keep_m` (a part of the site the newer scan did not cover keeps what the
    /// older saw). Both must share the grid (cell and origin); else `self`.
    pub fn with_unseen_of(&self, older: &SiteMap, keep_m: f64) -> Result<SiteMap, SiteMapError> {
        let same_level = older.floor_normal.is_some() == self.floor_normal.is_some();
        if older.cell_m != self.cell_m || older.origin_m != self.origin_m || !same_level {
            return Ok(self.clone());
        }
        let mine = self.decode()?;
        let reach = (keep_m / self.cell_m).ceil() as i32;
        let near: std::collections::HashSet<(i32, i32)> =
            mine.iter().map(|c| bucket(c, reach)).collect();
        let blocked = |c: &MapCell| {
            let (i, j) = bucket(c, reach);
            (-1..=1).any(|di| (-1..=1).any(|dj| near.contains(&(i + di, j + dj))))
        };
        let mut cells = mine.clone();
        cells.extend(older.decode()?.into_iter().filter(|c| !blocked(c)));
        let mut merged = SiteMap::new(self.cell_m, self.origin_m, self.floor_z_m, cells);
        merged.floor_normal = self.floor_normal;
        merged.level_pivot_m = self.level_pivot_m;
        Ok(merged)
    }
}

/// The `reach`-cell bucket a cell falls in (floor division, so negative
/// indices bucket like positive ones).
fn bucket(c: &MapCell, reach: i32) -> (i32, i32) {
    let r = reach.max(1);
    (
        (c.index[0] as i32).div_euclid(r),
        (c.index[1] as i32).div_euclid(r),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(i: i16, j: i16) -> MapCell {
        MapCell {
            index: [i, j],
            centroid: [128, 0],
            z_steps: [4, 80],
        }
    }

    #[test]
    fn cells_survive_the_round_trip_through_json() {
        let map = SiteMap::new(
            0.1,
            [-3.0, 2.0],
            0.25,
            vec![cell(5, -7), cell(-300, 20), cell(5, -7)],
        );
        assert_eq!(map.count, 2);
        let back: SiteMap = serde_json::from_str(&serde_json::to_string(&map).unwrap()).unwrap();
        let cells = back.decode().unwrap();
        assert_eq!(cells, vec![cell(-300, 20), cell(5, -7)]);
        let [x, y] = back.centre_of(&cells[1]);
        assert!((x - (-3.0 + 0.55 + 0.1 / 512.0)).abs() < 1e-9, "{x}");
        assert!((y - (2.0 - 0.7 + 0.1 / 512.0)).abs() < 1e-9, "{y}");
    }

    #[test]
    fn a_truncated_map_is_an_error_not_a_shorter_map() {
        let mut map = SiteMap::new(0.1, [0.0; 2], 0.0, vec![cell(1, 1), cell(2, 2)]);
        map.count = 3;
        assert!(matches!(map.decode(), Err(SiteMapError::Length { .. })));
    }

    #[test]
    fn surface_points_span_each_cell_low_to_high() {
        let map = SiteMap::new(0.1, [0.0; 2], 1.0, vec![cell(0, 0)]);
        let pts = map.surface_points(&map.decode().unwrap(), 0.5);
        let z: Vec<f64> = pts.iter().map(|p| p[2]).collect();
        assert_eq!(z.first().copied(), Some(1.1));
        assert!((z.last().unwrap() - 3.0).abs() < 1e-9, "{z:?}");
        assert_eq!(z.len(), 5);
    }

    #[test]
    fn an_older_map_fills_only_what_the_newer_did_not_see() {
        let newer = SiteMap::new(0.1, [0.0; 2], 0.0, vec![cell(0, 0)]);
        let older = SiteMap::new(0.1, [0.0; 2], 0.0, vec![cell(1, 1), cell(100, 0)]);
        let merged = newer.with_unseen_of(&older, 0.5).unwrap();
        let idx: Vec<[i16; 2]> = merged.decode().unwrap().iter().map(|c| c.index).collect();
        assert_eq!(idx, vec![[0, 0], [100, 0]]);
    }
}
