//! Rescans as a service receives them, through the twin's one scan core
//! (`Twin::process_cloud`): a rescan in its own frame comes out in the site
//! frame with the same layout; one already in the site frame keeps the identity;
//! a merged rescan without station origins still reports a removal.
//! Real machine models from tests/data/models in a simulated hall.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::models::Catalogue;

use std::path::PathBuf;
use std::sync::OnceLock;

use scan2twin::align::into_site;
use scan2twin::cloud::PointCloud;
use scan2twin::layout::{AlignStatus, ChangeKind, Layout, Pose, ScanRef};
use scan2twin::rng::Rng;
use scan2twin::sim::layout::{pick_stations, FloorPlan, LayoutParams};
use scan2twin::sim::scene::Scene;
use scan2twin::sim::{self, GroundTruth};
use scan2twin::twin::{ScanInput, ScanReport, Twin, TwinParams};

const MODELS: [&str; 6] = [
    "ariac/assembly_table.stl",
    "ariac/kit_tray_table.stl",
    "aws_warehouse/ShelfD_01.stl",
    "gazebo/dumpster.stl",
    "gazebo/control_console.stl",
    "gazebo/jersey_barrier.stl",
];

fn fixture() -> &'static Catalogue {
    static F: OnceLock<Catalogue> = OnceLock::new();
    // One fixed folder under cargo's target tmp, remade on every run: a
    // static is never dropped, so a per-process temp folder would stay behind.
    F.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("align-fixture");
        Catalogue::make(&dir, &MODELS)
    })
}

const HALL_M: [f64; 3] = common::scenes::SIX_MACHINE_HALL_M;

fn scene(seed: u64) -> Scene {
    let params = common::scenes::six_machine_hall();
    sim::random_scene(&fixture().candidates, &params, seed).expect("scene")
}

/// The scene's ground truth as the last layout.
fn layout_of(scene: &Scene) -> Layout {
    GroundTruth::of_scene(scene, None).layout()
}

/// The scene rescanned from other stations.
fn rescanned(scene: &Scene, seed: u64) -> PointCloud {
    let mut again = scene.clone();
    let plan = FloorPlan::of_scene(scene, LayoutParams::default());
    again.stations = pick_stations(&plan, 4, &mut Rng::new(seed)).expect("stations");
    again.seed = seed;
    sim::simulate(&again).expect("simulate").cloud
}

fn process(cloud: PointCloud, previous: &Layout) -> ScanReport {
    let twin = Twin::open(&fixture().db, TwinParams::default()).expect("twin");
    twin.process_cloud(
        cloud,
        ScanRef::default(),
        &ScanInput::default(),
        Some(previous),
    )
    .expect("process")
}

#[test]
fn a_rescan_in_its_own_frame_comes_out_in_the_site_frame() {
    let scene = scene(31);
    let previous = layout_of(&scene);
    let mut cloud = rescanned(&scene, 32);
    let scan_from_site = Pose::from_xyz_yaw([2.5, -1.5, 0.3], 27.0);
    into_site(&mut cloud, &scan_from_site);
    let report = process(cloud, &previous);
    let alignment = report.layout.alignment.expect("alignment recorded");
    assert_eq!(alignment.status, AlignStatus::Aligned, "{alignment:?}");
    let site = Pose::from_rows(&report.layout.site_from_scan.expect("site_from_scan"));
    let want = scan_from_site.inverse();
    for corner in [[0.0, 0.0, 0.0], [HALL_M[0], HALL_M[1], 0.0]] {
        let p = scan_from_site.apply(corner);
        let (got, truth) = (site.apply(p), want.apply(p));
        let err = (0..3)
            .map(|k| (got[k] - truth[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            err < 0.01,
            "alignment {err} m off at the hall corner {corner:?}"
        );
    }
    assert!(site.rotation_to_deg(&want) < 0.1);
    let d = report.diff.expect("diff");
    assert!(d.changes.is_empty(), "false changes: {:#?}", d.changes);
    for p in &report.layout.placements {
        let q = previous.facility(&p.facility).expect("same ids");
        assert!(
            p.pose().translation_to(&q.pose()) < 0.01,
            "{} not in the site frame",
            p.facility
        );
    }
}

#[test]
fn a_rescan_in_the_site_frame_keeps_the_identity() {
    let scene = scene(33);
    let previous = layout_of(&scene);
    let report = process(rescanned(&scene, 34), &previous);
    let alignment = report.layout.alignment.expect("alignment recorded");
    assert_eq!(alignment.status, AlignStatus::Identity, "{alignment:?}");
    assert_eq!(
        report.layout.site_from_scan,
        Some(Pose::identity().to_rows())
    );
    assert!(report.diff.expect("diff").changes.is_empty());
}

#[test]
fn a_merged_rescan_without_stations_still_reports_a_removal() {
    let scene = scene(35);
    let previous = layout_of(&scene);
    let mut changed = scene.clone();
    let gone = changed.objects.remove(2);
    let mut cloud = rescanned(&changed, 36);
    cloud.sensor_origins.clear();
    let report = process(cloud, &previous);
    let d = report.diff.expect("diff");
    let kinds: Vec<(ChangeKind, &str)> = d
        .changes
        .iter()
        .map(|c| (c.kind, c.facility.as_str()))
        .collect();
    assert_eq!(
        kinds,
        [(ChangeKind::Removed, gone.facility.as_str())],
        "{:#?}",
        d.changes
    );
}
