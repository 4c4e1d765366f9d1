//! Simulator benchmark: a 30 m × 20 m × 7 m hall, 8 generated machines (1–4 m,
//! ~1 000–3 000 triangles each), 4 stations at 0.2° — about 5 million points.
//! Prints figures; run with `cargo bench --bench simulate`. Target: < 10 s on 2 cores.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Instant;

use scan2twin::sim::layout::{Candidate, RandomSceneParams};
use scan2twin::sim::scene::ScannerParams;
use scan2twin::sim::shapes::machine_mesh;
use scan2twin::sim::{self, GroundTruth};

fn main() {
    let sizes = [
        [4.0, 2.0, 2.5],
        [3.0, 1.5, 2.0],
        [2.5, 2.5, 1.8],
        [2.0, 1.0, 1.5],
        [3.5, 1.2, 1.2],
        [1.5, 1.5, 2.2],
        [1.2, 1.0, 1.0],
        [3.0, 2.0, 3.0],
    ];
    let candidates: Vec<Candidate> = sizes
        .iter()
        .enumerate()
        .map(|(i, &s)| Candidate::new(format!("machine_{i}"), machine_mesh(i as u64, s)))
        .collect();
    let params = RandomSceneParams {
        scanner: ScannerParams {
            step_deg: 0.2,
            ..Default::default()
        },
        ..Default::default()
    };
    let scene = match sim::random_scene(&candidates, &params, 1) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("layout failed: {e}");
            std::process::exit(1);
        }
    };
    let triangles: usize = scene.objects.iter().map(|o| o.mesh.triangles.len()).sum();
    let rays = scene.scanner.rays_per_station() * scene.stations.len() as u64;
    println!(
        "hall {:?} m, {} machines ({} triangles), {} stations, step {}°, {} rays, {} rayon threads",
        scene.hall.size_m,
        scene.objects.len(),
        triangles,
        scene.stations.len(),
        scene.scanner.step_deg,
        rays,
        rayon::current_num_threads()
    );

    for run in 1..=2 {
        let t0 = Instant::now();
        let scan = match sim::simulate(&scene) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("simulate failed: {e}");
                std::process::exit(1);
            }
        };
        let secs = t0.elapsed().as_secs_f64();
        let gt = GroundTruth::of_scene(&scene, Some(&scan));
        // FNV-1a over the point bits: equal across runs proves determinism at a glance.
        let checksum = scan
            .cloud
            .points
            .iter()
            .flatten()
            .fold(0xcbf2_9ce4_8422_2325u64, |h, v| {
                (h ^ u64::from(v.to_bits())).wrapping_mul(0x100_0000_01b3)
            });
        let seen: Vec<u64> = gt
            .placements
            .iter()
            .map(|p| p.points.unwrap_or(0))
            .collect();
        println!(
            "run {run}: {} points in {secs:.2} s = {:.2} M points/s; checksum {checksum:016x}; points per machine {seen:?}",
            scan.cloud.len(),
            scan.cloud.len() as f64 / secs / 1e6
        );
    }
}
