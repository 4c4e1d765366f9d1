//! Segmentation on a simulated hall of real models: every machine one region,
//! no region covering two machines, walls and a column left out.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use scan2twin::cloud::PointCloud;
use scan2twin::mesh::{read_model, ImportOptions, ModelShape};
use scan2twin::segment::{segment, SegmentParams, LABEL_CLUTTER, LABEL_STRUCTURE};
use scan2twin::sim::scene::Hall;
use scan2twin::sim::{self, Candidate, LayoutParams, RandomSceneParams};

fn candidates() -> Vec<Candidate> {
    [
        "models/ariac/assembly_table.stl",
        "models/ariac/conveyor_belt.stl",
        "models/aws_warehouse/ShelfD_01.stl",
        "models/aws_warehouse/DeskC_01.stl",
        "models/gazebo/control_console.stl",
        "models/aws_warehouse/PalletJackB_01.stl",
        "models/robots/kuka_kr16_2_zero_pose.stl",
    ]
    .iter()
    .map(|rel| {
        let path = common::data(rel);
        let file = read_model(&path, &ImportOptions::default())
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let ModelShape::Mesh(mesh) = file.shape else {
            panic!("{rel}: not a mesh");
        };
        Candidate::new(rel.rsplit('/').next().unwrap_or(rel), mesh)
    })
    .collect()
}

/// Per region, the points of each machine (index = placement; last = no machine),
/// and per machine the points segmentation kept as object points.
fn tally(
    truth: &[u32],
    labels: &[u32],
    machines: usize,
    regions: usize,
) -> (Vec<Vec<usize>>, Vec<usize>) {
    let mut counts = vec![vec![0usize; machines + 1]; regions];
    let mut kept = vec![0usize; machines];
    for (&t, &l) in truth.iter().zip(labels) {
        let k = if t >= 1 && (t as usize) <= machines {
            t as usize - 1
        } else {
            machines
        };
        if l != LABEL_STRUCTURE && k < machines {
            kept[k] += 1;
        }
        if l != LABEL_STRUCTURE && l != LABEL_CLUTTER {
            counts[l as usize - 1][k] += 1;
        }
    }
    (counts, kept)
}

#[test]
fn every_machine_of_a_simulated_hall_is_one_region() {
    let size_m = [20.0, 14.0, 5.0];
    let mut params = RandomSceneParams {
        hall: Hall {
            size_m,
            columns: vec![[10.0, 7.0]],
            column_size_m: 0.4,
        },
        machines: 7,
        layout: LayoutParams {
            clearance_m: 0.4,
            ..Default::default()
        },
        ..Default::default()
    };
    params.scanner.step_deg = 0.3;
    let scene = sim::random_scene(&candidates(), &params, 3).expect("scene");
    let scan = sim::simulate(&scene).expect("simulate");
    let seg = segment(&scan.cloud, &SegmentParams::default());
    let n = scene.objects.len();
    let (counts, kept) = tally(&scan.labels, &seg.labels, n, seg.regions.len());
    for k in 0..n {
        let found = counts.iter().any(|c| {
            let total: usize = c.iter().sum();
            c[k] as f64 >= 0.8 * kept[k] as f64 && c[k] as f64 >= 0.9 * total as f64
        });
        let parts: Vec<(usize, usize)> = counts
            .iter()
            .map(|c| (c[k], c.iter().sum()))
            .filter(|p| p.0 > 0)
            .collect();
        assert!(
            found,
            "{} ({}) is not one region: {} object points, parts (its, region) {parts:?}",
            scene.objects[k].facility, scene.objects[k].model, kept[k]
        );
    }
    for (r, c) in counts.iter().enumerate() {
        let total: usize = c.iter().sum();
        let owners = c[..n]
            .iter()
            .filter(|&&x| x as f64 >= 0.1 * total as f64)
            .count();
        assert!(
            owners <= 1,
            "region {:?} covers {owners} machines: {c:?}",
            seg.regions[r]
        );
        assert!(
            2 * c[..n].iter().max().copied().unwrap_or(0) > total,
            "region {:?} belongs to no machine (column, wall, clutter): {c:?}",
            seg.regions[r]
        );
    }
    assert_eq!(seg.regions.len(), n, "{:?}", seg.regions);
}

/// Points on the top and the four sides of a box, 1 cm apart (no noise: the grid is the test).
fn box_surface(min: [f64; 3], max: [f64; 3], out: &mut Vec<[f32; 3]>) {
    let step = 0.01;
    let steps = |a: f64, b: f64| ((b - a) / step).round() as usize;
    let (nx, ny, nz) = (
        steps(min[0], max[0]),
        steps(min[1], max[1]),
        steps(min[2], max[2]),
    );
    for i in 0..=nx {
        for j in 0..=ny {
            let (x, y) = (min[0] + i as f64 * step, min[1] + j as f64 * step);
            out.push([x as f32, y as f32, max[2] as f32]);
        }
    }
    for k in 0..=nz {
        let z = min[2] + k as f64 * step;
        for i in 0..=nx {
            let x = min[0] + i as f64 * step;
            out.push([x as f32, min[1] as f32, z as f32]);
            out.push([x as f32, max[1] as f32, z as f32]);
        }
        for j in 0..=ny {
            let y = min[1] + j as f64 * step;
            out.push([min[0] as f32, y as f32, z as f32]);
            out.push([max[0] as f32, y as f32, z as f32]);
        }
    }
}

#[test]
fn two_boxes_a_narrow_walkway_apart_are_two_regions() {
    let mut pts = Vec::new();
    // A floor seen everywhere except under the boxes (also in the 0.3 m between them), 5 cm apart.
    for i in 0..=300 {
        for j in 0..=200 {
            let (x, y) = (i as f64 * 0.05, j as f64 * 0.05);
            let under =
                ((4.0..=5.5).contains(&x) || (5.8..=7.3).contains(&x)) && (4.0..=6.0).contains(&y);
            if !under {
                pts.push([x as f32, y as f32, 0.0]);
            }
        }
    }
    box_surface([4.0, 4.0, 0.0], [5.5, 6.0, 1.6], &mut pts);
    box_surface([5.8, 4.0, 0.0], [7.3, 6.0, 1.2], &mut pts);
    let params = SegmentParams {
        region_margin_m: 0.0,
        ..Default::default()
    };
    let seg = segment(&PointCloud::from_points([0.0; 3], pts), &params);
    assert_eq!(seg.regions.len(), 2, "{:?}", seg.regions);
    assert!(
        (seg.regions[0].max[0] - 5.5).abs() < 0.02,
        "{:?}",
        seg.regions
    );
    assert!(
        (seg.regions[1].min[0] - 5.8).abs() < 0.02,
        "{:?}",
        seg.regions
    );
}
