//! The layout KPIs the paper names: floor utilisation, per-layer areas and the
//! minimum clearance between neighbouring facilities (the aisle width check).
//!
//! - **Floor utilisation** = Σ footprint areas / usable floor area. A footprint is
//!   the model's upright minimum-area rectangle (see [`super::plan`]); overlapping
//!   footprints are counted twice, as a planner adding up blocks would. The usable
//!   floor area is defined in [`super::floor`]: the scanned hall outline when the
//!   scan is readable, else the layout's extent grown by `min_clearance_m`.
//! - **Clearance** of two facilities = the shortest distance between their
//!   footprint rectangles (0 when they touch or overlap). Every pair closer than
//!   `min_clearance_m` is flagged; each facility also gets its nearest neighbour.
//!
//! [`Kpis`] is what `GET /api/v1/layout/kpis` returns and `export` prints.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::floor::{Floor, FloorSource};
use super::plan::Facility;

/// Footprint area of one layer.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LayerArea {
    pub layer: String,
    pub facilities: usize,
    pub area_m2: f64,
}

/// The clearance between two facilities (`a` < `b` by id).
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Clearance {
    pub a: String,
    pub b: String,
    pub clearance_m: f64,
}

/// A facility's nearest neighbour.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Nearest {
    pub facility: String,
    pub neighbour: String,
    pub clearance_m: f64,
}

/// Every KPI of one layout.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Kpis {
    pub facilities: usize,
    /// Σ footprint areas, m².
    pub occupied_area_m2: f64,
    /// Usable floor area, m² (see `floor_source`).
    pub floor_area_m2: f64,
    pub floor_source: FloorSource,
    /// `occupied_area_m2 / floor_area_m2`; `null` without a floor area.
    pub floor_utilisation: Option<f64>,
    /// Sorted by layer name.
    pub layers: Vec<LayerArea>,
    /// The aisle width the check holds pairs to.
    pub min_clearance_setting_m: f64,
    /// The tightest pair; `null` with fewer than two facilities.
    pub min_clearance: Option<Clearance>,
    /// Pairs closer than `min_clearance_setting_m`, tightest first.
    pub below_min_clearance: Vec<Clearance>,
    /// Per facility, in layout order.
    pub nearest: Vec<Nearest>,
}

/// The KPIs of resolved facilities on a floor.
pub fn compute(facilities: &[Facility], floor: &Floor, min_clearance_m: f64) -> Kpis {
    let occupied_area_m2: f64 = facilities.iter().map(|f| f.footprint.area_m2()).sum();
    let mut layers: BTreeMap<&str, (usize, f64)> = BTreeMap::new();
    for f in facilities {
        let e = layers.entry(f.layer.as_str()).or_default();
        e.0 += 1;
        e.1 += f.footprint.area_m2();
    }
    let pairs = clearances(facilities);
    let mut nearest: Vec<Option<Nearest>> = vec![None; facilities.len()];
    for &(i, j, d) in &pairs {
        for (me, other) in [(i, j), (j, i)] {
            let closer = nearest[me].as_ref().is_none_or(|n| d < n.clearance_m);
            if closer {
                nearest[me] = Some(Nearest {
                    facility: facilities[me].placement.facility.clone(),
                    neighbour: facilities[other].placement.facility.clone(),
                    clearance_m: d,
                });
            }
        }
    }
    let mut sorted: Vec<Clearance> = pairs
        .iter()
        .map(|&(i, j, d)| {
            let (a, b) = (
                &facilities[i].placement.facility,
                &facilities[j].placement.facility,
            );
            let (a, b) = if a <= b { (a, b) } else { (b, a) };
            Clearance {
                a: a.clone(),
                b: b.clone(),
                clearance_m: d,
            }
        })
        .collect();
    sorted.sort_by(|x, y| {
        x.clearance_m
            .total_cmp(&y.clearance_m)
            .then_with(|| x.a.cmp(&y.a))
            .then_with(|| x.b.cmp(&y.b))
    });
    Kpis {
        facilities: facilities.len(),
        occupied_area_m2,
        floor_area_m2: floor.area_m2,
        floor_source: floor.source.clone(),
        floor_utilisation: (floor.area_m2 > 0.0).then(|| occupied_area_m2 / floor.area_m2),
        layers: layers
            .into_iter()
            .map(|(layer, (n, area_m2))| LayerArea {
                layer: layer.to_string(),
                facilities: n,
                area_m2,
            })
            .collect(),
        min_clearance_setting_m: min_clearance_m,
        min_clearance: sorted.first().cloned(),
        below_min_clearance: sorted
            .iter()
            .take_while(|c| c.clearance_m < min_clearance_m)
            .cloned()
            .collect(),
        nearest: nearest.into_iter().flatten().collect(),
    }
}

/// Clearance of every pair `(i, j, metres)`, `i < j`.
fn clearances(facilities: &[Facility]) -> Vec<(usize, usize, f64)> {
    let mut out = Vec::new();
    for (i, a) in facilities.iter().enumerate() {
        for (j, b) in facilities.iter().enumerate().skip(i + 1) {
            out.push((i, j, a.footprint.distance_to(&b.footprint)));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::resolve;
    use crate::ExportSettings;
    use scan2twin_geom::layout::{Layout, Placement, Pose, Status};

    fn dummy(id: &str, x: f64, y: f64, yaw_deg: f64, extent_m: [f64; 3]) -> Placement {
        Placement::new(
            id.into(),
            "dummy".into(),
            Status::Dummy,
            &Pose::from_xyz_yaw([x, y, 0.0], yaw_deg),
            extent_m,
        )
    }

    fn kpis_of(placements: Vec<Placement>, floor: &Floor) -> Kpis {
        let layout = Layout {
            placements,
            ..Default::default()
        };
        let settings = ExportSettings::default();
        let resolved = resolve(&layout, None, &settings).unwrap();
        compute(&resolved.facilities, floor, settings.min_clearance_m)
    }

    #[test]
    fn two_facilities_half_a_metre_apart_are_flagged() {
        // 2 × 1 m boxes with centres 2.5 m apart along x: 0.5 m of aisle.
        let k = kpis_of(
            vec![
                dummy("F-0001", 3.0, 3.0, 0.0, [2.0, 1.0, 1.0]),
                dummy("F-0002", 5.5, 3.0, 180.0, [2.0, 1.0, 1.0]),
                dummy("F-0003", 3.0, 8.0, 90.0, [2.0, 1.0, 1.0]),
            ],
            &Floor::from_extent(&[], 0.0),
        );
        let min = k.min_clearance.unwrap();
        assert_eq!((min.a.as_str(), min.b.as_str()), ("F-0001", "F-0002"));
        assert!((min.clearance_m - 0.5).abs() < 1e-9, "{min:?}");
        assert_eq!(k.below_min_clearance.len(), 1);
        assert_eq!(k.nearest[2].neighbour, "F-0001");
        // F-0003 is turned: its footprint ends 1 m below its centre at y = 7; F-0001's top is 3.5.
        assert!(
            (k.nearest[2].clearance_m - 3.5).abs() < 1e-9,
            "{:?}",
            k.nearest[2]
        );
    }

    #[test]
    fn utilisation_of_a_known_layout() {
        let placements = vec![
            dummy("F-0001", 2.0, 2.0, 30.0, [4.0, 2.0, 1.0]),
            dummy("F-0002", 7.0, 7.0, 0.0, [2.0, 1.0, 3.0]),
        ];
        let floor_rect = crate::geometry::Rect::new([5.0, 5.0], 0.0, 10.0, 10.0);
        let floor = Floor::from_extent(&[floor_rect], 0.0);
        let k = kpis_of(placements.clone(), &floor);
        assert!((k.occupied_area_m2 - 10.0).abs() < 1e-9);
        assert!((k.floor_utilisation.unwrap() - 0.1).abs() < 1e-12);
        assert_eq!(k.layers.len(), 1);
        assert!((k.layers[0].area_m2 - 10.0).abs() < 1e-9);
        // No scan: the layout's own extent, grown by the aisle width.
        let k = kpis_of(placements, &Floor::from_extent(&[], 0.8));
        assert!(k.floor_utilisation.is_none());
    }
}
