//! A loose region in 6 DOF, as a user meets it: PCL's cluttered Kinect scene
//! moved into another frame, one region around the whole of it, no size hint,
//! a library that holds the milk carton and a look-alike in size (the Stanford
//! bunny), and `scan2twin register --dof 6`. The carton must be found where
//! it stands, with its own model, both with the Kinect's origin as the
//! scan's station and without one (a merged export).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use scan2twin::cloud::{Aabb, SensorOrigin};
use scan2twin::layout::Layout;
use scan2twin::library::{ImportSettings, Library};
use scan2twin::rng::Rng;

use common::cli::{bin, run, scratch};
use common::clouds::{load as read, transformed as moved};

#[test]
fn milk_carton_found_in_a_region_around_the_whole_scene() {
    let dir = scratch("loose");
    let carton = read("scans/pcl/milk.pcd");
    let scene = read("scans/pcl/milk_cartoon_all_small_clorox.pcd");
    // The carton as a point model (milk.pcd was cut out of the scene: at identity in it).
    let model_file = dir.join("milk.ply");
    scan2twin::io::ply::write(&model_file, &carton).unwrap();
    let db = dir.join("lib.sqlite");
    let mut lib = Library::open(&db).unwrap();
    let files = [
        model_file,
        common::data("scans/stanford_bunny/bun_zipper_res2.ply"),
    ];
    let out = lib.import(&files, &ImportSettings::default(), |_| {});
    assert!(out.iter().all(|o| o.result.is_ok()), "import failed");
    drop(lib);

    let mut rng = Rng::new(31);
    for (k, with_station) in [true, false].into_iter().enumerate() {
        let axis = Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()).normalize();
        let world_from_scene = Isometry3::from_parts(
            Translation3::new(
                rng.range(-3.0, 3.0),
                rng.range(-3.0, 3.0),
                rng.range(0.0, 2.0),
            ),
            UnitQuaternion::from_scaled_axis(axis * rng.range(0.5, 2.5)),
        );
        let mut cloud = moved(&scene, &world_from_scene);
        if with_station {
            let camera = world_from_scene * Point3::origin();
            cloud.sensor_origins = vec![SensorOrigin {
                position: [camera.x, camera.y, camera.z],
                world_from_sensor: None,
                points: 0..cloud.len(),
            }];
        }
        let scan = dir.join(format!("scene{k}.ply"));
        scan2twin::io::ply::write(&scan, &cloud).unwrap();
        let b = Aabb::of_points(&cloud.points).unwrap().expanded(0.01);
        let regions = dir.join(format!("regions{k}.json"));
        let json = serde_json::json!({"regions": [{"id": "R1", "min": b.min, "max": b.max}]});
        std::fs::write(&regions, json.to_string()).unwrap();
        let layout_file = dir.join(format!("layout{k}.json"));
        run(bin()
            .arg("register")
            .arg(&scan)
            .arg("--library")
            .arg(&db)
            .arg("--regions")
            .arg(&regions)
            .args(["--dof", "6", "--out"])
            .arg(&layout_file));
        let layout: Layout =
            serde_json::from_str(&std::fs::read_to_string(&layout_file).unwrap()).unwrap();
        assert_eq!(layout.placements.len(), 1, "one region, one placement");
        let p = &layout.placements[0];
        assert_eq!(p.model, "milk", "station {with_station}: {p:?}");
        // ADD: the carton's points where the layout puts them against the truth.
        let placed = p.pose().0;
        let add_m = carton
            .points
            .iter()
            .map(|q| {
                let q = Point3::new(q[0] as f64, q[1] as f64, q[2] as f64);
                (placed * q - world_from_scene * q).norm()
            })
            .sum::<f64>()
            / carton.len() as f64;
        eprintln!(
            "station {with_station}: ADD {:.2} mm, fitness {:.2}",
            add_m * 1e3,
            p.fitness
        );
        assert!(
            add_m <= 0.005,
            "station {with_station}: ADD {:.1} mm",
            add_m * 1e3
        );
    }
}
