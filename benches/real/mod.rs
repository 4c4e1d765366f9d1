//! What `scanned_real` builds its cases from: the reconstruction with vertex
//! normals, clutter pieces cut from PCL scenes and pasted around a target, and
//! the milk-carton case through the product's registration path.

use std::time::Instant;

use nalgebra::{Isometry3, Point3};
use scan2twin::cloud::{Aabb, PointCloud, SensorOrigin};
use scan2twin::layout::ScanRef;
use scan2twin::library::{ImportSettings, Library};
use scan2twin::register::icp::Dof;
use scan2twin::register::pipeline::{RegionInput, RegisterParams};
use scan2twin::rng::Rng;
use scan2twin::twin::{ScanInput, Twin, TwinParams};

use super::common::{data, data_file};
use super::{moved, random_pose};

/// A mesh's vertices with area-weighted vertex normals (faces wound outward).
pub fn mesh_with_normals(path: &std::path::Path) -> PointCloud {
    let model = scan2twin::mesh::read_model(path, &Default::default()).expect("mesh");
    let scan2twin::mesh::ModelShape::Mesh(mesh) = model.shape else {
        panic!("{} is not a mesh", path.display());
    };
    let mut normals = vec![[0.0f64; 3]; mesh.vertices.len()];
    for t in &mesh.triangles {
        let v = t.map(|i| mesh.vertices[i as usize].map(f64::from));
        let (a, b) = (
            [0, 1, 2].map(|k| v[1][k] - v[0][k]),
            [0, 1, 2].map(|k| v[2][k] - v[0][k]),
        );
        let n = [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ];
        for &i in t {
            for k in 0..3 {
                normals[i as usize][k] += n[k];
            }
        }
    }
    let mut cloud = PointCloud::from_points([0.0; 3], mesh.vertices.clone());
    cloud.normals = Some(
        normals
            .iter()
            .map(|n| {
                let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-12);
                n.map(|v| (v / l) as f32)
            })
            .collect(),
    );
    cloud
}

/// `points` about their centroid, with normals turned away from it (so a
/// target whose own normals are given keeps consistent ones with clutter).
fn centred(points: Vec<[f32; 3]>) -> PointCloud {
    let n = points.len().max(1) as f64;
    let c = [0, 1, 2].map(|k| points.iter().map(|p| p[k] as f64).sum::<f64>() / n);
    let mut cloud = PointCloud::from_points(
        [0.0; 3],
        points
            .iter()
            .map(|p| [0, 1, 2].map(|k| (p[k] as f64 - c[k]) as f32))
            .collect(),
    );
    let tree = scan2twin::cloud::kdtree::KdTree::build(&cloud.points);
    let shape = scan2twin::cloud::normals::estimate(&cloud.points, &tree, &Default::default());
    cloud.normals = Some(
        shape
            .normals
            .iter()
            .zip(&cloud.points)
            .map(|(nr, p)| {
                let out = nr[0] * p[0] + nr[1] * p[1] + nr[2] * p[2] >= 0.0;
                if out {
                    *nr
                } else {
                    nr.map(|v| -v)
                }
            })
            .collect(),
    );
    cloud
}

/// Clutter from other PCL scenes, each centred on its centroid: the chef, the
/// milk carton, and a 12 cm ball cut from the middle of the `rs1` scene.
pub fn clutter_pieces() -> Vec<PointCloud> {
    let load = |rel: &str| {
        scan2twin::io::read_cloud(&data_file(rel))
            .expect("clutter")
            .cloud
    };
    let rs1 = load("scans/pcl/rs1.pcd");
    let c = centred(rs1.points.clone());
    let ball: Vec<[f32; 3]> = c
        .points
        .iter()
        .filter(|p| p[0] * p[0] + p[1] * p[1] + p[2] * p[2] <= 0.06 * 0.06)
        .step_by(2)
        .copied()
        .collect();
    vec![
        centred(load("scans/pcl/chef.pcd").points),
        centred(load("scans/pcl/milk.pcd").points),
        centred(ball),
    ]
}

fn radius(points: &[[f32; 3]], c: [f64; 3]) -> f64 {
    points
        .iter()
        .map(|p| {
            (0..3)
                .map(|k| (p[k] as f64 - c[k]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max)
}

/// `target` with every piece pasted at a random turn and a random direction,
/// 0.12–0.2 m from the target's centroid (beside it, touching at most).
pub fn paste_clutter(target: &PointCloud, pieces: &[PointCloud], rng: &mut Rng) -> PointCloud {
    let n = target.len().max(1) as f64;
    let c = [0, 1, 2].map(|k| target.points.iter().map(|p| p[k] as f64).sum::<f64>() / n);
    let r = radius(&target.points, c);
    let mut out = target.clone();
    for piece in pieces {
        let turn = random_pose(rng, 0.0);
        let dir =
            nalgebra::Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()).normalize();
        let d = rng
            .range(0.12, 0.2)
            .max(0.6 * r + 0.5 * radius(&piece.points, [0.0; 3]));
        let at =
            Isometry3::translation(c[0] + dir.x * d, c[1] + dir.y * d, c[2] + dir.z * d) * turn;
        let placed = moved(piece, &at);
        if let (Some(ns), Some(add)) = (out.normals.as_mut(), placed.normals) {
            ns.extend(add);
        }
        out.points.extend(placed.points);
    }
    out
}

/// How the milk case is posed: the carton re-sampled in a region 5 cm around
/// it (issue 17), or PCL's own carton in one region around the whole scene
/// (issue 10's loose region, no size hint).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MilkCase {
    Resampled,
    LooseRegion,
}

/// The milk carton as a library model, found in the moved scene through
/// `Twin::process_cloud` in 6 DOF (module doc of `scanned_real`).
pub fn milk(starts: usize, case: MilkCase) -> (usize, usize) {
    let dir = std::env::temp_dir().join(format!("scan2twin-bench-milk-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let model = scan2twin::io::read_cloud(&data().join("scans/pcl/milk.pcd"))
        .unwrap()
        .cloud;
    let scene =
        scan2twin::io::read_cloud(&data().join("scans/pcl/milk_cartoon_all_small_clorox.pcd"))
            .unwrap()
            .cloud;
    let mut rng = Rng::new(17);
    let resampled: Vec<[f32; 3]> = match case {
        MilkCase::Resampled => model
            .points
            .iter()
            .step_by(2)
            .map(|p| p.map(|v| v + (rng.gaussian() * 0.001) as f32))
            .collect(),
        MilkCase::LooseRegion => model.points.clone(),
    };
    let file = dir.join("milk_scanned.ply");
    scan2twin::io::ply::write(&file, &PointCloud::from_points([0.0; 3], resampled.clone()))
        .unwrap();
    let db = dir.join("lib.sqlite");
    let mut lib = Library::open(&db).unwrap();
    lib.import_file(&file, &ImportSettings::default()).unwrap();
    drop(lib);
    let mut register = RegisterParams {
        dof: Dof::Six,
        ..RegisterParams::default()
    };
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<usize>().ok());
    if let Some(n) = env("MILK_ROUNDS") {
        register.schedule.ransac_rounds_6dof = n;
    }
    if let Some(n) = env("MILK_REFINE") {
        register.refine_hypotheses = n;
    }
    let params = TwinParams::default().with_register(register);
    let twin = Twin::open(&db, params).unwrap();
    let (mut right, mut adds, mut secs) = (0, Vec::new(), Vec::new());
    let mut rng = Rng::new(2025);
    for k in 0..starts {
        let t = random_pose(&mut rng, 0.5);
        let mut cloud = moved(&scene, &t);
        let camera = t * Point3::origin();
        cloud.sensor_origins = vec![SensorOrigin {
            position: [camera.x, camera.y, camera.z],
            world_from_sensor: None,
            points: 0..cloud.len(),
        }];
        let bounds = match case {
            MilkCase::Resampled => Aabb::of_points(&moved(&model, &t).points)
                .unwrap()
                .expanded(0.05),
            MilkCase::LooseRegion => Aabb::of_points(&cloud.points).unwrap().expanded(0.01),
        };
        let input = ScanInput {
            regions: Some(vec![RegionInput {
                id: "R1".into(),
                bounds,
            }]),
            ..ScanInput::default()
        };
        let t0 = Instant::now();
        let report = twin
            .process_cloud(cloud, ScanRef::default(), &input, None)
            .unwrap();
        secs.push(t0.elapsed().as_secs_f64());
        let p = &report.layout.placements[0];
        let placed = p.pose().0;
        let add = resampled
            .iter()
            .map(|q| {
                let q = Point3::new(q[0] as f64, q[1] as f64, q[2] as f64);
                (placed * q - t * q).norm()
            })
            .sum::<f64>()
            / resampled.len() as f64;
        let ok = p.model == "milk_scanned" && add <= 0.005;
        right += usize::from(ok);
        adds.push(add);
        if !ok {
            println!(
                "  milk start {k}: {} {:?}, ADD {:.1} mm, fitness {:.2}, coverage {:.2}, reason {:?}",
                p.model,
                p.status,
                add * 1e3,
                p.fitness,
                p.coverage,
                p.reason
            );
        }
    }
    adds.sort_by(f64::total_cmp);
    secs.sort_by(f64::total_cmp);
    let what = match case {
        MilkCase::Resampled => "MILK re-sampled, region 5 cm around",
        MilkCase::LooseRegion => "MILK as cut from the scene, one region around the whole scene",
    };
    println!(
        "{what}, 6 DOF: {right}/{starts} within 5 mm (ADD); median ADD {:.2} mm, worst {:.1} mm; per scan median {:.2} s",
        adds[adds.len() / 2] * 1e3,
        adds[adds.len() - 1] * 1e3,
        secs[secs.len() / 2]
    );
    let _ = std::fs::remove_dir_all(&dir);
    (right, starts)
}
