//! Real clouds for geometry tests: one read from tests/data, and a cloud
//! moved by a rigid transform.

use nalgebra::{Isometry3, Point3};
use scan2twin::cloud::PointCloud;

/// The cloud of a file under the data directory; panics naming the problem.
pub fn load(rel: &str) -> PointCloud {
    scan2twin::io::read_cloud(&super::data(rel))
        .unwrap_or_else(|e| panic!("{e}"))
        .cloud
}

/// `cloud`'s points moved by `pose` (same origin, no normals or stations).
pub fn transformed(cloud: &PointCloud, pose: &Isometry3<f64>) -> PointCloud {
    let points = cloud
        .points
        .iter()
        .map(|p| {
            let q = pose * Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            [q.x as f32, q.y as f32, q.z as f32]
        })
        .collect();
    PointCloud::from_points(cloud.origin, points)
}
