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
//! 1. Floor heights: the scan's from its points, the site's from the
//!    facilities' bases ([`coarse::floor_height`]).
//! 2. Coarse: the floor plans of both (cells with points in a band above the
//!    floor) are correlated over every yaw by FFT ([`coarse::search`]): the few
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
//! 5. After tracking, an aligned scan is settled on the facilities that stayed
//!    ([`settle`]): their common pose change is the alignment's residual.

mod coarse;
mod fft;
mod inputs;
mod settle;

use inputs::{Plans, ScanBand, SiteSurface};

pub use settle::{settle, SettleParams, Settled};

use std::time::Instant;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::cloud::PointCloud;
use crate::layout::{AlignStatus, Alignment, Layout, Pose};
use crate::register::bank::ModelBank;
use crate::register::icp::{self, Dof, IcpParams, Kernel, Method};
use crate::register::prepared::{PrepareParams, PreparedCloud};

/// Settings of site alignment, with defaults for factory halls.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AlignParams {
    /// Floor-plan cell of the coarse search (m). Default 0.5.
    pub cell_m: f64,
    /// Yaw ladder of the coarse search (degrees). Default 3.
    pub yaw_step_deg: f64,
    /// Height band above the floor that the plans and the fine step use (m). Default [0.3, 2.5].
    pub band_m: [f64; 2],
    /// A plan cell with points in this band too is structure (walls, columns,
    /// tall racks run through both) and left out on both sides (m). Default [2.5, 4.0].
    pub structure_m: [f64; 2],
    /// Coarse peaks polished on the finer plans. Default 12.
    pub peaks: usize,
    /// Voxel of the scan's band points for the fine step (m). Default 0.05.
    pub source_voxel_m: f32,
    /// At most this many of them. Default 30 000.
    pub max_source_points: usize,
    /// Voxel of the facilities' surfaces (m). Default 0.03.
    pub target_voxel_m: f32,
    /// Correspondence distances of the fine step, coarse to fine (m); the last
    /// ones are below a creeping machine's few centimetres, so only what stayed
    /// holds the scan. Default [0.4, 0.15, 0.06, 0.03].
    pub distances_m: [f64; 4],
    /// A scan point within this of a facility's surface is explained by it (m). Default 0.05.
    pub explained_m: f64,
    /// The identity is kept when its fine plan overlap is at least this share of
    /// the best hypothesis' … Default 0.95.
    pub identity_share: f64,
    /// … and the best refinement of it moves the scan by less than this (m) … Default 0.02.
    pub identity_m: f64,
    /// … and turns it by less than this (degrees). Default 0.1.
    pub identity_deg: f64,
    /// A distinct hypothesis with at least this share of the best one's overlap
    /// makes the alignment ambiguous. Default 0.9.
    pub ambiguity_share: f64,
    /// Hypotheses this far apart in yaw (degrees) or shift (m) are distinct. Default 5, 1.
    pub distinct_deg: f64,
    pub distinct_m: f64,
    /// Settling on the facilities that stayed, after tracking.
    pub settle: SettleParams,
    /// Distinct hypotheses kept beside an aligned scan's best, at most … Default 6.
    pub alternatives: usize,
    /// … with at least this share of its plan overlap. Default 0.3.
    pub alternative_share: f64,
    /// Tracking confirms an alignment when step 1 re-registers at least this
    /// share of the last layout's facilities (and at least two). Default 0.25.
    pub confirm_share: f64,
}

impl Default for AlignParams {
    fn default() -> Self {
        AlignParams {
            cell_m: 0.5,
            yaw_step_deg: 3.0,
            band_m: [0.3, 2.5],
            structure_m: [2.5, 4.0],
            peaks: 12,
            source_voxel_m: 0.05,
            max_source_points: 30_000,
            target_voxel_m: 0.03,
            distances_m: [0.4, 0.15, 0.06, 0.03],
            explained_m: 0.05,
            identity_share: 0.95,
            identity_m: 0.02,
            identity_deg: 0.1,
            ambiguity_share: 0.9,
            distinct_deg: 5.0,
            distinct_m: 1.0,
            settle: SettleParams::default(),
            alternatives: 6,
            alternative_share: 0.3,
            confirm_share: 0.25,
        }
    }
}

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
/// single facility the bank knows cannot anchor anything: the identity.
pub fn align_to_site(
    cloud: &PointCloud,
    site: &Layout,
    bank: &ModelBank,
    params: &AlignParams,
) -> SiteAlignment {
    let started = Instant::now();
    let span = tracing::info_span!("align", facilities = site.placements.len());
    let _enter = span.enter();
    let Some(target) = SiteSurface::of_layout(site, bank, params) else {
        tracing::warn!("no facility of the last layout has a library model: the scan is taken as in the site frame");
        return SiteAlignment::identity();
    };
    let Some(source) = ScanBand::of_cloud(cloud, params) else {
        tracing::warn!(
            "the scan shows no floor with loose points above it: taken as in the site frame"
        );
        return SiteAlignment::identity();
    };
    // Local frames: scan points relative to the cloud origin, site points
    // relative to `target.origin`; a hypothesis maps the first onto the second.
    let o_s = Vector3::from(cloud.origin);
    let o_t = Vector3::from(target.origin);
    let plans = Plans::of(&source.points, params);
    let identity = coarse::Peak {
        yaw_deg: 0.0,
        shift_m: [o_s.x - o_t.x, o_s.y - o_t.y],
        overlap: 0.0,
    };
    let identity_score = target.fine.score(&plans.fine, 0.0, identity.shift_m);
    let mut peaks = coarse::search(
        &plans.coarse,
        &target.coarse,
        params.yaw_step_deg,
        params.peaks,
        params.distinct_deg,
        params.distinct_m,
    );
    peaks.insert(0, identity);
    let half_step = params.yaw_step_deg;
    let polished: Vec<coarse::Peak> = peaks
        .iter()
        .map(|p| {
            let mid = coarse::polish(
                p,
                &plans.middle,
                &target.middle,
                half_step,
                1.0,
                2.0 * params.cell_m,
            );
            coarse::polish(&mid, &plans.fine, &target.fine, 1.0, 0.25, 0.3)
        })
        .collect();
    tracing::debug!(secs = started.elapsed().as_secs_f64(), identity_score, candidates = ?polished, "coarse search done");
    let best_index = (0..polished.len())
        .max_by(|&a, &b| polished[a].overlap.total_cmp(&polished[b].overlap))
        .unwrap_or(0);
    let best = polished[best_index];
    // The identity stands when it explains about as much as the best, or the
    // best is the identity give or take a cell (the plans cannot tell apart).
    let keep_identity = identity_score >= params.identity_share * best.overlap
        || !distinct_peaks(&polished[0], &best, &plans.fine, params)
            && polished[0].overlap >= params.identity_share * best.overlap;
    let rival = polished.iter().enumerate().find(|(i, p)| {
        *i != best_index
            && p.overlap >= params.ambiguity_share * best.overlap
            && distinct_peaks(p, &best, &plans.fine, params)
    });
    tracing::debug!(?best, ?rival, keep_identity, "decision");
    let rival = rival.is_some();
    let prepared = PreparedCloud::new(
        &source.points,
        None,
        &PrepareParams {
            voxel_m: params.source_voxel_m,
            ..Default::default()
        },
    )
    .strided_source(params.max_source_points);
    let to_world =
        |local: &Isometry3<f64>| Pose(Translation3::from(o_t) * local * Translation3::from(-o_s));
    let start_of = |p: &coarse::Peak| {
        Isometry3::from_parts(
            Translation3::new(p.shift_m[0], p.shift_m[1], target.floor_z - source.floor_z),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), p.yaw_deg.to_radians()),
        )
    };
    let mut alternatives = Vec::new();
    let (pose, status, fit) = if keep_identity {
        // Trusted as it is: tracking re-registers every facility anyway, and
        // settling corrects a frame that is off by more than the tolerances.
        let local =
            Isometry3::from_parts(Translation3::from(o_s - o_t), UnitQuaternion::identity());
        let (explained, rmse_m) = icp::evaluate(
            &prepared.points,
            &target.surface,
            &local,
            params.explained_m,
        );
        let fit = Hypothesis {
            local,
            explained,
            rmse_m,
        };
        (Pose::identity(), AlignStatus::Identity, fit)
    } else {
        let fit = refine(&prepared, &target.surface, &start_of(&best), params);
        let pose = to_world(&fit.local);
        // The next best distinct hypotheses, for tracking to confirm instead.
        let mut others: Vec<&coarse::Peak> = Vec::new();
        let mut order: Vec<&coarse::Peak> = polished.iter().collect();
        order.sort_by(|a, b| b.overlap.total_cmp(&a.overlap));
        for p in order {
            if others.len() >= params.alternatives {
                break;
            }
            if p.overlap >= params.alternative_share * best.overlap
                && distinct_peaks(p, &best, &plans.fine, params)
                && others
                    .iter()
                    .all(|q| distinct_peaks(p, q, &plans.fine, params))
            {
                others.push(p);
            }
        }
        for p in others {
            let f = refine(&prepared, &target.surface, &start_of(p), params);
            alternatives.push(SiteAlignment {
                site_from_scan: to_world(&f.local),
                alignment: Alignment {
                    status: AlignStatus::Aligned,
                    rmse_m: f.rmse_m,
                    explained: f.explained,
                },
                hypotheses: 0,
                alternatives: Vec::new(),
                secs: 0.0,
            });
        }
        let status = if rival {
            AlignStatus::Ambiguous
        } else if is_small(&pose, params) {
            AlignStatus::Identity
        } else {
            AlignStatus::Aligned
        };
        let pose = if status == AlignStatus::Identity {
            Pose::identity()
        } else {
            pose
        };
        (pose, status, fit)
    };
    let out = SiteAlignment {
        site_from_scan: pose,
        alignment: Alignment {
            status,
            rmse_m: fit.rmse_m,
            explained: fit.explained,
        },
        hypotheses: polished.len(),
        alternatives,
        secs: started.elapsed().as_secs_f64(),
    };
    log(&out);
    out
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

/// Two hypotheses are distinct when they put the scan's plan more than
/// `distinct_m` apart (at its centroid) or turn it by more than `distinct_deg`.
fn distinct_peaks(
    a: &coarse::Peak,
    b: &coarse::Peak,
    plan: &coarse::Plan,
    params: &AlignParams,
) -> bool {
    let dyaw = ((a.yaw_deg - b.yaw_deg + 540.0).rem_euclid(360.0) - 180.0).abs();
    let c = plan.centroid();
    let at = |p: &coarse::Peak| {
        let (s, co) = p.yaw_deg.to_radians().sin_cos();
        [
            co * c[0] - s * c[1] + p.shift_m[0],
            s * c[0] + co * c[1] + p.shift_m[1],
        ]
    };
    let (pa, pb) = (at(a), at(b));
    dyaw > params.distinct_deg || (pa[0] - pb[0]).hypot(pa[1] - pb[1]) > params.distinct_m
}

/// A refined hypothesis (cloud-local frames).
#[derive(Debug, Clone, Copy)]
struct Hypothesis {
    local: Isometry3<f64>,
    /// Share of the scan's band points within `explained_m` of a facility surface.
    explained: f64,
    rmse_m: f64,
}

fn refine(
    source: &PreparedCloud,
    target: &PreparedCloud,
    start: &Isometry3<f64>,
    params: &AlignParams,
) -> Hypothesis {
    let icp = IcpParams {
        method: Method::Gicp,
        dof: Dof::Four,
        kernel: Kernel::GemanMcClure {
            scale_share: 1.0 / 3.0,
        },
        max_iterations: 15,
        ..Default::default()
    };
    let mut pose = *start;
    for d in params.distances_m {
        let r = icp::align(
            source,
            target,
            &pose,
            &IcpParams {
                max_distance_m: d,
                ..icp
            },
        );
        if !r.degenerate || r.iterations > 0 {
            pose = r.target_from_source;
        }
    }
    let (explained, rmse_m) = icp::evaluate(&source.points, target, &pose, params.explained_m);
    Hypothesis {
        local: pose,
        explained,
        rmse_m,
    }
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
        cloud.sensor_origins.push(crate::cloud::SensorOrigin {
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
