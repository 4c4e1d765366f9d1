//! What to draw, as plain numbers: thinned and coloured scan points, oriented
//! boxes of facilities, the pieces of each change. No Rerun types here, so the
//! geometry is testable on its own and [`super::log`] only translates.
//!
//! Everything is expressed in the viewer frame: world coordinates less
//! `viz_origin` (the first scan's cloud origin), so georeferenced scans keep
//! their precision in the viewer's `f32`.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use scan2twin_engine::segment::{Region, LABEL_CLUTTER, LABEL_STRUCTURE};
use scan2twin_geom::layout::{Layout, Placement, Status};
use scan2twin_twin::ScanPoints;

/// RGBA.
pub type Rgba = [u8; 4];

pub const FLOOR: Rgba = [70, 70, 76, 255];
pub const STRUCTURE: Rgba = [150, 150, 156, 255];
pub const CLUTTER: Rgba = [105, 100, 95, 255];
pub const MOVED: Rgba = [250, 200, 30, 255];
pub const REMOVED: Rgba = [220, 60, 60, 110];
pub const ADDED: Rgba = [40, 230, 120, 255];
pub const REGION: Rgba = [90, 160, 250, 255];

/// Distinct, readable colours for facilities and segments (Tableau 10).
const PALETTE: [Rgba; 10] = [
    [78, 121, 167, 255],
    [242, 142, 43, 255],
    [225, 87, 89, 255],
    [118, 183, 178, 255],
    [89, 161, 79, 255],
    [237, 201, 72, 255],
    [176, 122, 161, 255],
    [255, 157, 167, 255],
    [156, 117, 95, 255],
    [186, 176, 172, 255],
];

/// A facility keeps its colour across rescans: it follows from its id.
pub fn facility_colour(id: &str) -> Rgba {
    // FNV-1a: stable across runs and platforms (std's hasher is not).
    let h = id.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x1000_0000_01b3)
    });
    PALETTE[(h % PALETTE.len() as u64) as usize]
}

pub fn status_colour(status: Status) -> Rgba {
    match status {
        Status::Placed => [70, 190, 100, 255],
        Status::Uncertain => [245, 165, 35, 255],
        Status::Dummy => [170, 110, 225, 255],
        Status::NotObserved => [140, 140, 150, 140],
        Status::Pending => [40, 170, 190, 200],
    }
}

pub fn status_name(status: Status) -> &'static str {
    match status {
        Status::Placed => "placed",
        Status::Uncertain => "uncertain",
        Status::Dummy => "dummy",
        Status::NotObserved => "not_observed",
        Status::Pending => "pending",
    }
}

/// The scan as logged: at most `max_points`, every k-th point.
#[derive(Debug, Default)]
pub struct ThinPoints {
    pub positions: Vec<[f32; 3]>,
    pub colours: Vec<Rgba>,
}

/// An oriented box in the viewer frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Obb {
    pub centre: [f32; 3],
    pub half_size: [f32; 3],
    /// x, y, z, w.
    pub quaternion: [f32; 4],
    /// The eight corners' footprint (four corners at the bottom), for the plan.
    pub footprint: [[f32; 2]; 4],
}

/// A model's box in its own frame (metres): the mesh's bounds, or for a dummy
/// (and a model whose mesh is missing) the contract's box: centred in x and y,
/// standing on z = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalBox {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl LocalBox {
    pub fn of_extent(extent_m: [f64; 3]) -> LocalBox {
        let [l, w, h] = extent_m;
        LocalBox {
            min: [-l / 2.0, -w / 2.0, 0.0],
            max: [l / 2.0, w / 2.0, h],
        }
    }
}

/// Shifts world coordinates into the viewer frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Frame {
    pub viz_origin: [f64; 3],
}

impl Frame {
    pub fn point(&self, p: [f64; 3]) -> [f32; 3] {
        [
            (p[0] - self.viz_origin[0]) as f32,
            (p[1] - self.viz_origin[1]) as f32,
            (p[2] - self.viz_origin[2]) as f32,
        ]
    }

    /// Rotation (row-major 3×3, column-major for Rerun's `Mat3x3` is done by the
    /// caller) and translation of a pose.
    pub fn pose(&self, rows: &[[f64; 4]; 4]) -> ([[f32; 3]; 3], [f32; 3]) {
        let r = std::array::from_fn(|i| std::array::from_fn(|j| rows[i][j] as f32));
        (r, self.point([rows[0][3], rows[1][3], rows[2][3]]))
    }

    /// The oriented box of `local` placed at `rows`.
    pub fn obb(&self, rows: &[[f64; 4]; 4], local: &LocalBox) -> Obb {
        let m = Matrix3::from_fn(|i, j| rows[i][j]);
        let rot = Rotation3::from_matrix(&m);
        let q = UnitQuaternion::from_rotation_matrix(&rot);
        let c_local = Vector3::from_fn(|i, _| (local.min[i] + local.max[i]) / 2.0);
        let c = rot * c_local + Vector3::new(rows[0][3], rows[1][3], rows[2][3]);
        let half = std::array::from_fn(|i| ((local.max[i] - local.min[i]) / 2.0).abs() as f32);
        let corner = |x: f64, y: f64| {
            let w = rot * Vector3::new(x, y, local.min[2])
                + Vector3::new(rows[0][3], rows[1][3], rows[2][3]);
            let p = self.point([w.x, w.y, w.z]);
            [p[0], p[1]]
        };
        let (a, b) = (local.min, local.max);
        Obb {
            centre: self.point([c.x, c.y, c.z]),
            half_size: half,
            quaternion: [q.i as f32, q.j as f32, q.k as f32, q.w as f32],
            footprint: [
                corner(a[0], a[1]),
                corner(b[0], a[1]),
                corner(b[0], b[1]),
                corner(a[0], b[1]),
            ],
        }
    }
}

/// Every `ceil(n / max_points)`-th point, coloured by segment (module doc).
///
/// With per-point labels (an automatically segmented first scan) a point takes
/// its region's facility colour; without (tracked scans, given regions) it
/// takes the colour of the facility box it lies in. The floor is dimmed either
/// way: from the segmentation's floor points, or the points within 5 cm of the
/// lowest facility base (the 2nd percentile of heights when there is none).
pub fn thin_points(
    scan: &ScanPoints,
    regions: &[Region],
    layout: &Layout,
    boxes: &[(String, Obb)],
    frame: &Frame,
    max_points: usize,
) -> ThinPoints {
    let cloud = &scan.cloud;
    let n = cloud.len();
    if n == 0 || max_points == 0 {
        return ThinPoints::default();
    }
    let stride = n.div_ceil(max_points).max(1);
    let shift = [
        (cloud.origin[0] - frame.viz_origin[0]) as f32,
        (cloud.origin[1] - frame.viz_origin[1]) as f32,
        (cloud.origin[2] - frame.viz_origin[2]) as f32,
    ];
    let positions: Vec<[f32; 3]> = (0..n)
        .step_by(stride)
        .map(|i| {
            let p = cloud.points[i];
            [p[0] + shift[0], p[1] + shift[1], p[2] + shift[2]]
        })
        .collect();
    let colours = match &scan.labels {
        Some(labels) if labels.len() == n => by_label(scan, labels, regions, layout, stride),
        _ => by_box(&positions, boxes),
    };
    let mut out = ThinPoints { positions, colours };
    if scan.floor.is_empty() {
        dim_floor_by_height(&mut out, boxes);
    }
    out
}

fn by_label(
    scan: &ScanPoints,
    labels: &[u32],
    regions: &[Region],
    layout: &Layout,
    stride: usize,
) -> Vec<Rgba> {
    let n = labels.len();
    let mut floor = vec![false; n];
    for &i in &scan.floor {
        if let Some(f) = floor.get_mut(i) {
            *f = true;
        }
    }
    let region_colour: Vec<Rgba> = regions
        .iter()
        .enumerate()
        .map(|(k, r)| {
            layout
                .placements
                .iter()
                .find(|p| p.region == r.id)
                .map_or(PALETTE[k % PALETTE.len()], |p| facility_colour(&p.facility))
        })
        .collect();
    (0..n)
        .step_by(stride)
        .map(|i| match labels[i] {
            _ if floor[i] => FLOOR,
            LABEL_STRUCTURE => STRUCTURE,
            LABEL_CLUTTER => CLUTTER,
            k => (k as usize)
                .checked_sub(1)
                .and_then(|r| region_colour.get(r))
                .copied()
                .unwrap_or(CLUTTER),
        })
        .collect()
}

/// The facility box (grown by 5 cm) each point lies in, else structure grey.
#[allow(clippy::type_complexity)] // one tuple per box, used right here
fn by_box(positions: &[[f32; 3]], boxes: &[(String, Obb)]) -> Vec<Rgba> {
    const GROW_M: f32 = 0.05;
    let tests: Vec<(UnitQuaternion<f32>, Vector3<f32>, [f32; 3], [f32; 3], Rgba)> = boxes
        .iter()
        .map(|(id, b)| {
            let [x, y, z, w] = b.quaternion;
            let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
            let r = b.half_size.iter().map(|h| h * h).sum::<f32>().sqrt() + GROW_M;
            let lo = std::array::from_fn(|i| b.centre[i] - r);
            let hi = std::array::from_fn(|i| b.centre[i] + r);
            (
                q.inverse(),
                Vector3::from(b.centre),
                lo,
                hi,
                facility_colour(id),
            )
        })
        .collect();
    let half: Vec<[f32; 3]> = boxes
        .iter()
        .map(|(_, b)| b.half_size.map(|h| h + GROW_M))
        .collect();
    positions
        .iter()
        .map(|p| {
            for ((q_inv, c, lo, hi, colour), h) in tests.iter().zip(&half) {
                if (0..3).any(|i| p[i] < lo[i] || p[i] > hi[i]) {
                    continue;
                }
                let l = q_inv * (Vector3::from(*p) - c);
                if l.x.abs() <= h[0] && l.y.abs() <= h[1] && l.z.abs() <= h[2] {
                    return *colour;
                }
            }
            STRUCTURE
        })
        .collect()
}

fn dim_floor_by_height(points: &mut ThinPoints, boxes: &[(String, Obb)]) {
    const FLOOR_BAND_M: f32 = 0.05;
    let base = boxes
        .iter()
        .map(|(_, b)| b.centre[2] - b.half_size[2])
        .min_by(f32::total_cmp)
        .or_else(|| {
            let mut z: Vec<f32> = points.positions.iter().map(|p| p[2]).collect();
            let k = z.len() / 50;
            z.select_nth_unstable_by(k, f32::total_cmp);
            z.get(k).copied()
        });
    let Some(base) = base else { return };
    for (p, c) in points.positions.iter().zip(points.colours.iter_mut()) {
        if (p[2] - base).abs() <= FLOOR_BAND_M {
            *c = FLOOR;
        }
    }
}

/// How far above the tallest facility box structure counts as ceiling (m).
const CEILING_MARGIN_M: f32 = 0.3;

/// Splits off the ceiling: the structure points (grey) higher than
/// [`CEILING_MARGIN_M`] above the tallest facility box — the ceiling and the
/// walls' upper part, which hide the machines in a view from above. Without
/// facilities nothing is split off. Returns (the rest, the ceiling).
pub fn split_ceiling(points: ThinPoints, boxes: &[(String, Obb)]) -> (ThinPoints, ThinPoints) {
    let top = boxes
        .iter()
        .map(|(_, b)| b.centre[2] + b.half_size[2])
        .max_by(f32::total_cmp);
    let Some(top) = top else {
        return (points, ThinPoints::default());
    };
    let from_m = top + CEILING_MARGIN_M;
    let (mut rest, mut ceiling) = (ThinPoints::default(), ThinPoints::default());
    for (p, c) in points.positions.into_iter().zip(points.colours) {
        let to = if c == STRUCTURE && p[2] > from_m {
            &mut ceiling
        } else {
            &mut rest
        };
        to.positions.push(p);
        to.colours.push(c);
    }
    (rest, ceiling)
}

/// A change's moved-arrow: from the old position to the new one.
pub fn arrow(frame: &Frame, before: &[[f64; 4]; 4], after: &[[f64; 4]; 4]) -> ([f32; 3], [f32; 3]) {
    let a = frame.point([before[0][3], before[1][3], before[2][3]]);
    let b = frame.point([after[0][3], after[1][3], after[2][3]]);
    (a, [b[0] - a[0], b[1] - a[1], b[2] - a[2]])
}

/// "F-0001 conveyor_belt" (with a person's name when one was given).
pub fn facility_label(p: &Placement) -> String {
    match &p.name {
        Some(name) => format!("{} {} ({name})", p.facility, p.model),
        None => format!("{} {}", p.facility, p.model),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scan2twin_geom::cloud::PointCloud;
    use scan2twin_geom::layout::Pose;

    #[test]
    fn thinning_keeps_the_budget_and_colours_points_by_the_box_they_are_in() {
        let pts: Vec<[f32; 3]> = (0..1000).map(|i| [i as f32 * 0.01, 0.0, 0.5]).collect();
        let scan = ScanPoints {
            cloud: PointCloud::from_points([100.0, 0.0, 0.0], pts),
            ..Default::default()
        };
        let frame = Frame {
            viz_origin: [100.0, 0.0, 0.0],
        };
        let pose = Pose::from_xyz_yaw([102.0, 0.0, 0.0], 90.0);
        let local = LocalBox::of_extent([1.0, 1.0, 1.0]);
        let boxes = vec![("F-0001".to_string(), frame.obb(&pose.to_rows(), &local))];
        let thin = thin_points(&scan, &[], &Layout::default(), &boxes, &frame, 100);
        assert_eq!(thin.positions.len(), 100);
        assert!((thin.positions[1][0] - 0.1).abs() < 1e-6 && thin.positions[1][2] == 0.5);
        let inside = thin
            .positions
            .iter()
            .zip(&thin.colours)
            .filter(|(_, c)| **c == facility_colour("F-0001"));
        assert!(inside.clone().all(|(p, _)| (1.45..=2.55).contains(&p[0])));
        assert_eq!(inside.count(), 11);
        let obb = &boxes[0].1;
        assert!((obb.centre[0] - 2.0).abs() < 1e-6 && (obb.centre[2] - 0.5).abs() < 1e-6);
        assert!(
            (obb.quaternion[2] - (0.5f32).sqrt()).abs() < 1e-6,
            "{:?}",
            obb.quaternion
        );
    }

    #[test]
    fn the_ceiling_is_the_structure_above_the_tallest_box() {
        let frame = Frame::default();
        let local = LocalBox::of_extent([1.0, 1.0, 2.0]);
        let pose = Pose::from_xyz_yaw([0.0, 0.0, 0.0], 0.0);
        let boxes = vec![("F-0001".to_string(), frame.obb(&pose.to_rows(), &local))];
        let points = ThinPoints {
            positions: vec![
                [5.0, 0.0, 4.0],
                [0.0, 0.0, 4.0],
                [5.0, 0.0, 1.0],
                [5.0, 0.0, 2.2],
            ],
            colours: vec![STRUCTURE, CLUTTER, STRUCTURE, STRUCTURE],
        };
        let (rest, ceiling) = split_ceiling(points, &boxes);
        assert_eq!(ceiling.positions, vec![[5.0, 0.0, 4.0]]);
        assert_eq!(rest.positions.len(), 3);
        let none = split_ceiling(rest, &[]).1;
        assert!(none.positions.is_empty());
    }

    #[test]
    fn an_empty_scan_gives_no_points() {
        let thin = thin_points(
            &ScanPoints::default(),
            &[],
            &Layout::default(),
            &[],
            &Frame::default(),
            10,
        );
        assert!(thin.positions.is_empty());
    }
}
