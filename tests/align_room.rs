//! A site with nothing of the library in it: PCL's two 360° laser scans of one
//! room (`room_scan1.pcd`, `room_scan2.pcd`, about 41° and 2 m apart, each in
//! its own frame). The first scan places only dummies; the second, processed
//! with the first's layout, must still come out aligned — on the first
//! layout's site map (walls, furniture, dummies) — within 5 cm in plan and
//! 0.5° in yaw of a 6-DOF ICP from the NDT tutorial's initial guess, its
//! floor level with the first scan's (the test's last comment says why the
//! tilt is held to the floors, not to the ICP).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use scan2twin::layout::{AlignStatus, Pose};
use scan2twin::register::icp::{self, Dof, IcpParams, Kernel, Method};
use scan2twin::register::prepared::{PrepareParams, PreparedCloud};
use scan2twin::segment::planes::{best_plane, Orientation};
use scan2twin::twin::{ScanInput, Twin, TwinParams};

/// The NDT tutorial's initial guess for room_scan2 → room_scan1: 0.6931 rad
/// about z, (1.79387, 0.720047, 0). (0.6931 is the tutorial's angle, not ln 2.)
#[allow(clippy::approx_constant)]
fn tutorial_guess() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(1.79387, 0.720047, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.6931),
    )
}

/// room_scan2 onto room_scan1 by 6-DOF point-to-plane ICP from the guess,
/// the correspondence distance shrinking (the reference the twin is held to).
fn reference_icp() -> Pose {
    let load = |name: &str| {
        let cloud = common::clouds::load(&format!("scans/pcl/{name}.pcd"));
        assert_eq!(
            cloud.origin, [0.0; 3],
            "{name}: the reference assumes a zero origin"
        );
        PreparedCloud::new(
            &cloud.points,
            None,
            &PrepareParams {
                voxel_m: 0.05,
                ..Default::default()
            },
        )
    };
    let (target, source) = (load("room_scan1"), load("room_scan2"));
    let mut pose = tutorial_guess();
    for d in [1.0, 0.5, 0.25, 0.1, 0.05] {
        let params = IcpParams {
            method: Method::Gicp,
            dof: Dof::Six,
            kernel: Kernel::GemanMcClure {
                scale_share: 1.0 / 3.0,
            },
            max_distance_m: d,
            max_iterations: 60,
            ..Default::default()
        };
        pose = icp::align(&source, &target, &pose, &params).target_from_source;
    }
    Pose(pose)
}

#[test]
fn a_rescan_of_a_room_of_dummies_aligns_on_the_first_scans_site_map() {
    let dir = common::cli::scratch("align-room");
    let lib = dir.join("lib.sqlite");
    common::models::library_of(&lib, &["ariac/parts_bin.stl"]);
    let twin = Twin::open(&lib, TwinParams::default()).expect("twin");
    let scan = |name: &str| ScanInput {
        path: common::data(&format!("scans/pcl/{name}.pcd")),
        ..Default::default()
    };
    let first = twin.process(&scan("room_scan1"), None).expect("first scan");
    let map = first
        .layout
        .site_map
        .as_ref()
        .expect("the first layout keeps a site map");
    eprintln!(
        "site map: {} cells, floor normal {:?}",
        map.count, map.floor_normal
    );
    let second = twin
        .process(&scan("room_scan2"), Some(&first.layout))
        .expect("rescan");
    let alignment = second.layout.alignment.expect("alignment");
    assert_eq!(alignment.status, AlignStatus::Aligned, "{alignment:?}");
    let got = Pose::from_rows(&second.layout.site_from_scan.expect("site_from_scan"));
    let want = reference_icp();
    // In plan: where the two poses put the room's floor corners (scan 2's bounds).
    let plan_m = [[-10.0, -10.0], [10.0, -10.0], [-10.0, 10.0], [10.0, 10.0]]
        .iter()
        .map(|c| {
            let (a, b) = (
                got.apply([c[0], c[1], -1.3]),
                want.apply([c[0], c[1], -1.3]),
            );
            (a[0] - b[0]).hypot(a[1] - b[1])
        })
        .fold(0.0, f64::max);
    let yaw_deg = (got.yaw_deg() - want.yaw_deg()).abs();
    // Tilt: the rooms' floors. The scans are not rigid copies of one room —
    // in each, floor and ceiling are 0.5–0.7° apart — and ICP, pulled by the
    // walls and the ceiling, leaves the two floors 0.8° apart; the twin levels
    // the rescan on the floor, so its floors must agree.
    let floor_apart_deg = floor_normal("room_scan1")
        .angle(&(got.0.rotation * floor_normal("room_scan2")))
        .to_degrees();
    let ref_floor_apart_deg = floor_normal("room_scan1")
        .angle(&(want.0.rotation * floor_normal("room_scan2")))
        .to_degrees();
    eprintln!(
        "twin: yaw {:.2}°, shift {:?}; reference ICP: yaw {:.2}°, shift {:?}; in plan {:.1} mm apart at the worst corner, yaw {:.3}° apart; \
         floors apart: twin {floor_apart_deg:.2}°, reference {ref_floor_apart_deg:.2}°; whole rotation apart {:.2}°",
        got.yaw_deg(),
        got.translation(),
        want.yaw_deg(),
        want.translation(),
        plan_m * 1000.0,
        yaw_deg,
        got.rotation_to_deg(&want),
    );
    assert!(
        plan_m <= 0.05 && yaw_deg <= 0.5,
        "{plan_m} m in plan, {yaw_deg}° in yaw from the reference"
    );
    assert!(
        floor_apart_deg <= 0.5 && floor_apart_deg < ref_floor_apart_deg,
        "the floors are {floor_apart_deg}° apart (the reference's {ref_floor_apart_deg}°)"
    );
}

/// The unit normal of a scan's floor (RANSAC on its lowest half metre).
fn floor_normal(name: &str) -> Vector3<f64> {
    let cloud = common::clouds::load(&format!("scans/pcl/{name}.pcd"));
    let low = cloud
        .points
        .iter()
        .map(|p| p[2])
        .fold(f32::INFINITY, f32::min);
    let near: Vec<usize> = (0..cloud.len())
        .filter(|&i| cloud.points[i][2] < low + 0.5)
        .collect();
    let tilt = Orientation::Horizontal { max_tilt_deg: 5.0 };
    let plane = best_plane(&cloud.points, &near, tilt, 0.03, 500, 1000, 1).expect("a floor");
    Vector3::from(plane.normal)
}
