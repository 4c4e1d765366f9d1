//! Site alignment: an incoming scan taken into the site frame of the layout
//! before anything is tracked.
//!
//! An AGV's map, a new survey project or a scanner set up without control
//! points gives a scan in its own frame; tracking compares poses, so the scan
//! must first be put where the layout lives. What does not move anchors it: the
//! floor gives the height, and the facilities of the last layout — most of
//! which stayed — give yaw and shift. Scanners and AGV lidars are levelled, so
//! the motion sought is upright (x, y, z, yaw).
//!
//! 1. Floor heights: the scan's from the lowest level that covers the plan
//!    ([`levels`]), the site's from the facilities' bases (or the site map's floor).
//! 2. Coarse: the floor plans of both (cells with points in a band above the
//!    floor) are correlated over every yaw by FFT ([`correlate::search`]): the few
//!    best yaw/shift peaks, wherever the scan lies.
//!    Each peak, and the identity, is polished on finer plans (0.25 m, 0.1 m).
//! 3. Decision: the identity is kept ([`AlignStatus::Identity`]) when its plan
//!    overlap is about the best one's, or the best is the identity give or
//!    take a cell; a best hypothesis that a distinct one matches about as well
//!    is [`AlignStatus::Ambiguous`] — the scan is refused rather than given a
//!    wrong layout; otherwise the best is refined and [`AlignStatus::Aligned`].
//! 4. Fine: robust 4-DOF GICP of the scan's band points onto the facilities'
//!    model surfaces, the correspondence distance shrinking below a creeping
//!    machine's few centimetres, so moved machines, walls and clutter fall out.
//! 5. Before tracking, each station of a multi-station scan is settled on the
//!    site map alone ([`settle_stations`]): a drifting AGV map straightened.
//! 6. After tracking, an aligned scan is settled on the facilities that stayed
//!    ([`settle`]): their common pose change is the alignment's residual.
//! 7. Then each facility is corrected by its own neighbourhood
//!    ([`settle_locally`]): a bent map (an AGV's drifting SLAM) is off by a
//!    different amount in each part of the hall.
//!
//! When no facility of the last layout has a library model (a first scan of
//! dummies, an empty hall), steps 2–4 run on the layout's site map instead
//! ([`map`]): the building and everything in it as the last scan saw it, walls
//! and columns included on both sides.

mod coarse;
mod correlate;
mod fft;
mod fine;
mod hypotheses;
mod inputs;
mod levels;
mod local;
mod map;
mod params;
mod settle;
mod static_surface;
mod station_path;
mod stations;
mod upright;

use fine::{aligned, kept_identity};
use hypotheses::{decide, hypotheses, Frames};
use inputs::{Plans, ScanBand, SiteSurface};

pub use local::{settle_locally, LocalParams};
pub use map::{site_map_of, MapParams};
pub use params::AlignParams;
pub use settle::{settle, SettleParams, Settled};
pub use station_path::StationShift;
pub use stations::{settle_stations, StationParams};

use std::time::Instant;

use nalgebra::Vector3;

use crate::fit::bank::ModelBank;
use crate::fit::prepared::{PrepareParams, PreparedCloud};
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::layout::{AlignStatus, Alignment, Layout, Pose};

/// What alignment found for one scan.
#[derive(Debug, Clone, PartialEq)]
pub struct SiteAlignment {
    /// Takes scan coordinates (world, not cloud-local) into the site frame.
    pub site_from_scan: Pose,
    pub alignment: Alignment,
    /// Hypotheses compared (coarse peaks plus the identity).
    pub hypotheses: usize,
    /// For an aligned scan: the next best distinct hypotheses, refined, for
    /// the caller to try when tracking does not confirm this one.
    pub alternatives: Vec<SiteAlignment>,
    pub secs: f64,
}

impl SiteAlignment {
    /// The alignment of a scan that defines the site (a first scan).
    pub fn identity() -> Self {
        SiteAlignment {
            site_from_scan: Pose::identity(),
            alignment: Alignment {
                status: AlignStatus::Identity,
                rmse_m: 0.0,
                explained: 1.0,
            },
            hypotheses: 0,
            alternatives: Vec::new(),
            secs: 0.0,
        }
    }
}

/// Aligns `cloud` to the site frame of `site` (module doc). A layout without a
/// single facility the bank knows and without a site map cannot anchor
/// anything: the identity. A scan whose floor is tilted against the site's is
/// levelled first, and the levelling is part of the pose found.
pub fn align_to_site(
    cloud: &PointCloud,
    site: &Layout,
    bank: &ModelBank,
    params: &AlignParams,
) -> SiteAlignment {
    let started = Instant::now();
    let span = tracing::info_span!("align", facilities = site.placements.len());
    let _enter = span.enter();
    let (target, loose) = match SiteSurface::of_layout(site, bank, params) {
        Some(target) => (target, true),
        None => match site
            .site_map
            .as_ref()
            .and_then(|m| SiteSurface::of_map(m, params))
        {
            Some(target) => {
                tracing::info!("no facility of the last layout has a library model: aligning on its site map (walls, columns, dummies)");
                (target, false)
            }
            None => {
                tracing::warn!("no facility of the last layout has a library model and it has no site map: the scan is taken as in the site frame");
                return SiteAlignment::identity();
            }
        },
    };
    // Levelled on both sides: the scan's floor turned up (L2), and a site
    // map made of a tilted site holds it levelled (L1); the pose is L1⁻¹·A·L2.
    // Facilities' surfaces stand in the site frame as it is, so a site with a
    // tilted floor and library facilities is aligned as before.
    let site_level = if loose {
        None
    } else {
        site.site_map.as_ref().and_then(map::site_levelling)
    };
    let tilted_site = site
        .site_map
        .as_ref()
        .is_some_and(|m| m.floor_normal.is_some());
    let scan_level = if loose && tilted_site {
        None
    } else {
        levels::scan_levelling(cloud, [0.0, 0.0, 1.0], params.map.level_min_deg)
    };
    if site_level.is_none() && scan_level.is_none() {
        let out = align_upright(cloud, &target, loose, params, started);
        log(&out);
        return out;
    }
    let l2 = scan_level.unwrap_or_else(Pose::identity);
    let l1_inv = site_level.map_or_else(Pose::identity, |l| l.inverse());
    let mut levelled = cloud.clone();
    into_site(&mut levelled, &l2);
    let mut out = align_upright(&levelled, &target, loose, params, started);
    let unlevel = |a: &mut SiteAlignment| {
        a.site_from_scan = l1_inv.compose(&a.site_from_scan).compose(&l2);
    };
    unlevel(&mut out);
    out.alternatives.iter_mut().for_each(unlevel);
    if out.alignment.status != AlignStatus::Ambiguous {
        out.alignment.status = if is_small(&out.site_from_scan, params) {
            out.site_from_scan = Pose::identity();
            AlignStatus::Identity
        } else {
            AlignStatus::Aligned
        };
    }
    log(&out);
    out
}

/// Steps 2–4 of the module doc on a levelled scan, against `target`'s
/// surface: facilities' (`loose` band points) or a site map's (all of them).
fn align_upright(
    cloud: &PointCloud,
    target: &SiteSurface,
    loose: bool,
    params: &AlignParams,
    started: Instant,
) -> SiteAlignment {
    let Some(source) = ScanBand::of_cloud(cloud, params, loose) else {
        tracing::warn!(
            "the scan shows no floor with loose points above it: taken as in the site frame"
        );
        return SiteAlignment::identity();
    };
    // Local frames: scan points relative to the cloud origin, site points
    // relative to `target.origin`; a hypothesis maps the first onto the second.
    let frames = Frames {
        o_s: Vector3::from(cloud.origin),
        o_t: Vector3::from(target.origin),
        dz_m: target.floor_z - source.floor_z,
        free_tilt: !loose,
    };
    let plans = Plans::of(&source.points, params);
    let (identity_score, polished) = hypotheses(&plans, target, &frames, params);
    tracing::debug!(secs = started.elapsed().as_secs_f64(), identity_score, candidates = ?polished, "coarse search done");
    let decision = decide(&polished, identity_score, &plans.fine, params);
    let prepared = PreparedCloud::new(
        &source.points,
        None,
        &PrepareParams {
            voxel_m: params.source_voxel_m,
            ..Default::default()
        },
    )
    .strided_source(params.max_source_points);
    let (pose, status, fit, alternatives) = if decision.keep_identity {
        let (pose, status, fit) = kept_identity(&prepared, &target.surface, &frames, params);
        (pose, status, fit, Vec::new())
    } else {
        aligned(
            &prepared,
            &target.surface,
            &polished,
            &decision,
            &plans.fine,
            &frames,
            params,
        )
    };
    SiteAlignment {
        site_from_scan: pose,
        alignment: Alignment {
            status,
            rmse_m: fit.rmse_m,
            explained: fit.explained,
        },
        hypotheses: polished.len(),
        alternatives,
        secs: started.elapsed().as_secs_f64(),
    }
}

/// A transform within the identity tolerances (too small to tell from noise).
pub fn is_small(pose: &Pose, params: &AlignParams) -> bool {
    pose.translation_to(&Pose::identity()) < params.identity_m
        && pose.rotation_to_deg(&Pose::identity()) < params.identity_deg
}

fn log(out: &SiteAlignment) {
    let t = out.site_from_scan.translation();
    tracing::info!(
        status = ?out.alignment.status,
        explained = out.alignment.explained,
        rmse_m = out.alignment.rmse_m,
        shift_m = ?t,
        yaw_deg = out.site_from_scan.yaw_deg(),
        hypotheses = out.hypotheses,
        secs = out.secs,
        "scan aligned to the site"
    );
}

/// Moves `cloud` into the site frame: its origin through `site_from_scan`, its
/// points, normals and stations turned with it.
pub fn into_site(cloud: &mut PointCloud, site_from_scan: &Pose) {
    if *site_from_scan == Pose::identity() {
        return;
    }
    let rot = site_from_scan.0.rotation.to_rotation_matrix().into_inner();
    let turn = |v: &mut [f32; 3]| {
        let q = rot * Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64);
        *v = [q.x as f32, q.y as f32, q.z as f32];
    };
    cloud.origin = site_from_scan.apply(cloud.origin);
    cloud.points.iter_mut().for_each(turn);
    if let Some(normals) = &mut cloud.normals {
        normals.iter_mut().for_each(turn);
    }
    for s in &mut cloud.sensor_origins {
        s.position = site_from_scan.apply(s.position);
        if let Some(rows) = &s.world_from_sensor {
            s.world_from_sensor = Some(site_from_scan.compose(&Pose::from_rows(rows)).to_rows());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn into_site_moves_points_and_stations_rigidly() {
        let mut cloud = PointCloud::from_points([100.0, 50.0, 0.0], vec![[1.0, 0.0, 0.5]]);
        cloud
            .sensor_origins
            .push(scan2twin_geom::cloud::SensorOrigin {
                position: [100.0, 50.0, 1.5],
                world_from_sensor: None,
                points: 0..1,
            });
        let pose = Pose::from_xyz_yaw([2.0, -1.0, 0.3], 90.0);
        let want = pose.apply([101.0, 50.0, 0.5]);
        into_site(&mut cloud, &pose);
        let got = cloud.world(0);
        assert!(
            (0..3).all(|k| (got[k] - want[k]).abs() < 1e-5),
            "{got:?} vs {want:?}"
        );
        let s = pose.apply([100.0, 50.0, 1.5]);
        assert!((0..3).all(|k| (cloud.sensor_origins[0].position[k] - s[k]).abs() < 1e-9));
    }
}
