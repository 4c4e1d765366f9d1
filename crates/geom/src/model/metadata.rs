//! Model metadata as the library filter sees it: pure geometry, no database.
//!
//! - `length_m ≥ width_m` are the sides of the upright **minimum-area footprint
//!   rectangle**: the convex hull of every vertex projected onto the xy plane,
//!   then rotating calipers over the hull edges (the optimal rectangle has one
//!   side on a hull edge, Freeman & Shapira 1975). So a model turned about z in
//!   its file gets the same length and width; `footprint_yaw_deg` says how the
//!   rectangle's length side is turned from +x, in (−90°, 90°].
//! - `height_m` is the z extent; `box_volume_m3 = length·width·height`.
//! - `mesh_volume_m3` is the enclosed volume by the divergence theorem, only for
//!   a closed, consistently oriented mesh (after welding equal vertices every
//!   directed edge appears once and its reverse once); otherwise `None`.
//! - Point-cloud models have neither mesh volume nor surface area.

use crate::cloud::Aabb;
pub use crate::footprint::{convex_hull, min_area_footprint, Footprint};
use crate::mesh::{Mesh, ModelShape};
use std::collections::HashMap;

/// Everything the catalogue stores about a model's geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelMetrics {
    pub triangles: u64,
    /// Vertices of a mesh, points of a point-cloud model.
    pub points: u64,
    pub length_m: f64,
    pub width_m: f64,
    pub height_m: f64,
    pub box_volume_m3: f64,
    pub mesh_volume_m3: Option<f64>,
    pub surface_area_m2: Option<f64>,
    pub footprint_yaw_deg: f64,
    pub bounds: Aabb,
}

/// Why a shape has no metrics.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MetricsError {
    Empty,
    NonFinite,
}

impl std::fmt::Display for MetricsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MetricsError::Empty => f.write_str("model has no vertices or points"),
            MetricsError::NonFinite => {
                f.write_str("model has a non-finite (NaN or infinite) coordinate")
            }
        }
    }
}

/// Computes the catalogue metadata of a model shape.
pub fn metrics(shape: &ModelShape) -> Result<ModelMetrics, MetricsError> {
    let (points, triangles, mesh) = match shape {
        ModelShape::Mesh(m) => (&m.vertices, m.triangles.len() as u64, Some(m)),
        ModelShape::Points(c) => (&c.points, 0, None),
    };
    if points.is_empty() {
        return Err(MetricsError::Empty);
    }
    if points.iter().any(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(MetricsError::NonFinite);
    }
    let mut bounds = Aabb::of_points(points).ok_or(MetricsError::Empty)?;
    if let ModelShape::Points(c) = shape {
        bounds = bounds.translated(c.origin);
    }
    let xy: Vec<[f64; 2]> = points.iter().map(|p| [p[0] as f64, p[1] as f64]).collect();
    let footprint = min_area_footprint(&xy);
    let height_m = bounds.extent()[2];
    Ok(ModelMetrics {
        triangles,
        points: points.len() as u64,
        length_m: footprint.length_m,
        width_m: footprint.width_m,
        height_m,
        box_volume_m3: footprint.length_m * footprint.width_m * height_m,
        mesh_volume_m3: mesh.and_then(closed_volume),
        surface_area_m2: mesh.map(surface_area),
        footprint_yaw_deg: footprint.yaw_deg,
        bounds,
    })
}

/// Sum of triangle areas, m².
pub fn surface_area(mesh: &Mesh) -> f64 {
    mesh.triangles.iter().map(|t| triangle_area(mesh, t)).sum()
}

fn vertex(mesh: &Mesh, i: u32) -> [f64; 3] {
    mesh.vertices[i as usize].map(f64::from)
}

fn triangle_area(mesh: &Mesh, t: &[u32; 3]) -> f64 {
    let (a, b, c) = (vertex(mesh, t[0]), vertex(mesh, t[1]), vertex(mesh, t[2]));
    let n = cross(sub(b, a), sub(c, a));
    0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
}

pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Welds bit-equal vertices (−0 = +0): the welded vertices, and each triangle's
/// welded indices, dropping triangles that collapse to an edge or a point.
fn weld(mesh: &Mesh) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let key = |p: [f32; 3]| p.map(|c| if c == 0.0 { 0u32 } else { c.to_bits() });
    let mut ids: HashMap<[u32; 3], u32> = HashMap::with_capacity(mesh.vertices.len());
    let mut welded = Vec::new();
    let remap: Vec<u32> = mesh
        .vertices
        .iter()
        .map(|&p| {
            *ids.entry(key(p)).or_insert_with(|| {
                welded.push(p);
                welded.len() as u32 - 1
            })
        })
        .collect();
    let tris = mesh
        .triangles
        .iter()
        .map(|t| t.map(|i| remap[i as usize]))
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .collect();
    (welded, tris)
}

/// Whether the mesh is closed and consistently oriented after welding: every
/// directed edge occurs exactly once and its reverse exactly once.
pub fn is_closed(mesh: &Mesh) -> bool {
    closed_welded(&weld(mesh).1)
}

fn closed_welded(tris: &[[u32; 3]]) -> bool {
    if tris.is_empty() {
        return false;
    }
    let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(3 * tris.len());
    for t in tris {
        for k in 0..3 {
            let e = (t[k], t[(k + 1) % 3]);
            let count = directed.entry(e).or_insert(0);
            *count += 1;
            if *count > 1 {
                return false;
            }
        }
    }
    directed
        .keys()
        .all(|&(a, b)| directed.contains_key(&(b, a)))
}

/// Enclosed volume of a closed, consistently oriented mesh (m³); `None` when open.
/// Divergence theorem: the sum of signed tetrahedra from a reference point to
/// each triangle; the reference is the bounds centre to keep digits.
pub fn closed_volume(mesh: &Mesh) -> Option<f64> {
    let (verts, tris) = weld(mesh);
    if !closed_welded(&tris) {
        return None;
    }
    let o = mesh.bounds()?.center();
    let at = |i: u32| sub(verts[i as usize].map(f64::from), o);
    let six_v: f64 = tris
        .iter()
        .map(|t| {
            let (a, b, c) = (at(t[0]), at(t[1]), at(t[2]));
            let n = cross(b, c);
            a[0] * n[0] + a[1] * n[1] + a[2] * n[2]
        })
        .sum();
    // Inward-facing meshes give a negative sum; the volume is the same.
    Some(six_v.abs() / 6.0)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::cloud::PointCloud;
    use crate::rng::Rng;

    /// An axis-aligned closed box mesh, outward triangles, 8 shared vertices.
    use crate::mesh::primitives::corner_box as box_mesh;

    /// The same box with every triangle on its own vertices (as STL stores it).
    fn unwelded(mesh: &Mesh) -> Mesh {
        let mut out = Mesh::default();
        for t in &mesh.triangles {
            let base = out.vertices.len() as u32;
            out.vertices
                .extend(t.iter().map(|&i| mesh.vertices[i as usize]));
            out.triangles.push([base, base + 1, base + 2]);
        }
        out
    }

    fn rotated_z(mesh: &Mesh, deg: f64, shift: [f64; 3]) -> Mesh {
        let (s, c) = deg.to_radians().sin_cos();
        let mut m = mesh.clone();
        m.map_vertices(|p| {
            [
                c * p[0] - s * p[1] + shift[0],
                s * p[0] + c * p[1] + shift[1],
                p[2] + shift[2],
            ]
        });
        m
    }

    #[test]
    fn unit_cube_has_volume_one_and_area_six() {
        let cube = box_mesh([1.0, 1.0, 1.0]);
        let m = metrics(&ModelShape::Mesh(cube.clone())).unwrap();
        assert!((m.mesh_volume_m3.unwrap() - 1.0).abs() < 1e-9);
        assert!((m.surface_area_m2.unwrap() - 6.0).abs() < 1e-9);
        assert_eq!(m.triangles, 12);
        assert_eq!(m.points, 8);
        // Welding makes an STL-style triangle soup count as closed too.
        assert!((closed_volume(&unwelded(&cube)).unwrap() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn inverted_cube_still_has_positive_volume() {
        let mut cube = box_mesh([2.0, 1.0, 1.0]);
        for t in &mut cube.triangles {
            t.swap(1, 2);
        }
        assert!((closed_volume(&cube).unwrap() - 2.0).abs() < 1e-9);
    }

    #[test]
    fn open_or_inconsistent_mesh_has_no_volume() {
        let mut open = box_mesh([1.0, 1.0, 1.0]);
        open.triangles.pop();
        assert_eq!(closed_volume(&open), None);
        let m = metrics(&ModelShape::Mesh(open)).unwrap();
        assert_eq!(m.mesh_volume_m3, None);
        assert!((m.surface_area_m2.unwrap() - 5.5).abs() < 1e-9);

        let mut flipped_one = box_mesh([1.0, 1.0, 1.0]);
        flipped_one.triangles[0].swap(1, 2);
        assert!(!is_closed(&flipped_one));
    }

    #[test]
    fn box_rotated_30_deg_about_z_keeps_length_and_width() {
        let b = box_mesh([4.0, 1.5, 2.0]);
        let straight = metrics(&ModelShape::Mesh(b.clone())).unwrap();
        let turned = metrics(&ModelShape::Mesh(rotated_z(&b, 30.0, [100.0, -50.0, 3.0]))).unwrap();
        for m in [&straight, &turned] {
            assert!((m.length_m - 4.0).abs() < 1e-5, "length {}", m.length_m);
            assert!((m.width_m - 1.5).abs() < 1e-5, "width {}", m.width_m);
            assert!((m.height_m - 2.0).abs() < 1e-6);
            assert!((m.box_volume_m3 - 12.0).abs() < 1e-4);
        }
        assert_eq!(straight.footprint_yaw_deg, 0.0);
        assert!(
            (turned.footprint_yaw_deg - 30.0).abs() < 1e-3,
            "yaw {}",
            turned.footprint_yaw_deg
        );
        // The axis-aligned box of the turned model is larger: the footprint is not the AABB.
        let e = turned.bounds.extent();
        assert!(e[0] > 4.0 && e[1] > 1.5);
        assert!((turned.mesh_volume_m3.unwrap() - 12.0).abs() < 1e-3);
    }

    #[test]
    fn yaw_is_reported_for_the_length_side() {
        let b = box_mesh([1.0, 3.0, 1.0]); // long along y
        let m = metrics(&ModelShape::Mesh(b.clone())).unwrap();
        assert_eq!(m.footprint_yaw_deg, 90.0);
        let m = metrics(&ModelShape::Mesh(rotated_z(&b, -20.0, [0.0; 3]))).unwrap();
        assert!(
            (m.footprint_yaw_deg - 70.0).abs() < 1e-3,
            "yaw {}",
            m.footprint_yaw_deg
        );
    }

    fn brute_force_area(points: &[[f64; 2]]) -> f64 {
        let hull = convex_hull(points);
        let mut best = f64::INFINITY;
        for i in 0..hull.len() {
            let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            let u = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
            let v = [-u[1], u[0]];
            let (mut lo_u, mut hi_u, mut lo_v, mut hi_v) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for p in &hull {
                let (pu, pv) = (p[0] * u[0] + p[1] * u[1], p[0] * v[0] + p[1] * v[1]);
                lo_u = lo_u.min(pu);
                hi_u = hi_u.max(pu);
                lo_v = lo_v.min(pv);
                hi_v = hi_v.max(pv);
            }
            best = best.min((hi_u - lo_u) * (hi_v - lo_v));
        }
        best
    }

    #[test]
    fn calipers_match_brute_force_on_random_sets() {
        let mut rng = Rng::new(42);
        for trial in 0..300 {
            let n = 3 + rng.below(60);
            let (sx, sy) = (rng.range(0.1, 5.0), rng.range(0.1, 5.0));
            let pts: Vec<[f64; 2]> = (0..n)
                .map(|_| [rng.range(-sx, sx), rng.range(-sy, sy)])
                .collect();
            let f = min_area_footprint(&pts);
            let expected = brute_force_area(&pts);
            let got = f.length_m * f.width_m;
            assert!(
                (got - expected).abs() <= 1e-9 * expected.max(1e-12),
                "trial {trial}: {got} vs {expected}"
            );
            assert!(f.length_m >= f.width_m);
            assert!(f.yaw_deg > -90.0 && f.yaw_deg <= 90.0);
        }
    }

    #[test]
    fn degenerate_footprints_do_not_panic() {
        assert_eq!(min_area_footprint(&[]).length_m, 0.0);
        assert_eq!(min_area_footprint(&[[1.0, 1.0]; 5]).length_m, 0.0);
        let line = min_area_footprint(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]);
        assert!((line.length_m - 8f64.sqrt()).abs() < 1e-12);
        assert_eq!(line.width_m, 0.0);
        assert!((line.yaw_deg - 45.0).abs() < 1e-9);
        assert_eq!(
            metrics(&ModelShape::Mesh(Mesh::default())),
            Err(MetricsError::Empty)
        );
    }

    #[test]
    fn point_models_have_no_volume_or_area() {
        let cloud = PointCloud::from_points(
            [10.0, 0.0, 0.0],
            vec![
                [0.0, 0.0, 0.0],
                [2.0, 1.0, 0.5],
                [2.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
        );
        let m = metrics(&ModelShape::Points(cloud)).unwrap();
        assert_eq!(m.mesh_volume_m3, None);
        assert_eq!(m.surface_area_m2, None);
        assert_eq!(m.triangles, 0);
        assert_eq!(m.points, 4);
        assert!((m.length_m - 2.0).abs() < 1e-9 && (m.width_m - 1.0).abs() < 1e-9);
        assert_eq!(m.bounds.min[0], 10.0);
        let nan = PointCloud::from_points([0.0; 3], vec![[f32::NAN, 0.0, 0.0]]);
        assert_eq!(
            metrics(&ModelShape::Points(nan)),
            Err(MetricsError::NonFinite)
        );
    }
}
