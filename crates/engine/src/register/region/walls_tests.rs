//! Walls through hand-drawn regions: found where a wall runs through the box,
//! never in a machine's own faces or a neighbour's.

use super::*;
use crate::register::region::{prepare_region, RegionParams};

/// Points on the visible faces of an axis-aligned box (no bottom), 2 mm noise.
fn box_faces(rng: &mut Rng, min: [f64; 3], max: [f64; 3], n: usize, out: &mut Vec<[f32; 3]>) {
    for _ in 0..n {
        let (a, b) = (rng.uniform(), rng.uniform());
        let lerp = |k: usize, t: f64| min[k] + t * (max[k] - min[k]);
        let p = match rng.below(5) {
            0 => [lerp(0, a), lerp(1, b), max[2]],
            1 => [min[0], lerp(1, a), lerp(2, b)],
            2 => [max[0], lerp(1, a), lerp(2, b)],
            3 => [lerp(0, a), min[1], lerp(2, b)],
            _ => [lerp(0, a), max[1], lerp(2, b)],
        };
        out.push(p.map(|v| (v + 0.002 * rng.gaussian()) as f32));
    }
}

/// A 20 × 12 m floor and, when asked, the walls y = 0 and x = 0, 6 m high.
fn hall(rng: &mut Rng, walls: bool) -> Vec<[f32; 3]> {
    let mut pts = Vec::new();
    for _ in 0..200_000 {
        let (x, y) = (rng.range(0.0, 20.0), rng.range(0.0, 12.0));
        pts.push([x as f32, y as f32, (0.002 * rng.gaussian()) as f32]);
    }
    if walls {
        for _ in 0..150_000 {
            let (t, z) = (rng.uniform(), rng.range(0.0, 6.0));
            let noise = 0.003 * rng.gaussian();
            pts.push([(20.0 * t) as f32, noise as f32, z as f32]);
            pts.push([noise as f32, (12.0 * t) as f32, z as f32]);
        }
    }
    pts
}

fn region_of(min: [f64; 3], max: [f64; 3], grow_m: f64) -> Aabb {
    Aabb::from_corners(
        [min[0] - grow_m, min[1] - grow_m, min[2]],
        [max[0] + grow_m, max[1] + grow_m, max[2] + grow_m],
    )
}

#[test]
fn a_wall_behind_a_machine_is_found_and_its_points_leave_the_region() {
    let mut rng = Rng::new(3);
    let mut pts = hall(&mut rng, true);
    let (min, max) = ([5.0, 0.05, 0.0], [7.0, 1.05, 1.5]);
    box_faces(&mut rng, min, max, 30_000, &mut pts);
    let cloud = PointCloud::from_points([0.0; 3], pts);
    let region = region_of(min, max, 0.2);
    let walls = walls_through(&cloud, &region, &WallParams::default());
    assert_eq!(walls.len(), 1, "{walls:?}");
    assert!(
        walls[0].dir[1].abs() < 0.01 && walls[0].point[1].abs() < 0.01,
        "{walls:?}"
    );
    let rc = prepare_region(&cloud, &region, &RegionParams::default()).expect("region");
    let c = rc.frame_origin;
    let on_wall = rc
        .points
        .iter()
        .filter(|p| p[1] as f64 + c[1] < 0.03)
        .count();
    assert_eq!(on_wall, 0, "wall points kept of {}", rc.points.len());
    let x_span = rc.points.iter().map(|p| p[0] as f64 + c[0]);
    let (lo, hi) = x_span.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    assert!(
        lo > 4.95 && hi < 7.05,
        "the machine's points only: x {lo:.2}..{hi:.2}"
    );
}

#[test]
fn a_machine_in_a_corner_has_two_walls() {
    let mut rng = Rng::new(4);
    let mut pts = hall(&mut rng, true);
    let (min, max) = ([0.05, 0.05, 0.0], [1.5, 2.0, 2.5]);
    box_faces(&mut rng, min, max, 30_000, &mut pts);
    let cloud = PointCloud::from_points([0.0; 3], pts);
    let walls = walls_through(&cloud, &region_of(min, max, 0.3), &WallParams::default());
    assert_eq!(walls.len(), 2, "{walls:?}");
}

#[test]
fn no_wall_in_a_machine_or_a_taller_neighbour() {
    let mut rng = Rng::new(5);
    let mut pts = hall(&mut rng, false);
    // The machine, drawn too low (its top 0.3 m above the box), and a taller
    // neighbour 0.3 m away whose faces' lines cross the machine's box.
    let (min, max) = ([5.0, 5.0, 0.0], [7.0, 6.0, 1.8]);
    box_faces(&mut rng, min, max, 30_000, &mut pts);
    box_faces(&mut rng, [7.3, 5.2, 0.0], [9.0, 7.5, 3.5], 30_000, &mut pts);
    let cloud = PointCloud::from_points([0.0; 3], pts);
    let low = Aabb::from_corners([4.8, 4.8, 0.0], [7.2, 6.2, 1.5]);
    assert!(walls_through(&cloud, &low, &WallParams::default()).is_empty());
    let drawn = region_of(min, max, 0.25);
    assert!(walls_through(&cloud, &drawn, &WallParams::default()).is_empty());
}
