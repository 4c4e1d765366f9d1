//! The terrestrial laser scanner: spherical ray pattern per station, ray casting,
//! range noise, stray points, occlusion.
//!
//! This module owns turning a [`Scene`] into a [`SimScan`]. Models and columns go
//! into ONE parry [`TriMesh`] (its BVH makes each cast logarithmic in the triangle
//! count) that remembers which object every triangle belongs to. The hall shell is
//! cast analytically: seen from inside, a box's exit distance is exact and O(1), it
//! bounds every other cast (`max_time_of_impact`), and six hall-sized triangles in
//! the BVH would overlap every node and slow all rays down.
//!
//! Determinism: ray `i` of station `s` draws its noise from
//! `Rng::derive(seed, s · rays_per_station + i)`, and rows are assembled in ray
//! order, so the cloud is bitwise the same for any thread count.

use parry3d::math::Vector;
use parry3d::query::Ray;
use parry3d::shape::{CompositeShapeRef, TriMesh, TriMeshFlags};
use rayon::prelude::*;

use scan2twin_geom::cloud::{PointCloud, SensorOrigin};
use scan2twin_geom::mesh::Mesh;
use scan2twin_geom::rng::Rng;

use super::drift;
use super::pose;
use super::scene::{check_mesh, Scene, SceneError};
use super::shapes::box_mesh;

/// Label of points on the hall: floor, walls, ceiling, columns.
pub const LABEL_STRUCTURE: u32 = 0;
/// Label of stray points (dust, mixed pixels), which lie on no surface.
pub const LABEL_STRAY: u32 = u32::MAX;
/// Label of points on a transient (a person, a cart): scanned, no facility.
pub const LABEL_TRANSIENT: u32 = u32::MAX - 1;

/// Closer than this a scanner's receiver is blind; stray returns start here.
const STRAY_MIN_RANGE_M: f64 = 0.5;

#[derive(Debug, thiserror::Error)]
pub enum ScanError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error("cannot cast rays against the scene: {0}")]
    Mesh(String),
}

/// A simulated scan: the merged cloud and, per point, which object it hit.
#[derive(Debug, Clone, PartialEq)]
pub struct SimScan {
    /// Points grouped by station; `sensor_origins[s].points` is station `s`'s range.
    pub cloud: PointCloud,
    /// Per point: [`LABEL_STRUCTURE`], `k + 1` for `scene.objects[k]`,
    /// [`LABEL_TRANSIENT`] or [`LABEL_STRAY`].
    pub labels: Vec<u32>,
    /// Per station, the drifted map's error (`drift::station_errors`) the
    /// station's points and origin were written with; empty without drift.
    pub station_errors: Vec<pose::RowMajor4>,
}

impl SimScan {
    /// How many points landed on each scene object (index `k` = `scene.objects[k]`).
    pub fn points_per_object(&self, objects: usize) -> Vec<u64> {
        let mut counts = vec![0u64; objects];
        for &l in &self.labels {
            if l != LABEL_STRUCTURE && l != LABEL_STRAY && l != LABEL_TRANSIENT {
                if let Some(c) = counts.get_mut(l as usize - 1) {
                    *c += 1;
                }
            }
        }
        counts
    }
}

/// Where a ray first meets the scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    pub range_m: f64,
    pub label: u32,
}

/// The scene's geometry prepared for casting: reusable for many rays and stations.
pub struct Raycaster {
    /// Models and columns in world coordinates; `None` when the hall is empty.
    mesh: Option<TriMesh>,
    /// Label of each triangle of `mesh`.
    owner: Vec<u32>,
    hall_m: [f64; 3],
}

impl Raycaster {
    pub fn new(scene: &Scene) -> Result<Raycaster, ScanError> {
        let mut vertices: Vec<Vector> = Vec::new();
        let mut indices: Vec<[u32; 3]> = Vec::new();
        let mut owner: Vec<u32> = Vec::new();
        let mut add = |mesh: &Mesh, world_from_model: &pose::RowMajor4, label: u32| {
            let base = vertices.len() as u32;
            vertices.extend(mesh.vertices.iter().map(|v| {
                let w = pose::apply(world_from_model, v.map(f64::from));
                Vector::new(w[0] as f32, w[1] as f32, w[2] as f32)
            }));
            indices.extend(
                mesh.triangles
                    .iter()
                    .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
            );
            owner.extend(std::iter::repeat_n(label, mesh.triangles.len()));
        };
        let h = scene.hall.size_m;
        let half = 0.5 * scene.hall.column_size_m;
        for c in &scene.hall.columns {
            add(
                &box_mesh(
                    [c[0] - half, c[1] - half, 0.0],
                    [c[0] + half, c[1] + half, h[2]],
                ),
                &pose::IDENTITY,
                LABEL_STRUCTURE,
            );
        }
        for (k, o) in scene.objects.iter().enumerate() {
            // `Scene` fields are public, so a scene need not have come through
            // `Scene::resolve`: parry must never see a bad index or a NaN.
            check_mesh(&o.mesh)
                .map_err(|d| ScanError::Mesh(format!("object {k} ({}): {d}", o.model)))?;
            if let Some(problem) = pose::rigid_problem(&o.world_from_model) {
                return Err(ScanError::Mesh(format!(
                    "object {k} ({}): world_from_model {problem}",
                    o.model
                )));
            }
            add(o.scanned_mesh(), &o.world_from_model, k as u32 + 1);
        }
        for t in &scene.transients {
            check_mesh(&t.mesh).map_err(|d| ScanError::Mesh(format!("transient: {d}")))?;
            add(&t.mesh, &t.world_from_model, LABEL_TRANSIENT);
        }
        let mesh = if indices.is_empty() {
            None
        } else {
            // No cleaning flags: deleting or merging triangles would break `owner`'s indexing.
            Some(
                TriMesh::with_flags(vertices, indices, TriMeshFlags::empty())
                    .map_err(|e| ScanError::Mesh(format!("{e:?}")))?,
            )
        };
        Ok(Raycaster {
            mesh,
            owner,
            hall_m: h,
        })
    }

    /// Triangles in the BVH (models and columns; the hall shell is analytic).
    pub fn triangles(&self) -> usize {
        self.owner.len()
    }

    /// The first surface along `dir` (unit length) from `origin` (inside the hall)
    /// within `max_range_m`.
    pub fn cast(&self, origin: [f64; 3], dir: [f64; 3], max_range_m: f64) -> Option<Hit> {
        let shell = self.hall_exit_m(origin, dir);
        let limit = shell.min(max_range_m);
        if let Some(mesh) = &self.mesh {
            let ray = Ray::new(
                Vector::new(origin[0] as f32, origin[1] as f32, origin[2] as f32),
                Vector::new(dir[0] as f32, dir[1] as f32, dir[2] as f32),
            );
            // `solid`: a station is never inside a model, and a hollow cast would
            // only matter for rays that start inside one.
            if let Some((tri, t)) = CompositeShapeRef(mesh).cast_local_ray(&ray, limit as f32, true)
            {
                let label = self
                    .owner
                    .get(tri as usize)
                    .copied()
                    .unwrap_or(LABEL_STRUCTURE);
                return Some(Hit {
                    range_m: f64::from(t),
                    label,
                });
            }
        }
        (shell <= max_range_m).then_some(Hit {
            range_m: shell,
            label: LABEL_STRUCTURE,
        })
    }

    /// Distance from `origin` inside the hall box to where the ray leaves it.
    fn hall_exit_m(&self, o: [f64; 3], d: [f64; 3]) -> f64 {
        let mut t = f64::INFINITY;
        for k in 0..3 {
            if d[k] > 0.0 {
                t = t.min((self.hall_m[k] - o[k]) / d[k]);
            } else if d[k] < 0.0 {
                t = t.min(-o[k] / d[k]);
            }
        }
        t.max(0.0)
    }
}

/// One elevation row's output.
struct Row {
    points: Vec<[f32; 3]>,
    labels: Vec<u32>,
}

/// Scans `scene` from every station and merges the stations into one cloud.
pub fn simulate(scene: &Scene) -> Result<SimScan, ScanError> {
    let params = scene.scanner;
    params.check()?;
    let (n_az, n_el) = params.pattern();
    let _span = tracing::info_span!(
        "simulate",
        stations = scene.stations.len(),
        rays_per_station = params.rays_per_station()
    )
    .entered();

    let caster = Raycaster::new(scene)?;
    tracing::debug!(
        triangles = caster.triangles(),
        "ray-casting structure built"
    );

    let az_step_rad = std::f64::consts::TAU / n_az as f64;
    let azimuth: Vec<(f64, f64)> = (0..n_az)
        .map(|c| (c as f64 * az_step_rad).sin_cos())
        .collect();

    // One task per (station, elevation row): ~700 rays each at 0.2°, enough work to
    // amortise scheduling, and 700 × stations tasks keep both cores busy to the end.
    let errors = (!params.drift.is_off())
        .then(|| drift::station_errors(&scene.stations, &params.drift, scene.seed));
    let rows: Vec<Row> = (0..scene.stations.len() * n_el)
        .into_par_iter()
        .map(|task| {
            let s = task / n_el;
            let mut row = scan_row(scene, &caster, &azimuth, s, task % n_el);
            if let Some(e) = &errors {
                drift_row(&mut row, &e[s]);
            }
            row
        })
        .collect();

    let errors = errors.unwrap_or_default();
    let (points, labels, sensor_origins) = merge_rows(&rows, &scene.stations, &errors, n_el);
    tracing::info!(points = points.len(), "simulated scan");
    // The hall lies near the world origin, so offsets from zero keep f32 precision.
    let cloud = PointCloud {
        origin: [0.0; 3],
        points,
        sensor_origins,
        ..Default::default()
    };
    Ok(SimScan {
        cloud,
        labels,
        station_errors: errors,
    })
}

/// A row's points where the drifted map puts them (`error`: its station's).
fn drift_row(row: &mut Row, error: &pose::RowMajor4) {
    for p in &mut row.points {
        *p = pose::apply(error, p.map(f64::from)).map(|c| c as f32);
    }
}

/// Elevation row `r` of station `s`: one ray per azimuth of `azimuth` (sin, cos).
fn scan_row(scene: &Scene, caster: &Raycaster, azimuth: &[(f64, f64)], s: usize, r: usize) -> Row {
    let params = scene.scanner;
    let n_az = azimuth.len();
    let rays_per_station = params.rays_per_station();
    let origin = scene.stations[s];
    let el_rad = (params.elevation_min_deg + r as f64 * params.step_deg).to_radians();
    let (sin_el, cos_el) = el_rad.sin_cos();
    let mut row = Row {
        points: Vec::with_capacity(n_az),
        labels: Vec::with_capacity(n_az),
    };
    for (c, &(sin_az, cos_az)) in azimuth.iter().enumerate() {
        let dir = [cos_el * cos_az, cos_el * sin_az, sin_el];
        let Some(hit) = caster.cast(origin, dir, params.max_range_m) else {
            continue;
        };
        let ray_index = s as u64 * rays_per_station + (r * n_az + c) as u64;
        let mut rng = Rng::derive(scene.seed, ray_index);
        let stray = rng.uniform() < params.stray_share && hit.range_m > STRAY_MIN_RANGE_M;
        let (range_m, label) = if stray {
            (rng.range(STRAY_MIN_RANGE_M, hit.range_m), LABEL_STRAY)
        } else {
            // Range noise acts along the beam: that is how a time-of-flight or
            // phase scanner errs, not as isotropic jitter.
            (
                (hit.range_m + params.range_noise_m * rng.gaussian()).max(0.0),
                hit.label,
            )
        };
        row.points.push([
            (origin[0] + range_m * dir[0]) as f32,
            (origin[1] + range_m * dir[1]) as f32,
            (origin[2] + range_m * dir[2]) as f32,
        ]);
        row.labels.push(label);
    }
    row
}

/// The rows in ray order as one cloud's points and labels, with each station's
/// origin and point range (origins and axes drifted by `errors` when given).
fn merge_rows(
    rows: &[Row],
    stations: &[[f64; 3]],
    errors: &[pose::RowMajor4],
    n_el: usize,
) -> (Vec<[f32; 3]>, Vec<u32>, Vec<SensorOrigin>) {
    let total: usize = rows.iter().map(|r| r.points.len()).sum();
    let mut points = Vec::with_capacity(total);
    let mut labels = Vec::with_capacity(total);
    let mut sensor_origins = Vec::with_capacity(stations.len());
    for (s, station_rows) in rows.chunks(n_el.max(1)).enumerate() {
        let start = points.len();
        for row in station_rows {
            points.extend_from_slice(&row.points);
            labels.extend_from_slice(&row.labels);
        }
        // Scanner axes are the world's: the pattern starts at azimuth 0 = +x.
        let mut world_from_sensor = pose::upright(stations[s], 0.0);
        if let Some(e) = errors.get(s) {
            world_from_sensor =
                pose::from_matrix(&(pose::to_matrix(e) * pose::to_matrix(&world_from_sensor)));
        }
        sensor_origins.push(SensorOrigin {
            position: pose::translation(&world_from_sensor),
            world_from_sensor: Some(world_from_sensor),
            points: start..points.len(),
        });
    }
    (points, labels, sensor_origins)
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::scene::{Hall, PlacedModel, ScannerParams};

    fn scene_with_cube() -> Scene {
        Scene {
            library: String::new(),
            hall: Hall::new([10.0, 10.0, 4.0]),
            objects: vec![PlacedModel::new(
                "F-0001",
                "cube",
                Arc::new(box_mesh([-0.5, -0.5, 0.0], [0.5, 0.5, 1.0])),
                pose::upright([6.0, 5.0, 0.0], 0.0),
            )],
            stations: vec![[2.0, 5.0, 0.5]],
            scanner: ScannerParams {
                step_deg: 5.0,
                range_noise_m: 0.0,
                stray_share: 0.0,
                ..Default::default()
            },
            seed: 1,
            transients: Vec::new(),
        }
    }

    #[test]
    fn casts_hit_the_nearest_surface_and_respect_max_range() {
        let scene = scene_with_cube();
        let caster = Raycaster::new(&scene).unwrap();
        let hit = caster.cast([2.0, 5.0, 0.5], [1.0, 0.0, 0.0], 40.0).unwrap();
        assert!(
            (hit.range_m - 3.5).abs() < 1e-5 && hit.label == 1,
            "{hit:?}"
        );
        let wall = caster
            .cast([2.0, 5.0, 0.5], [-1.0, 0.0, 0.0], 40.0)
            .unwrap();
        assert!((wall.range_m - 2.0).abs() < 1e-12 && wall.label == LABEL_STRUCTURE);
        let ceiling = caster.cast([2.0, 5.0, 0.5], [0.0, 0.0, 1.0], 40.0).unwrap();
        assert!((ceiling.range_m - 3.5).abs() < 1e-12);
        assert!(caster.cast([2.0, 5.0, 0.5], [1.0, 0.0, 0.0], 3.0).is_none());
        assert!(caster
            .cast([2.0, 5.0, 0.5], [-1.0, 0.0, 0.0], 1.9)
            .is_none());
    }

    #[test]
    fn stations_keep_their_points_and_origins() {
        let mut scene = scene_with_cube();
        scene.stations.push([8.0, 2.0, 1.5]);
        let scan = simulate(&scene).unwrap();
        let origins = &scan.cloud.sensor_origins;
        assert_eq!(origins.len(), 2);
        assert_eq!(origins[0].points.start, 0);
        assert_eq!(origins[0].points.end, origins[1].points.start);
        assert_eq!(origins[1].points.end, scan.cloud.len());
        assert_eq!(origins[1].position, [8.0, 2.0, 1.5]);
        assert_eq!(scan.labels.len(), scan.cloud.len());
        // Nothing is beyond reach in a 10 m hall: one point per ray.
        assert_eq!(
            scan.cloud.len() as u64,
            2 * scene.scanner.rays_per_station()
        );
    }

    #[test]
    fn a_broken_mesh_is_an_error_not_a_panic() {
        let mut scene = scene_with_cube();
        let mut mesh = (*scene.objects[0].mesh).clone();
        mesh.triangles.push([0, 1, 99]);
        scene.objects[0].mesh = Arc::new(mesh);
        assert!(matches!(simulate(&scene), Err(ScanError::Mesh(_))));
    }

    #[test]
    fn an_empty_hall_is_scanned_without_a_bvh() {
        let mut scene = scene_with_cube();
        scene.objects.clear();
        let scan = simulate(&scene).unwrap();
        assert!(scan.labels.iter().all(|&l| l == LABEL_STRUCTURE));
    }

    #[test]
    fn a_drifted_station_writes_its_points_where_the_drifted_map_puts_them() {
        let mut scene = scene_with_cube();
        scene.stations = vec![[2.0, 5.0, 0.5], [4.0, 8.0, 0.7], [8.5, 8.0, 0.7]];
        let clean = simulate(&scene).unwrap();
        assert!(clean.station_errors.is_empty());
        scene.scanner.drift = crate::drift::DriftParams {
            end_m: 0.05,
            end_yaw_deg: 0.3,
            ..Default::default()
        };
        let drifted = simulate(&scene).unwrap();
        assert_eq!(drifted.cloud.len(), clean.cloud.len());
        assert_eq!(drifted.labels, clean.labels);
        let errors = &drifted.station_errors;
        assert_eq!(errors.len(), 3);
        let last = &drifted.cloud.sensor_origins[2];
        for i in last.points.clone().step_by(97) {
            let want = pose::apply(&errors[2], clean.cloud.world(i));
            let got = drifted.cloud.world(i);
            assert!(
                (0..3).all(|k| (got[k] - want[k]).abs() < 1e-4),
                "{got:?} vs {want:?}"
            );
        }
        // The first station has no drift; the last one's origin moved 5 cm.
        let first = &drifted.cloud.sensor_origins[0].points;
        assert_eq!(
            drifted.cloud.points[first.clone()],
            clean.cloud.points[first.clone()]
        );
        let p = last.position;
        let horizontal = (p[0] - 8.5).hypot(p[1] - 8.0);
        assert!((horizontal - 0.05).abs() < 1e-9, "{horizontal}");
    }
}
