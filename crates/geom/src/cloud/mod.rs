//! The point cloud every reader produces and every later step consumes.
//!
//! Coordinates are split into an `f64` origin and `f32` offsets from it, so a
//! georeferenced scan (UTM, state plane in feet) keeps its millimetres: an `f32`
//! offset is exact to well under a millimetre within tens of kilometres of the
//! origin, while absolute UTM northings (~5·10⁶) would not fit an `f32`.
//! Filters (voxel grids, normals, crops) live in submodules of their own.

mod bounds;
pub mod filters;
pub mod kdtree;
pub mod noise;
pub mod normals;
pub mod range_images;
pub mod voxel;

pub use bounds::Aabb;

use std::ops::Range;

/// Where a scanner stood for one scan, and which points it produced.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorOrigin {
    /// Scanner position in world coordinates (the cloud's units, not offsets).
    pub position: [f64; 3],
    /// Pose of the scanner frame in world coordinates, row-major 4×4, when the file has one.
    pub world_from_sensor: Option<[[f64; 4]; 4]>,
    /// Indices into the cloud's points that this station produced.
    pub points: Range<usize>,
}

/// A point cloud: positions plus whichever per-point attributes the file had.
///
/// Invariant: every attribute vector that is `Some` has `points.len()` entries,
/// and every point is finite (readers drop NaN/inf points).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointCloud {
    /// World position of the local zero that `points` are offsets from.
    pub origin: [f64; 3],
    /// Point positions relative to `origin`.
    pub points: Vec<[f32; 3]>,
    /// Unit normals, if the file had them.
    pub normals: Option<Vec<[f32; 3]>>,
    /// 8-bit RGB colour, if the file had it.
    pub colors: Option<Vec<[u8; 3]>>,
    /// Intensity or reflectance as stored in the file (no rescaling).
    pub intensity: Option<Vec<f32>>,
    /// Scanner stations, when the file records where the scanner stood.
    pub sensor_origins: Vec<SensorOrigin>,
}

impl PointCloud {
    /// A cloud of bare positions, offsets from `origin`.
    pub fn from_points(origin: [f64; 3], points: Vec<[f32; 3]>) -> Self {
        PointCloud {
            origin,
            points,
            ..Default::default()
        }
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The world position of point `i` in full precision.
    pub fn world(&self, i: usize) -> [f64; 3] {
        let p = self.points[i];
        [
            self.origin[0] + p[0] as f64,
            self.origin[1] + p[1] as f64,
            self.origin[2] + p[2] as f64,
        ]
    }

    /// Axis-aligned bounds in world coordinates; `None` for an empty cloud.
    pub fn bounds(&self) -> Option<Aabb> {
        let local = Aabb::of_points(&self.points)?;
        Some(local.translated(self.origin))
    }

    /// Names of the attributes this cloud carries, in a fixed order.
    pub fn attribute_names(&self) -> Vec<&'static str> {
        let mut names = vec!["x", "y", "z"];
        if self.normals.is_some() {
            names.extend(["normal_x", "normal_y", "normal_z"]);
        }
        if self.colors.is_some() {
            names.extend(["red", "green", "blue"]);
        }
        if self.intensity.is_some() {
            names.push("intensity");
        }
        names
    }

    /// The first attribute (`normals`, `colors`, `intensity`) whose length is
    /// not the point count, with that length: a cloud the writers refuse.
    pub(crate) fn mismatched_attribute(&self) -> Option<(&'static str, usize)> {
        let n = self.points.len();
        [
            ("normals", self.normals.as_ref().map(Vec::len)),
            ("colors", self.colors.as_ref().map(Vec::len)),
            ("intensity", self.intensity.as_ref().map(Vec::len)),
        ]
        .into_iter()
        .find_map(|(name, len)| Some((name, len.filter(|&len| len != n)?)))
    }

    /// Appends `other`, re-expressing its offsets relative to this cloud's origin.
    /// Attributes present in only one of the two are dropped, so the invariant holds.
    pub fn append(&mut self, other: &PointCloud) {
        let base = self.points.len();
        if self.points.is_empty() && self.sensor_origins.is_empty() {
            self.origin = other.origin;
        }
        let shift = [
            (other.origin[0] - self.origin[0]) as f32,
            (other.origin[1] - self.origin[1]) as f32,
            (other.origin[2] - self.origin[2]) as f32,
        ];
        let was_empty = base == 0;
        self.points.extend(
            other
                .points
                .iter()
                .map(|p| [p[0] + shift[0], p[1] + shift[1], p[2] + shift[2]]),
        );
        merge_attr(&mut self.normals, &other.normals, was_empty);
        merge_attr(&mut self.colors, &other.colors, was_empty);
        merge_attr(&mut self.intensity, &other.intensity, was_empty);
        self.sensor_origins
            .extend(other.sensor_origins.iter().map(|s| SensorOrigin {
                points: s.points.start + base..s.points.end + base,
                ..s.clone()
            }));
    }
}

fn merge_attr<T: Clone>(mine: &mut Option<Vec<T>>, theirs: &Option<Vec<T>>, mine_was_empty: bool) {
    match (mine.as_mut(), theirs) {
        (Some(a), Some(b)) => a.extend_from_slice(b),
        (None, Some(b)) if mine_was_empty => *mine = Some(b.clone()),
        _ => *mine = None,
    }
}
