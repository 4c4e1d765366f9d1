//! Scanned models found in other scans, on real third-party data with ground
//! truth (prints figures; `cargo bench --bench scanned_real`).
//!
//! * `bunny`: every Stanford bunny range scan registered, 6-DOF, into each other
//!   view it overlaps (≥ 40 % of its points within 2 mm under `bun.conf`) and
//!   into the zippered reconstruction `bun_zipper_res2`, each from 20 random
//!   starting transforms (any axis, any angle, up to 0.3 m away), with clutter
//!   pasted around the target: PCL's chef, milk carton and a piece of the
//!   `rs1` clutter scene, each at a random place and turn 0.12–0.2 m from the
//!   bunny. Right = within 5 mm and 1° of `bun.conf`.
//! * `milk`: PCL's milk carton re-sampled (every other point dropped, 1 mm
//!   Gaussian noise) imported as a point-cloud model into a library, then found
//!   with `Twin::process_cloud` (the product's path: `register --regions R.json
//!   --dof 6`) in the cluttered Kinect scene moved by 20 random rigid
//!   transforms, with a region 5 cm around the carton. Right = the model's
//!   points within 5 mm of where they belong on average (ADD).
//! * `milk_loose`: PCL's own carton (a subset of the scene's points) with one
//!   region around the whole scene and no size hint (issue 10's loose region).
//!
//! Arguments: `--only bunny|milk|milk_loose`, `--starts N` (default 20).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Instant;

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use scan2twin::cloud::kdtree::KdTree;
use scan2twin::cloud::PointCloud;
use scan2twin::register::icp::{pose_error, Dof};
use scan2twin::register::scanned_pair::{self, ScannedPairParams};
use scan2twin::rng::Rng;

mod common;
mod real;
use common::{data, init_logging};

const VIEWS: [&str; 10] = [
    "bun000", "bun045", "bun090", "bun180", "bun270", "bun315", "chin", "ear_back", "top2", "top3",
];

fn load(rel: &str) -> PointCloud {
    scan2twin::io::read_cloud(&common::data_file(rel))
        .unwrap_or_else(|e| panic!("{e}"))
        .cloud
}

fn moved(cloud: &PointCloud, pose: &Isometry3<f64>) -> PointCloud {
    let mut out = PointCloud::from_points(
        [0.0; 3],
        cloud
            .points
            .iter()
            .map(|p| {
                let q = pose * Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                [q.x as f32, q.y as f32, q.z as f32]
            })
            .collect(),
    );
    out.normals = cloud.normals.as_ref().map(|ns| {
        ns.iter()
            .map(|n| {
                let m = pose.rotation * Vector3::new(n[0] as f64, n[1] as f64, n[2] as f64);
                [m.x as f32, m.y as f32, m.z as f32]
            })
            .collect()
    });
    out
}

/// A random rigid transform: uniform axis, angle in [0, 180°], shift ≤ `shift_m`.
fn random_pose(rng: &mut Rng, shift_m: f64) -> Isometry3<f64> {
    let axis = Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()).normalize();
    let angle = rng.range(0.0, std::f64::consts::PI);
    Isometry3::from_parts(
        Translation3::new(
            rng.range(-shift_m, shift_m),
            rng.range(-shift_m, shift_m),
            rng.range(-shift_m, shift_m),
        ),
        UnitQuaternion::from_scaled_axis(axis * angle),
    )
}

/// Share of `source` points within `within_m` of `target` under `pose`.
fn overlap(source: &PointCloud, target: &KdTree, pose: &Isometry3<f64>, within_m: f32) -> f64 {
    let m = moved(source, pose);
    let step = (m.points.len() / 2000).max(1);
    let (mut near, mut n) = (0usize, 0usize);
    for p in m.points.iter().step_by(step) {
        n += 1;
        near += usize::from(target.nearest_within(p, within_m).is_some());
    }
    near as f64 / n.max(1) as f64
}

/// The bun.conf lines, `name → pose` as written (t, then q = (qx, qy, qz, qw)).
fn bun_conf() -> Vec<(String, Isometry3<f64>)> {
    let text = std::fs::read_to_string(data().join("scans/stanford_bunny/bun.conf")).unwrap();
    text.lines()
        .filter(|l| l.starts_with("bmesh"))
        .map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            let n: Vec<f64> = w[2..9].iter().map(|s| s.parse().unwrap()).collect();
            let q = UnitQuaternion::from_quaternion(Quaternion::new(n[6], n[3], n[4], n[5]));
            (
                w[1].trim_end_matches(".ply").to_string(),
                Isometry3::from_parts(Translation3::new(n[0], n[1], n[2]), q),
            )
        })
        .collect()
}

fn bunny(starts: usize) -> (usize, usize) {
    let zipper = real::mesh_with_normals(&data().join("scans/stanford_bunny/bun_zipper_res2.ply"));
    let zipper_tree = KdTree::build(&zipper.points);
    let conf = bun_conf();
    // Each view's world_from_scan: the reading of its bun.conf line (as given,
    // inverted, conjugated) that puts it on the reconstruction best.
    let views: Vec<(String, PointCloud, Isometry3<f64>)> = VIEWS
        .iter()
        .map(|name| {
            let cloud = load(&format!("scans/stanford_bunny/{name}.ply"));
            let ws = conf.iter().find(|(n, _)| n == name).unwrap().1;
            let conj = Isometry3::from_parts(ws.translation, ws.rotation.conjugate());
            let best = [ws, ws.inverse(), conj, conj.inverse()]
                .into_iter()
                .max_by(|a, b| {
                    overlap(&cloud, &zipper_tree, a, 0.002).total_cmp(&overlap(
                        &cloud,
                        &zipper_tree,
                        b,
                        0.002,
                    ))
                })
                .unwrap();
            println!(
                "  {name}: {} points, {:.0} % on the reconstruction within 2 mm under bun.conf",
                cloud.len(),
                100.0 * overlap(&cloud, &zipper_tree, &best, 0.002)
            );
            (name.to_string(), cloud, best)
        })
        .collect();
    let clutter = real::clutter_pieces();
    let mut pairs: Vec<(usize, Option<usize>)> = Vec::new();
    for s in 0..views.len() {
        for t in 0..views.len() {
            if s == t {
                continue;
            }
            let tree = KdTree::build(&views[t].1.points);
            let truth = views[t].2.inverse() * views[s].2;
            if overlap(&views[s].1, &tree, &truth, 0.002) >= 0.4 {
                pairs.push((s, Some(t)));
            }
        }
        pairs.push((s, None));
    }
    let verbose = std::env::var_os("SCANNED_VERBOSE").is_some();
    let mut params = ScannedPairParams::for_object_size(0.2, Dof::Six);
    let (mut right, mut total) = (0, 0);
    let mut secs = Vec::new();
    for (pi, &(s, t)) in pairs.iter().enumerate() {
        let (target, world_from_target, tname) = match t {
            Some(t) => (&views[t].1, views[t].2, views[t].0.as_str()),
            None => (&zipper, Isometry3::identity(), "bun_zipper"),
        };
        let truth = world_from_target.inverse() * views[s].2;
        let mut rng = Rng::new(9000 + pi as u64);
        let mut pair_right = 0;
        let mut worst = (0.0f64, 0.0f64);
        for _ in 0..starts {
            let start = random_pose(&mut rng, 0.3);
            let source = moved(&views[s].1, &start);
            // The range scanner looked from +z in every view's own frame.
            let camera = start * Point3::new(0.0, 0.1, 1.0);
            params.source_viewpoint = Some([camera.x, camera.y, camera.z]);
            params.target_viewpoint = t.map(|_| [0.0, 0.1, 1.0]);
            let cluttered = real::paste_clutter(target, &clutter, &mut rng);
            let t0 = Instant::now();
            let r = scanned_pair::register(&source, &cluttered, &params);
            secs.push(t0.elapsed().as_secs_f64());
            let (found, fitness, rounds) = r.map_or((Isometry3::identity(), 0.0, 0), |r| {
                (r.target_from_source, r.fine.fitness, r.rounds)
            });
            let (deg, m) = pose_error(&found, &(truth * start.inverse()));
            let ok = deg <= 1.0 && m <= 0.005;
            if !ok && verbose {
                println!(
                    "    miss: {deg:.1}° {:.1} mm, fitness {fitness:.2}, {rounds} rounds",
                    m * 1e3
                );
            }
            pair_right += usize::from(ok);
            if !ok {
                worst = (worst.0.max(deg), worst.1.max(m));
            }
        }
        println!(
            "  {} → {tname}: {pair_right}/{starts}{}",
            views[s].0,
            if pair_right < starts {
                format!("  (worst miss {:.1}°, {:.1} mm)", worst.0, worst.1 * 1e3)
            } else {
                String::new()
            }
        );
        right += pair_right;
        total += starts;
    }
    secs.sort_by(f64::total_cmp);
    println!(
        "BUNNY: {right}/{total} = {:.1} % within 5 mm and 1° of bun.conf ({} pairs × {starts} starts, clutter pasted); per registration median {:.3} s, 90th percentile {:.3} s",
        100.0 * right as f64 / total.max(1) as f64,
        pairs.len(),
        secs[secs.len() / 2],
        secs[secs.len() * 9 / 10]
    );
    (right, total)
}

fn main() {
    init_logging();
    let args: Vec<String> = std::env::args().collect();
    let value = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let only = value("--only");
    let starts: usize = value("--starts").and_then(|s| s.parse().ok()).unwrap_or(20);
    if only.as_deref().is_none_or(|o| o == "bunny") {
        bunny(starts);
    }
    if only.as_deref().is_none_or(|o| o == "milk") {
        real::milk(starts, real::MilkCase::Resampled);
    }
    if only.as_deref().is_none_or(|o| o == "milk_loose") {
        real::milk(starts, real::MilkCase::LooseRegion);
    }
}
