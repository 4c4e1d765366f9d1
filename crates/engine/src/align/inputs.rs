//! What site alignment compares: the scan's loose points above its floor, the
//! last layout's model surfaces at their poses, and both as floor plans.

use super::{coarse, levels, AlignParams};
use crate::fit::bank::{Levels, ModelBank};
use crate::fit::prepared::{PrepareParams, PreparedCloud};
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::layout::{Layout, Status};

/// A plan at the coarse, middle and fine cells.
pub(super) struct Plans {
    pub coarse: coarse::Plan,
    pub middle: coarse::Plan,
    pub fine: coarse::Plan,
}

impl Plans {
    pub fn of(points: &[[f32; 3]], params: &AlignParams) -> Plans {
        let plan = |cell: f64| {
            coarse::Plan::of_points(points.iter().map(|p| [p[0] as f64, p[1] as f64]), cell)
        };
        Plans {
            coarse: plan(params.cell_m),
            middle: plan(params.cell_m / 2.0),
            fine: plan(params.cell_m / 5.0),
        }
    }
}

/// The scan's points in the band above its floor (cloud-local).
pub(super) struct ScanBand {
    pub floor_z: f64,
    pub points: Vec<[f32; 3]>,
}

impl ScanBand {
    /// The band points of `cloud`: only those off the structure (`loose`, to
    /// compare with facilities' surfaces), or all of them (to compare with a
    /// site map, walls included).
    pub fn of_cloud(cloud: &PointCloud, params: &AlignParams, loose: bool) -> Option<ScanBand> {
        let floor_z = levels::floor_height(&levels::sample_of(cloud))?;
        let points = if loose {
            coarse::loose_band(
                &cloud.points,
                floor_z,
                params.band_m,
                params.structure_m,
                params.cell_m,
            )
        } else {
            full_band(&cloud.points, floor_z, params.band_m)
        };
        (points.len() >= 100).then_some(ScanBand { floor_z, points })
    }
}

/// The facilities' model surfaces at their poses (local to `origin`).
pub(super) struct SiteSurface {
    pub origin: [f64; 3],
    pub floor_z: f64,
    pub coarse: coarse::Plan,
    pub middle: coarse::Bitmap,
    pub fine: coarse::Bitmap,
    pub surface: PreparedCloud,
}

impl SiteSurface {
    pub fn of_layout(site: &Layout, bank: &ModelBank, params: &AlignParams) -> Option<SiteSurface> {
        let entries = bank.entries();
        let mut placed = Vec::new();
        for p in &site.placements {
            if p.status == Status::Dummy {
                continue;
            }
            let Some(i) = entries.iter().position(|e| e.name == p.model) else {
                continue;
            };
            let Ok(model) = bank.prepared(i, Levels::for_size(entries[i].diagonal_m())) else {
                continue;
            };
            placed.push((p.pose(), entries[i].min[2], model));
        }
        if placed.is_empty() {
            return None;
        }
        let n = placed.len() as f64;
        let origin = placed.iter().fold([0.0; 3], |a, (pose, _, _)| {
            let t = pose.translation();
            [a[0] + t[0] / n, a[1] + t[1] / n, a[2] + t[2] / n]
        });
        let origin = origin.map(f64::round);
        let mut bases: Vec<f64> = placed
            .iter()
            .map(|(pose, min_z, _)| pose.apply([0.0, 0.0, *min_z])[2] - origin[2])
            .collect();
        bases.sort_by(f64::total_cmp);
        let floor_z = bases[bases.len() / 2];
        let mut points = Vec::new();
        for (pose, _, model) in &placed {
            let Some(level) = model.pyramid.levels.last() else {
                continue;
            };
            for s in &level.points {
                let w = pose.apply([s[0] as f64, s[1] as f64, s[2] as f64]);
                points.push([
                    (w[0] - origin[0]) as f32,
                    (w[1] - origin[1]) as f32,
                    (w[2] - origin[2]) as f32,
                ]);
            }
        }
        let band = coarse::loose_band(
            &points,
            floor_z,
            params.band_m,
            params.structure_m,
            params.cell_m,
        );
        SiteSurface::assemble(origin, floor_z, &points, &band, params)
    }

    /// A surface of `points` (local to `origin`, floor at `floor_z`) whose
    /// plans are those of `band`; `None` for an empty band.
    pub fn assemble(
        origin: [f64; 3],
        floor_z: f64,
        points: &[[f32; 3]],
        band: &[[f32; 3]],
        params: &AlignParams,
    ) -> Option<SiteSurface> {
        if band.is_empty() {
            return None;
        }
        let plans = Plans::of(band, params);
        let surface = PreparedCloud::new(
            points,
            None,
            &PrepareParams {
                voxel_m: params.target_voxel_m,
                ..Default::default()
            },
        );
        Some(SiteSurface {
            origin,
            floor_z,
            coarse: plans.coarse,
            middle: coarse::Bitmap::of_plan(&plans.middle),
            fine: coarse::Bitmap::of_plan(&plans.fine),
            surface,
        })
    }
}

/// The points of `points` within `band_m` above `floor_z`, walls included.
pub(super) fn full_band(points: &[[f32; 3]], floor_z: f64, band_m: [f64; 2]) -> Vec<[f32; 3]> {
    points
        .iter()
        .filter(|p| {
            let h = p[2] as f64 - floor_z;
            h >= band_m[0] && h <= band_m[1]
        })
        .copied()
        .collect()
}

/// `world` points local to their mean rounded to the metre (an origin that
/// keeps `f32` exact to well below a millimetre over a hall), and that origin.
pub(super) fn centred(world: &[[f64; 3]]) -> ([f64; 3], Vec<[f32; 3]>) {
    let n = world.len().max(1) as f64;
    let origin = world
        .iter()
        .fold([0.0; 3], |a, p| {
            [a[0] + p[0] / n, a[1] + p[1] / n, a[2] + p[2] / n]
        })
        .map(f64::round);
    let local = world
        .iter()
        .map(|p| {
            [
                (p[0] - origin[0]) as f32,
                (p[1] - origin[1]) as f32,
                (p[2] - origin[2]) as f32,
            ]
        })
        .collect();
    (origin, local)
}
