//! Where a placed model and the scan disagree: every scan point inside the
//! placed model's box (grown by a margin, the floor left out) is measured to
//! the model's surface — point-to-plane to the nearest surface sample of the
//! bank's finest level, so the samples' spacing does not count as deviation —
//! and the distances are gathered into a top-down grid in the site frame (the
//! mean per cell: a heat map a planner lays over the floor plan).
//!
//! A model that fits shows millimetres to a few centimetres (the scan's noise,
//! the model's simplifications); a look-alike, or a pose that is off, shows
//! whole cells at decimetres. Distances are capped at `max_distance_m`: a
//! point that far from the model is not its surface at all (a neighbour, a
//! person), and it counts as that far.

use super::super::Twin;
use scan2twin_engine::register::bank::finest;
use scan2twin_engine::register::prepared::Levels;
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::layout::{Placement, DUMMY_MODEL};

/// How a deviation map is made. Defaults beside each field.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DeviationParams {
    /// Grid cell, metres. Default 0.1.
    pub cell_m: f64,
    /// The model's box is grown by this on every side before its points are
    /// taken (m). Default 0.1.
    pub margin_m: f64,
    /// Points up to this above the model's base are floor, left out (m). Default 0.03.
    pub floor_clear_m: f64,
    /// Distances are capped here (m). Default 0.3.
    pub max_distance_m: f64,
}

impl Default for DeviationParams {
    fn default() -> Self {
        DeviationParams {
            cell_m: 0.1,
            margin_m: 0.1,
            floor_clear_m: 0.03,
            max_distance_m: 0.3,
        }
    }
}

/// The deviation map of one facility.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviationMap {
    pub facility: String,
    pub model: String,
    pub cell_m: f64,
    /// World x, y of the grid's lower left corner (m).
    pub origin_m: [f64; 2],
    pub cols: usize,
    pub rows: usize,
    /// Row-major from `origin_m` (row 0 is the southmost, +y up): the mean
    /// distance of the cell's points (m), `None` for a cell without points.
    pub cells: Vec<Option<f64>>,
    /// Scan points measured.
    pub points: usize,
    pub mean_m: f64,
    /// 95th percentile of the distances (m).
    pub p95_m: f64,
    pub max_m: f64,
}

/// Why there is no map.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DeviationError {
    #[error("{0} is a dummy: it has no model to measure against")]
    Dummy(String),
    #[error("model {model:?} of {facility} is not in the library's bank")]
    UnknownModel { facility: String, model: String },
    #[error("model {model:?} of {facility} has no surface samples: {reason}")]
    NoSamples {
        facility: String,
        model: String,
        reason: String,
    },
    #[error("the scan holds no points inside the box of {0}")]
    NoPoints(String),
    #[error("cell_m must be between 1 cm and 2 m, got {0}")]
    BadCell(f64),
}

/// The deviation map of `placement` in `cloud` (module doc).
pub fn deviation_map(
    twin: &Twin,
    cloud: &PointCloud,
    placement: &Placement,
    params: &DeviationParams,
) -> Result<DeviationMap, DeviationError> {
    let facility = placement.facility.clone();
    if !(0.01..=2.0).contains(&params.cell_m) {
        return Err(DeviationError::BadCell(params.cell_m));
    }
    if placement.model == DUMMY_MODEL {
        return Err(DeviationError::Dummy(facility));
    }
    let bank = twin.bank();
    let unknown = || DeviationError::UnknownModel {
        facility: facility.clone(),
        model: placement.model.clone(),
    };
    let index = bank
        .entries()
        .iter()
        .position(|e| e.name == placement.model)
        .ok_or_else(unknown)?;
    let entry = &bank.entries()[index];
    let prepared = bank
        .prepared(index, Levels::for_size(entry.diagonal_m()))
        .map_err(|u| DeviationError::NoSamples {
            facility: facility.clone(),
            model: placement.model.clone(),
            reason: u.reason,
        })?;
    let surface = finest(&prepared.pyramid).ok_or_else(unknown)?;
    let pose = placement.pose();
    let model_from_world = pose.inverse();
    let (lo, hi) = (entry.min, entry.max);
    let m = params.margin_m;
    let mut measured: Vec<([f64; 2], f64)> = Vec::new();
    for p in &cloud.points {
        let w: [f64; 3] = std::array::from_fn(|k| cloud.origin[k] + f64::from(p[k]));
        let q = model_from_world.apply(w);
        let inside = (0..3).all(|k| q[k] >= lo[k] - m && q[k] <= hi[k] + m);
        if !inside || q[2] <= lo[2] + params.floor_clear_m {
            continue;
        }
        let q32 = q.map(|v| v as f32);
        let d = match surface
            .tree
            .nearest_within(&q32, params.max_distance_m as f32)
        {
            Some(n) => {
                let s = surface.points[n.index];
                let dir: [f32; 3] = std::array::from_fn(|k| q32[k] - s[k]);
                match surface.normals.get(n.index) {
                    Some(nrm) => f64::from((0..3).map(|k| dir[k] * nrm[k]).sum::<f32>().abs()),
                    None => f64::from(n.distance_sq_m2.sqrt()),
                }
            }
            None => params.max_distance_m,
        };
        measured.push(([w[0], w[1]], d.min(params.max_distance_m)));
    }
    if measured.is_empty() {
        return Err(DeviationError::NoPoints(facility));
    }
    Ok(grid_of(
        &facility,
        &placement.model,
        &measured,
        params.cell_m,
    ))
}

/// The distances `measured` at world x, y gathered into a grid of `cell_m`.
fn grid_of(facility: &str, model: &str, measured: &[([f64; 2], f64)], cell_m: f64) -> DeviationMap {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for (xy, _) in measured {
        for k in 0..2 {
            lo[k] = lo[k].min(xy[k]);
            hi[k] = hi[k].max(xy[k]);
        }
    }
    let origin = lo.map(|v| (v / cell_m).floor() * cell_m);
    let cols = (((hi[0] - origin[0]) / cell_m).floor() as usize + 1).max(1);
    let rows = (((hi[1] - origin[1]) / cell_m).floor() as usize + 1).max(1);
    let mut sum = vec![(0.0f64, 0usize); cols * rows];
    for (xy, d) in measured {
        let i = (((xy[0] - origin[0]) / cell_m) as usize).min(cols - 1);
        let j = (((xy[1] - origin[1]) / cell_m) as usize).min(rows - 1);
        let cell = &mut sum[j * cols + i];
        cell.0 += d;
        cell.1 += 1;
    }
    let mut all: Vec<f64> = measured.iter().map(|(_, d)| *d).collect();
    all.sort_by(f64::total_cmp);
    let p95 = all[((all.len() - 1) as f64 * 0.95).round() as usize];
    DeviationMap {
        facility: facility.to_string(),
        model: model.to_string(),
        cell_m,
        origin_m: origin,
        cols,
        rows,
        cells: sum
            .iter()
            .map(|&(s, n)| (n > 0).then(|| s / n as f64))
            .collect(),
        points: all.len(),
        mean_m: all.iter().sum::<f64>() / all.len() as f64,
        p95_m: p95,
        max_m: all.last().copied().unwrap_or(0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_gather_into_cells_by_their_mean() {
        let measured = [
            ([0.05, 0.05], 0.01),
            ([0.06, 0.04], 0.03),
            ([0.25, 0.15], 0.2),
        ];
        let map = grid_of("F-0001", "m", &measured, 0.1);
        assert_eq!((map.cols, map.rows), (3, 2));
        assert!((map.cells[0].unwrap() - 0.02).abs() < 1e-12);
        assert!((map.cells[3 + 2].unwrap() - 0.2).abs() < 1e-12);
        assert_eq!(map.cells.iter().filter(|c| c.is_some()).count(), 2);
        assert_eq!((map.points, map.max_m, map.p95_m), (3, 0.2, 0.2));
    }
}
