//! The registration core on real third-party data (tests/data/scans):
//! the small_gicp LiDAR pair against its stated ground truth, Stanford bunny
//! range scans against `bun.conf`, and PCL's milk carton found in its cluttered
//! Kinect scene with 6-DOF RANSAC + GICP.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use scan2twin::cloud::kdtree::KdTree;
use scan2twin::cloud::PointCloud;
use scan2twin::layout::Pose;
use scan2twin::register::coarse::CoarseParams;
use scan2twin::register::features::FpfhParams;
use scan2twin::register::icp::{pose_error, Dof, Stage};
use scan2twin::register::pairwise::CoarseStage;
use scan2twin::register::{pairwise, PairwiseParams};
use scan2twin::rng::Rng;

use common::clouds::{load, transformed};

/// RMS distance from `source` under `pose` to the nearest `target` point (origins zero).
fn residual_m(source: &PointCloud, target: &KdTree, pose: &Isometry3<f64>) -> f64 {
    let moved = transformed(source, pose);
    let sq: Vec<f64> = moved
        .points
        .iter()
        .step_by(10)
        .filter_map(|p| {
            target
                .nearest_within(p, 0.05)
                .map(|n| n.distance_sq_m2 as f64)
        })
        .collect();
    let miss = moved.points.len() / 10 + 1 - sq.len();
    // Points without a neighbour count as 5 cm off.
    ((sq.iter().sum::<f64>() + miss as f64 * 0.0025) / (sq.len() + miss) as f64).sqrt()
}

#[test]
fn small_gicp_pair_matches_stated_truth() {
    let source = load("scans/small_gicp/source.ply");
    let target = load("scans/small_gicp/target.ply");
    assert_eq!(source.len(), 69792);
    let text =
        std::fs::read_to_string(common::data("scans/small_gicp/T_target_source.txt")).unwrap();
    let v: Vec<f64> = text
        .split_whitespace()
        .map(|s| s.parse().unwrap())
        .collect();
    let truth = Pose::parse_rows(&std::array::from_fn(|r| {
        std::array::from_fn(|c| v[r * 4 + c])
    }))
    .unwrap()
    .0;
    let r = pairwise(&source, &target, &PairwiseParams::default()).unwrap();
    let (deg, m) = pose_error(&r.target_from_source, &truth);
    eprintln!(
        "small_gicp pair: {:.2} cm {:.3}° from the stated truth",
        m * 100.0,
        deg
    );
    assert!(
        m < 0.05 && deg < 0.5,
        "{:.3} m {:.3}° from the stated truth: {:?}",
        m,
        deg,
        r.fine
    );
    assert!(r.fine.fitness > 0.5 && !r.fine.degenerate, "{:?}", r.fine);
}

/// `bmesh file tx ty tz qx qy qz qw` lines of bun.conf.
fn bun_conf() -> Vec<(String, Isometry3<f64>)> {
    let text = std::fs::read_to_string(common::data("scans/stanford_bunny/bun.conf")).unwrap();
    text.lines()
        .filter(|l| l.starts_with("bmesh"))
        .map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            let n: Vec<f64> = w[2..9].iter().map(|s| s.parse().unwrap()).collect();
            let q = UnitQuaternion::from_quaternion(Quaternion::new(n[6], n[3], n[4], n[5]));
            (
                w[1].to_string(),
                Isometry3::from_parts(Translation3::new(n[0], n[1], n[2]), q),
            )
        })
        .collect()
}

fn bunny_params() -> PairwiseParams {
    // Each range scan is in the scanner's frame, which looks along −z.
    let viewpoint = Some([0.0, 0.1, 1.0]);
    PairwiseParams {
        stages: vec![
            Stage {
                voxel_m: 0.004,
                max_distance_m: 0.02,
            },
            Stage {
                voxel_m: 0.002,
                max_distance_m: 0.005,
            },
        ],
        normal_neighbours: 15,
        coarse: Some(CoarseStage {
            voxel_m: 0.003,
            fpfh: FpfhParams {
                radius_m: 0.015,
                max_neighbours: 100,
            },
            ransac: CoarseParams {
                dof: Dof::Six,
                inlier_distance_m: 0.005,
                seed: 7,
                ..Default::default()
            },
            ..Default::default()
        }),
        source_viewpoint: viewpoint,
        target_viewpoint: viewpoint,
        ..Default::default()
    }
}

#[test]
fn bunny_range_scans_align_pairwise_like_bun_conf() {
    let conf = bun_conf();
    let pose_of = |name: &str| {
        conf.iter()
            .find(|(f, _)| f == name)
            .map(|(_, p)| *p)
            .unwrap()
    };
    for (src, tgt) in [
        ("bun045.ply", "bun000.ply"),
        ("bun315.ply", "bun000.ply"),
        ("bun090.ply", "bun045.ply"),
    ] {
        let source = load(&format!("scans/stanford_bunny/{src}"));
        let target = load(&format!("scans/stanford_bunny/{tgt}"));
        let (ws, wt) = (pose_of(src), pose_of(tgt));
        // The conventions are a known trap: try the pose and its inverse, with the
        // quaternion as given and conjugated; keep the one that fits the data best.
        let conj =
            |p: &Isometry3<f64>| Isometry3::from_parts(p.translation, p.rotation.conjugate());
        let candidates = [
            wt.inverse() * ws,
            wt * ws.inverse(),
            conj(&wt).inverse() * conj(&ws),
            conj(&wt) * conj(&ws).inverse(),
        ];
        let tree = KdTree::build(&target.points);
        let truth = *candidates
            .iter()
            .min_by(|a, b| residual_m(&source, &tree, a).total_cmp(&residual_m(&source, &tree, b)))
            .unwrap();
        let r = pairwise(&source, &target, &bunny_params()).unwrap();
        let (deg, m) = pose_error(&r.target_from_source, &truth);
        eprintln!(
            "{src} → {tgt}: {deg:.3}° {:.2} mm off bun.conf, {} feature matches",
            m * 1e3,
            r.correspondences
        );
        assert!(
            deg < 2.0 && m < 0.005,
            "{src} → {tgt}: {deg:.2}° {m:.4} m off bun.conf; {:?}",
            r.fine
        );
    }
}

#[test]
fn milk_carton_found_in_cluttered_scene_6dof() {
    let model = load("scans/pcl/milk.pcd");
    let scene = load("scans/pcl/milk_cartoon_all_small_clorox.pcd");
    assert_eq!(scene.len(), 241_407, "NaN points are dropped");
    assert!(scene.points.iter().all(|p| p.iter().all(|c| c.is_finite())));
    // milk.pcd was cut out of the scene and sits at identity: move it away first.
    let mut rng = Rng::new(2024);
    let axis = Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()).normalize();
    let moved_from_model = Isometry3::from_parts(
        Translation3::new(
            rng.range(-0.5, 0.5),
            rng.range(-0.5, 0.5),
            rng.range(-0.5, 0.5),
        ),
        UnitQuaternion::from_scaled_axis(axis * rng.range(0.5, 2.5)),
    );
    let moved = transformed(&model, &moved_from_model);
    // The Kinect sits at the scene's zero; it moves with the model.
    let camera = moved_from_model * Point3::origin();
    let params = PairwiseParams {
        stages: vec![
            Stage {
                voxel_m: 0.005,
                max_distance_m: 0.02,
            },
            Stage {
                voxel_m: 0.003,
                max_distance_m: 0.008,
            },
        ],
        normal_neighbours: 15,
        coarse: Some(CoarseStage {
            voxel_m: 0.005,
            fpfh: FpfhParams {
                radius_m: 0.025,
                max_neighbours: 100,
            },
            ransac: CoarseParams {
                dof: Dof::Six,
                inlier_distance_m: 0.0075,
                seed: 3,
                ..Default::default()
            },
            ..Default::default()
        }),
        source_viewpoint: Some([camera.x, camera.y, camera.z]),
        target_viewpoint: Some([0.0, 0.0, 0.0]),
        ..Default::default()
    };
    let r = pairwise(&moved, &scene, &params).unwrap();
    let (deg, m) = pose_error(&r.target_from_source, &moved_from_model.inverse());
    eprintln!(
        "milk: {deg:.3}° {:.2} mm off, {} feature matches, coarse {:?}",
        m * 1e3,
        r.correspondences,
        r.coarse
    );
    assert!(
        deg < 3.0 && m < 0.01,
        "milk found {deg:.2}° {m:.4} m off; coarse {:?} fine {:?}",
        r.coarse,
        r.fine
    );
}
