//! Pipework against a built hall: pumps whose risers join a pipe along the
//! ceiling or rise into it, a tray hung from the ceiling, and the tall
//! facilities that must keep their upper parts (a rack's shelves on its
//! uprights, a robot's raised arm, a conveyor on legs).

use super::tests::{box_points, hall};
use super::*;
use scan2twin_geom::rng::Rng;

type Box3 = ([f64; 3], [f64; 3]);

/// Points on a box's visible faces, about `per_m2` of them per square metre.
fn solid(rng: &mut Rng, (min, max): Box3, per_m2: f64, out: &mut Vec<[f32; 3]>) {
    let [dx, dy, dz] = [0, 1, 2].map(|k| max[k] - min[k]);
    let area_m2 = dx * dy + 2.0 * dz * (dx + dy);
    box_points(rng, min, max, (area_m2 * per_m2).ceil() as usize, out);
}

/// Points on a round pipe of `radius_m` from `from` to `to`, which differ in
/// one coordinate only (a riser, or a pipe along x), about `per_m2` per m².
fn pipe(
    rng: &mut Rng,
    from: [f64; 3],
    to: [f64; 3],
    radius_m: f64,
    per_m2: f64,
    out: &mut Vec<[f32; 3]>,
) {
    let axis = (0..3).find(|&k| from[k] != to[k]).unwrap_or(2);
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let length_m = (to[axis] - from[axis]).abs();
    let n = (std::f64::consts::TAU * radius_m * length_m * per_m2).ceil() as usize;
    for _ in 0..n {
        let (t, a) = (rng.uniform(), rng.range(0.0, std::f64::consts::TAU));
        let mut p = from;
        p[axis] += t * (to[axis] - from[axis]);
        p[u] += radius_m * a.cos();
        p[v] += radius_m * a.sin();
        out.push([
            p[0] as f32,
            p[1] as f32,
            (p[2] + 0.002 * rng.gaussian()) as f32,
        ]);
    }
}

/// The segmentation settings of a piped plant: the pipework step on.
fn piped() -> SegmentParams {
    SegmentParams {
        overhead_from_m: 2.0,
        ..SegmentParams::default()
    }
}

/// The region whose box holds (x, y) at floor level, if any.
fn region_at(seg: &Segmentation, x: f64, y: f64) -> Vec<&Region> {
    seg.regions
        .iter()
        .filter(|r| r.min[0] <= x && x <= r.max[0] && r.min[1] <= y && y <= r.max[1])
        .collect()
}

const PUMPS: [Box3; 3] = [
    ([3.0, 3.0, 0.0], [4.0, 3.6, 0.8]),
    ([6.0, 3.0, 0.0], [7.0, 3.6, 0.8]),
    ([9.0, 3.0, 0.0], [10.0, 3.6, 0.8]),
];

/// Three pumps, each with a riser; the first two risers join a pipe running
/// along the hall under the 6 m ceiling, the third rises into the ceiling.
fn piped_pumps(rng: &mut Rng, pts: &mut Vec<[f32; 3]>) {
    for (i, (min, max)) in PUMPS.iter().enumerate() {
        solid(rng, (*min, *max), 4000.0, pts);
        let (x, y) = ((min[0] + max[0]) / 2.0, (min[1] + max[1]) / 2.0);
        let top = if i == 2 { 6.0 } else { 5.4 };
        pipe(rng, [x, y, max[2]], [x, y, top], 0.07, 4000.0, pts);
    }
    // The pipe along the ceiling over the first two risers, on to the wall.
    pipe(rng, [1.0, 3.3, 5.5], [8.0, 3.3, 5.5], 0.1, 4000.0, pts);
}

#[test]
fn pumps_keep_their_own_regions_without_their_pipework() {
    let mut rng = Rng::new(11);
    let mut pts = hall(&mut rng, 0.0);
    piped_pumps(&mut rng, &mut pts);
    // A cable tray hung from the ceiling, resting on nothing seen.
    solid(
        &mut rng,
        ([2.0, 8.0, 3.0], [14.0, 8.4, 3.1]),
        4000.0,
        &mut pts,
    );
    let cloud = PointCloud::from_points([0.0; 3], pts);
    let seg = segment(&cloud, &piped());
    assert_eq!(seg.regions.len(), 3, "{:?}", seg.regions);
    for (min, max) in PUMPS {
        let at = region_at(&seg, (min[0] + max[0]) / 2.0, (min[1] + max[1]) / 2.0);
        assert_eq!(at.len(), 1, "pump at {min:?}: {at:?}");
        let r = at[0];
        assert!(r.max[2] < 1.2, "pump at {min:?} keeps its riser: {r:?}");
        assert!(r.max[0] - r.min[0] < 1.5, "pump at {min:?} is wider: {r:?}");
    }
    assert!(
        region_at(&seg, 12.0, 8.2).is_empty(),
        "the tray is a region"
    );
}

#[test]
fn tall_facilities_keep_their_upper_parts() {
    let mut rng = Rng::new(12);
    let mut pts = hall(&mut rng, 0.0);
    // A rack: four uprights, shelves at 1, 2 and 3 m.
    for (x, y) in [(3.0, 3.0), (5.9, 3.0), (3.0, 3.9), (5.9, 3.9)] {
        solid(
            &mut rng,
            ([x, y, 0.0], [x + 0.1, y + 0.1, 3.1]),
            4000.0,
            &mut pts,
        );
    }
    for z in [1.0, 2.0, 3.0] {
        solid(
            &mut rng,
            ([3.0, 3.0, z], [6.0, 4.0, z + 0.1]),
            4000.0,
            &mut pts,
        );
    }
    // A robot: a base with its arm raised to 2.4 m (the ceiling is at 6 m).
    solid(
        &mut rng,
        ([10.0, 3.0, 0.0], [10.7, 3.7, 0.5]),
        4000.0,
        &mut pts,
    );
    solid(
        &mut rng,
        ([10.25, 3.25, 0.5], [10.5, 3.5, 2.4]),
        4000.0,
        &mut pts,
    );
    // A conveyor: a belt on four legs.
    for (x, y) in [(13.0, 8.0), (15.9, 8.0), (13.0, 8.5), (15.9, 8.5)] {
        solid(
            &mut rng,
            ([x, y, 0.0], [x + 0.1, y + 0.1, 0.8]),
            4000.0,
            &mut pts,
        );
    }
    solid(
        &mut rng,
        ([13.0, 8.0, 0.8], [16.0, 8.6, 0.9]),
        4000.0,
        &mut pts,
    );
    let cloud = PointCloud::from_points([0.0; 3], pts);
    let seg = segment(&cloud, &piped());
    assert_eq!(seg.regions.len(), 3, "{:?}", seg.regions);
    for ((x, y), top_m) in [((4.5, 3.5), 3.1), ((10.35, 3.35), 2.4), ((14.5, 8.3), 0.9)] {
        let at = region_at(&seg, x, y);
        assert_eq!(at.len(), 1, "at ({x}, {y}): {at:?}");
        assert!(
            at[0].max[2] > top_m - 0.05,
            "at ({x}, {y}) cut: {:?}",
            at[0]
        );
    }
}

#[test]
fn zero_overhead_turns_the_step_off() {
    let mut rng = Rng::new(13);
    let mut pts = hall(&mut rng, 0.0);
    piped_pumps(&mut rng, &mut pts);
    let cloud = PointCloud::from_points([0.0; 3], pts);
    let params = SegmentParams {
        overhead_from_m: 0.0,
        ..SegmentParams::default()
    };
    let seg = segment(&cloud, &params);
    // Joined by their pipe, the first two pumps are one region up to it.
    let at = region_at(&seg, 3.5, 3.3);
    assert_eq!(at.len(), 1, "{:?}", seg.regions);
    assert!(at[0].max[2] > 5.0 && at[0].max[0] > 6.5, "{:?}", at[0]);
}
