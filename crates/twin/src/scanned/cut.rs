//! Cutting one machine's points out of a scan: the points inside its box (grown
//! by a margin, and reaching down to the floor when the box stands above it),
//! less the floor it stands on, stray returns and the parts of neighbours that
//! reach into the box.
//!
//! The floor is the lowest dense horizontal level in the box grown by
//! [`CutParams::floor_ring_m`] (from a little below the box's base to its top),
//! so that the floor around the machine decides it even where the machine
//! hides its own, and a box placed too low or too high still finds it;
//! points up to [`CutParams::floor_clearance_m`] above it go. What is left is
//! split into connected parts on a voxel grid ([`CutParams::link_m`]): the
//! largest part is the machine; another part stays when it is large enough
//! ([`CutParams::keep_share`] of the largest) and its centre lies inside the
//! box as given (a machine's separate pieces); everything else is a stray
//! (smaller than [`CutParams::stray_points`]) or a neighbour.

use std::collections::HashMap;

use scan2twin_engine::segment::clusters::Merges;
use scan2twin_engine::segment::planes::{best_plane, Orientation};
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::layout::Pose;

/// How a machine is cut out; defaults suit terrestrial scans of halls (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CutParams {
    /// The box is grown by this on every side before cutting. Default 0.05.
    pub margin_m: f64,
    /// The floor is searched within the box grown by this in x and y. Default 0.5.
    pub floor_ring_m: f64,
    /// ... from this far below the box's base up to its top. Default 0.5.
    pub floor_band_m: f64,
    /// Points up to this above the floor are floor. Default 0.02.
    pub floor_clearance_m: f64,
    /// Voxel of the connectivity grid: parts closer than this are one part. Default 0.05.
    pub link_m: f64,
    /// A part of fewer points is a stray. Default 30.
    pub stray_points: usize,
    /// A part this share of the largest, centred inside the box, is kept. Default 0.1.
    pub keep_share: f64,
    /// At least this many points must be left. Default 200.
    pub min_points: usize,
    /// The floor's height is first guessed on a histogram of the band's heights
    /// with bins of this (m) … Default 0.01.
    pub floor_bin_m: f64,
    /// … as the lowest bin holding at least this share of the densest one … Default 0.3.
    pub floor_level_share: f64,
    /// … then fitted as a plane to the points within this many bins of it, … Default 2.
    pub floor_window_bins: f64,
    /// … at most this many of them (evenly strided), … Default 20000.
    pub floor_max_points: usize,
    /// … tilted at most this (degrees), … Default 3.
    pub floor_max_tilt_deg: f64,
    /// … in this many plane hypotheses. Default 300.
    pub floor_plane_iterations: usize,
}

impl Default for CutParams {
    fn default() -> Self {
        CutParams {
            margin_m: 0.05,
            floor_ring_m: 0.5,
            floor_band_m: 0.5,
            floor_clearance_m: 0.02,
            link_m: 0.05,
            stray_points: 30,
            keep_share: 0.1,
            min_points: 200,
            floor_bin_m: 0.01,
            floor_level_share: 0.3,
            floor_window_bins: 2.0,
            floor_max_points: 20_000,
            floor_max_tilt_deg: 3.0,
            floor_plane_iterations: 300,
        }
    }
}

/// An upright box: `world_from_box` puts its frame's origin at the centre of its
/// base, `extent_m` its sides along the frame's x, y, z (a dummy's pose and size).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CutBox {
    pub world_from_box: Pose,
    pub extent_m: [f64; 3],
}

impl CutBox {
    /// The axis-aligned box between two corners (a region).
    pub fn between(min: [f64; 3], max: [f64; 3]) -> CutBox {
        let (lo, hi) = (
            [0, 1, 2].map(|k| min[k].min(max[k])),
            [0, 1, 2].map(|k| min[k].max(max[k])),
        );
        CutBox {
            world_from_box: Pose::from_xyz_yaw(
                [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, lo[2]],
                0.0,
            ),
            extent_m: [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]],
        }
    }
}

/// The machine's points and how they were found.
#[derive(Debug, Clone, PartialEq)]
pub struct Cut {
    /// The model frame in the world: the box's frame, lowered or raised to the floor.
    pub world_from_model: Pose,
    /// The machine's points in the model frame, metres.
    pub points: Vec<[f32; 3]>,
    /// Points inside the grown box.
    pub in_box: usize,
    /// Removed as floor, as strays, as neighbours.
    pub floor: usize,
    pub strays: usize,
    pub neighbours: usize,
    /// The floor's height above the box's base (m); `None` when none was found.
    pub floor_above_base_m: Option<f64>,
}

/// Why nothing could be cut out.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CutError {
    #[error("no scan points inside the box ({0:.2} × {1:.2} × {2:.2} m at {3:?})")]
    Empty(f64, f64, f64, [f64; 3]),
    #[error("only {left} points are left of {in_box} inside the box after removing the floor ({floor}), strays ({strays}) and neighbours ({neighbours}); at least {min} are needed")]
    TooFew {
        left: usize,
        in_box: usize,
        floor: usize,
        strays: usize,
        neighbours: usize,
        min: usize,
    },
}

/// Cuts the machine inside `cut_box` out of `cloud` (module doc).
pub fn cut(cloud: &PointCloud, cut_box: &CutBox, params: &CutParams) -> Result<Cut, CutError> {
    let [l, w, h] = cut_box.extent_m;
    let m = params.margin_m;
    let (inside, band) = box_points(cloud, cut_box, params);
    if inside.is_empty() {
        return Err(CutError::Empty(
            l,
            w,
            h,
            cut_box.world_from_box.translation(),
        ));
    }
    let floor_z = floor_height(&band, params);
    let above: Vec<[f64; 3]> = match floor_z {
        Some(z) => inside
            .iter()
            .copied()
            .filter(|p| p[2] > z + params.floor_clearance_m)
            .collect(),
        None => inside.iter().copied().filter(|p| p[2] >= -m).collect(),
    };
    // What lies below the box as given only counts as floor when it was taken as floor.
    let inside_n = inside
        .iter()
        .filter(|p| p[2] >= -m || floor_z.is_some())
        .count();
    let floor = inside_n - above.len();
    let sorted = sort_parts(&above, [l / 2.0, w / 2.0], params);
    let base = floor_z.unwrap_or(0.0);
    let points: Vec<[f32; 3]> = sorted
        .kept
        .iter()
        .map(|&i| {
            let p = above[i];
            [p[0] as f32, p[1] as f32, (p[2] - base) as f32]
        })
        .collect();
    if points.len() < params.min_points {
        return Err(CutError::TooFew {
            left: points.len(),
            in_box: inside_n,
            floor,
            strays: sorted.strays,
            neighbours: sorted.neighbours,
            min: params.min_points,
        });
    }
    Ok(Cut {
        world_from_model: cut_box
            .world_from_box
            .compose(&Pose::from_xyz_yaw([0.0, 0.0, base], 0.0)),
        points,
        in_box: inside_n,
        floor,
        strays: sorted.strays,
        neighbours: sorted.neighbours,
        floor_above_base_m: floor_z,
    })
}

/// The scan's points in the box frame: those inside the grown box (reaching
/// down to the floor band), and the band the floor is searched in (the box
/// and the ring around it, from below its base to its top).
fn box_points(
    cloud: &PointCloud,
    cut_box: &CutBox,
    params: &CutParams,
) -> (Vec<[f64; 3]>, Vec<[f32; 3]>) {
    let box_from_world = cut_box.world_from_box.inverse();
    let [l, w, h] = cut_box.extent_m;
    let (hx, hy) = (l / 2.0, w / 2.0);
    let (m, ring) = (params.margin_m, params.margin_m.max(params.floor_ring_m));
    let mut inside: Vec<[f64; 3]> = Vec::new();
    let mut band: Vec<[f32; 3]> = Vec::new();
    for i in 0..cloud.len() {
        let p = box_from_world.apply(cloud.world(i));
        if p[0].abs() <= hx + ring
            && p[1].abs() <= hy + ring
            && p[2] >= -params.floor_band_m
            && p[2] <= h + m
        {
            band.push(p.map(|v| v as f32));
        }
        // Down to the floor band: a box placed too high (a look-alike's) still
        // reaches the floor found below it.
        if p[0].abs() <= hx + m
            && p[1].abs() <= hy + m
            && p[2] >= -params.floor_band_m.max(m)
            && p[2] <= h + m
        {
            inside.push(p);
        }
    }
    (inside, band)
}

/// The connected parts of what stands above the floor, sorted out.
struct SortedParts {
    /// Indices of the machine's points, ascending.
    kept: Vec<usize>,
    /// Points of the parts dropped as strays, and as neighbours.
    strays: usize,
    neighbours: usize,
}

/// The largest part of `above` is the machine; another part stays when large
/// enough and centred inside the box's half sides `half_m` (module doc).
fn sort_parts(above: &[[f64; 3]], half_m: [f64; 2], params: &CutParams) -> SortedParts {
    let [hx, hy] = half_m;
    let parts = connected_parts(above, params.link_m);
    let largest = parts.iter().map(Vec::len).max().unwrap_or(0);
    let (mut kept, mut strays, mut neighbours) = (Vec::new(), 0, 0);
    for part in &parts {
        let n = part.len();
        let centre = mean(part.iter().map(|&i| above[i]));
        let centred_inside = centre[0].abs() <= hx && centre[1].abs() <= hy;
        if n == largest && kept.is_empty()
            || (n as f64 >= params.keep_share * largest as f64
                && n >= params.stray_points
                && centred_inside)
        {
            kept.extend(part.iter().copied());
        } else if n < params.stray_points {
            strays += n;
        } else {
            neighbours += n;
        }
    }
    kept.sort_unstable();
    SortedParts {
        kept,
        strays,
        neighbours,
    }
}

/// The floor's height in the box frame: the lowest height at which the band
/// (the box and the ring around it) holds a large share of its points — the
/// floor around a machine is the densest level, and lower than a pallet's or a
/// table's top — refined as the horizontal plane through the points there.
/// `None` when no level stands out (nothing to stand on was scanned).
fn floor_height(band: &[[f32; 3]], params: &CutParams) -> Option<f64> {
    if band.len() < params.min_points {
        return None;
    }
    let bin_m = params.floor_bin_m;
    let lo = band
        .iter()
        .map(|p| f64::from(p[2]))
        .fold(f64::INFINITY, f64::min);
    let mut bins: Vec<usize> = Vec::new();
    for p in band {
        let b = ((f64::from(p[2]) - lo) / bin_m) as usize;
        if b >= bins.len() {
            bins.resize(b + 1, 0);
        }
        bins[b] += 1;
    }
    let most = bins.iter().copied().max().unwrap_or(0);
    let level = bins
        .iter()
        .position(|&n| n as f64 >= params.floor_level_share * most as f64)?;
    let z = lo + (level as f64 + 0.5) * bin_m;
    tracing::debug!(
        band = band.len(),
        lowest_m = lo,
        densest = most,
        floor_guess_m = z,
        "floor level"
    );
    let near: Vec<usize> = (0..band.len())
        .filter(|&i| (f64::from(band[i][2]) - z).abs() <= params.floor_window_bins * bin_m)
        .collect();
    let step = (near.len() / params.floor_max_points.max(1)).max(1);
    let sample: Vec<usize> = near.iter().step_by(step).copied().collect();
    let plane = best_plane(
        band,
        &sample,
        Orientation::Horizontal {
            max_tilt_deg: params.floor_max_tilt_deg,
        },
        // Inliers within half the clearance; at least half the sample on the plane.
        params.floor_clearance_m / 2.0,
        params.floor_plane_iterations,
        sample.len() / 2,
        0x5ca7,
    )?;
    Some(plane.z_at(0.0, 0.0))
}

/// Groups of point indices connected through occupied voxels of `link_m`
/// (26-neighbourhood), largest first; ties in first-point order.
fn connected_parts(points: &[[f64; 3]], link_m: f64) -> Vec<Vec<usize>> {
    let key = |p: &[f64; 3]| p.map(|v| (v / link_m).floor() as i64);
    let mut cells: HashMap<[i64; 3], u32> = HashMap::new();
    let mut cell_of = Vec::with_capacity(points.len());
    for p in points {
        let next = cells.len() as u32;
        cell_of.push(*cells.entry(key(p)).or_insert(next));
    }
    let mut merges = Merges::new(cells.len() as u32);
    for (c, &id) in &cells {
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(&other) = cells.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                        merges.union(id, other);
                    }
                }
            }
        }
    }
    let mut groups: HashMap<u32, Vec<usize>> = HashMap::new();
    for (i, &c) in cell_of.iter().enumerate() {
        groups.entry(merges.find(c)).or_default().push(i);
    }
    let mut parts: Vec<Vec<usize>> = groups.into_values().collect();
    parts.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
    parts
}

fn mean(points: impl Iterator<Item = [f64; 3]>) -> [f64; 3] {
    let (mut s, mut n) = ([0.0f64; 3], 0.0f64);
    for p in points {
        for k in 0..3 {
            s[k] += p[k];
        }
        n += 1.0;
    }
    s.map(|v| v / n.max(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 1 × 1 m floor patch at z = 0, a 0.4 m cube on it at the centre, a
    /// neighbour's corner reaching into the box and one stray point.
    fn scene() -> PointCloud {
        let mut pts = Vec::new();
        for i in 0..60 {
            for j in 0..60 {
                pts.push([i as f32 * 0.02 - 0.6, j as f32 * 0.02 - 0.6, 0.0]);
            }
        }
        for i in 0..20 {
            for j in 0..20 {
                let (a, b) = (i as f32 * 0.02 - 0.2, j as f32 * 0.02 + 0.03);
                pts.push([a, -0.2, b]);
                pts.push([0.2, a, b]);
                pts.push([a, b - 0.21, 0.43]);
            }
        }
        for i in 0..10 {
            for j in 0..10 {
                pts.push([0.5, -0.5 + i as f32 * 0.01, 0.05 + j as f32 * 0.02]);
            }
        }
        pts.push([-0.3, 0.3, 0.7]);
        PointCloud::from_points([10.0, 20.0, 1.0], pts)
    }

    #[test]
    fn keeps_the_machine_and_drops_floor_neighbour_and_stray() {
        let cloud = scene();
        let b = CutBox::between([9.45, 19.45, 0.99], [10.55, 20.55, 1.9]);
        let cut = cut(&cloud, &b, &CutParams::default()).unwrap();
        assert_eq!(cut.points.len(), 3 * 400, "{cut:?}");
        assert_eq!(cut.neighbours, 100);
        assert_eq!(cut.strays, 1);
        assert!(cut.floor >= 3000);
        // The model frame stands on the floor at the box's centre.
        let t = cut.world_from_model.translation();
        assert!((t[2] - 1.0).abs() < 1e-3, "{t:?}");
        assert!(cut.points.iter().all(|p| p[2] > 0.0));
    }

    #[test]
    fn an_empty_box_is_an_error() {
        let b = CutBox::between([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]);
        assert!(matches!(
            cut(&scene(), &b, &CutParams::default()),
            Err(CutError::Empty(..))
        ));
    }
}
