//! What the simulator scans: the scene file (DESIGN.md "simulate: SCENE.json") and
//! the resolved [`Scene`] with meshes in memory.
//!
//! This module owns parsing and validating scenes. It does not read model files:
//! [`Scene::resolve`] takes a closure from model name to [`Mesh`], so the CLI can plug
//! in the model library while tests hand over generated boxes.
//!
//! The hall is an axis-aligned box: floor z = 0 over [0, x] × [0, y], walls at the
//! four sides, ceiling at z = hall height, optional square columns floor to ceiling.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use scan2twin_geom::mesh::Mesh;

use super::drift::DriftParams;
use super::footprint::Footprint;
pub use super::placed::{PlacedModel, Transient, TransientKind, Variant};
use super::pose::{self, RowMajor4};
use super::scene_error::invalid;
pub use super::scene_error::{MeshError, SceneError};
use super::variant::ScanVariant;

/// A scene file exactly as DESIGN.md shows it, plus optional fields with defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Model library the placements' names refer to (used by the CLI, not here).
    #[serde(default)]
    pub library: String,
    /// Hall size x, y, z in metres; the floor spans [0, x] × [0, y] at z = 0.
    pub hall_m: [f64; 3],
    #[serde(default)]
    pub placements: Vec<PlacementSpec>,
    /// Scanner positions in world coordinates, metres.
    pub stations: Vec<[f64; 3]>,
    #[serde(default = "defaults::step_deg")]
    pub step_deg: f64,
    #[serde(default = "defaults::range_noise_m")]
    pub range_noise_m: f64,
    #[serde(default = "defaults::max_range_m")]
    pub max_range_m: f64,
    #[serde(default = "defaults::seed")]
    pub seed: u64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub columns: Option<Columns>,
    #[serde(default = "defaults::column_size_m")]
    pub column_size_m: f64,
    #[serde(default = "defaults::elevation_min_deg")]
    pub elevation_min_deg: f64,
    #[serde(default = "defaults::elevation_max_deg")]
    pub elevation_max_deg: f64,
    #[serde(default = "defaults::stray_share")]
    pub stray_share: f64,
    /// SLAM drift of the stations' poses along their path, in station order
    /// (default: none).
    #[serde(default, skip_serializing_if = "DriftParams::is_off")]
    pub drift: DriftParams,
}

/// One model in the scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlacementSpec {
    pub model: String,
    pub world_from_model: RowMajor4,
    /// Stable facility id (`F-0001`); assigned in placement order when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub facility: Option<String>,
    /// Scan a variant of the model instead of the model itself (an approximate
    /// CAD model: the library keeps only `model`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scan_variant: Option<ScanVariant>,
}

/// Hall columns: explicit floor positions, or a regular grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Columns {
    /// Column centres `[x, y]`, metres.
    At(Vec<[f64; 2]>),
    /// A column at every multiple of the spacing that stands at least 1 m from the walls.
    Grid { spacing_m: [f64; 2] },
}

pub use super::scanner_params::{defaults, ScannerParams, MAX_RAYS_PER_STATION};

/// The hall's structure: its box and its columns.
#[derive(Debug, Clone, PartialEq)]
pub struct Hall {
    pub size_m: [f64; 3],
    /// Column centres on the floor, metres.
    pub columns: Vec<[f64; 2]>,
    pub column_size_m: f64,
}

impl Hall {
    /// A hall with no columns.
    pub fn new(size_m: [f64; 3]) -> Hall {
        Hall {
            size_m,
            columns: vec![],
            column_size_m: defaults::column_size_m(),
        }
    }

    /// Column outlines on the floor.
    pub fn column_footprints(&self) -> Vec<Footprint> {
        self.columns
            .iter()
            .map(|&c| Footprint::square(c, self.column_size_m))
            .collect()
    }

    /// Column centres for a grid of the given spacing, ≥ 1 m from every wall.
    pub fn grid_columns(size_m: [f64; 3], spacing_m: [f64; 2]) -> Vec<[f64; 2]> {
        let along = |len: f64, s: f64| -> Vec<f64> {
            (1..)
                .map(|k| k as f64 * s)
                .take_while(|&x| x <= len - 1.0)
                .filter(|&x| x >= 1.0)
                .collect()
        };
        let xs = along(size_m[0], spacing_m[0]);
        let ys = along(size_m[1], spacing_m[1]);
        ys.iter()
            .flat_map(|&y| xs.iter().map(move |&x| [x, y]))
            .collect()
    }
}

/// A scene ready to scan.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub library: String,
    pub hall: Hall,
    pub objects: Vec<PlacedModel>,
    pub stations: Vec<[f64; 3]>,
    pub scanner: ScannerParams,
    pub seed: u64,
    /// People and carts in this scan that are no facilities (rescans only;
    /// a scene file holds none, so the scene written beside a rescan drops them).
    pub transients: Vec<Transient>,
}

/// Facility id number `n` (1-based): `F-0001`.
pub fn facility_id(n: usize) -> String {
    scan2twin_geom::layout::FacilityId(n as u32).to_string()
}

impl SceneFile {
    pub fn from_json(text: &str) -> Result<SceneFile, SceneError> {
        Ok(serde_json::from_str(text)?)
    }

    /// Pretty JSON with a trailing newline; the same scene gives the same bytes.
    pub fn to_json(&self) -> String {
        // A struct of numbers, strings and vectors always serialises.
        let mut s = serde_json::to_string_pretty(self).unwrap_or_default();
        s.push('\n');
        s
    }
}

impl Scene {
    /// Validates `file` and loads each distinct model once through `load`.
    pub fn resolve<E>(
        file: &SceneFile,
        load: impl FnMut(&str) -> Result<Mesh, E>,
    ) -> Result<Scene, SceneError>
    where
        E: Into<Box<dyn std::error::Error + Send + Sync>>,
    {
        let hall = Hall::of_file(file)?;
        let scanner = ScannerParams {
            step_deg: file.step_deg,
            elevation_min_deg: file.elevation_min_deg,
            elevation_max_deg: file.elevation_max_deg,
            range_noise_m: file.range_noise_m,
            max_range_m: file.max_range_m,
            stray_share: file.stray_share,
            drift: file.drift,
        };
        scanner.check()?;
        check_stations(&file.stations, hall.size_m)?;
        let objects = resolve_placements(&file.placements, load)?;
        Ok(Scene {
            library: file.library.clone(),
            hall,
            objects,
            stations: file.stations.clone(),
            scanner,
            seed: file.seed,
            transients: Vec::new(),
        })
    }

    /// The scene as a file again, with facility ids written out so that a later
    /// rescan keeps them.
    pub fn to_file(&self) -> SceneFile {
        SceneFile {
            library: self.library.clone(),
            hall_m: self.hall.size_m,
            placements: self
                .objects
                .iter()
                .map(|o| PlacementSpec {
                    model: o.model.clone(),
                    world_from_model: o.world_from_model,
                    facility: Some(o.facility.clone()),
                    scan_variant: o.variant.as_ref().map(|v| v.spec.clone()),
                })
                .collect(),
            stations: self.stations.clone(),
            step_deg: self.scanner.step_deg,
            range_noise_m: self.scanner.range_noise_m,
            max_range_m: self.scanner.max_range_m,
            seed: self.seed,
            columns: (!self.hall.columns.is_empty())
                .then(|| Columns::At(self.hall.columns.clone())),
            column_size_m: self.hall.column_size_m,
            elevation_min_deg: self.scanner.elevation_min_deg,
            elevation_max_deg: self.scanner.elevation_max_deg,
            stray_share: self.scanner.stray_share,
            drift: self.scanner.drift,
        }
    }
}

impl Hall {
    /// The hall of a scene file: its size, and its columns inside the floor.
    fn of_file(file: &SceneFile) -> Result<Hall, SceneError> {
        let size = file.hall_m;
        if size.iter().any(|v| !v.is_finite() || *v <= 0.0) {
            return Err(invalid(
                "hall_m",
                format!("{size:?}: every side must be a positive number"),
            ));
        }
        let columns = match &file.columns {
            None => vec![],
            Some(Columns::At(cs)) => cs.clone(),
            Some(Columns::Grid { spacing_m }) => {
                if spacing_m.iter().any(|s| !s.is_finite() || *s < 1.0) {
                    return Err(invalid("columns.spacing_m", "spacing must be at least 1 m"));
                }
                Hall::grid_columns(size, *spacing_m)
            }
        };
        if !(file.column_size_m.is_finite() && file.column_size_m > 0.0) {
            return Err(invalid("column_size_m", "must be positive"));
        }
        for (i, c) in columns.iter().enumerate() {
            if !(c[0] > 0.0 && c[0] < size[0] && c[1] > 0.0 && c[1] < size[1]) {
                return Err(invalid(
                    format!("columns[{i}]"),
                    format!("{c:?} is not inside the hall floor"),
                ));
            }
        }
        Ok(Hall {
            size_m: size,
            columns,
            column_size_m: file.column_size_m,
        })
    }
}

/// At least one station, each strictly inside the hall of `size`.
fn check_stations(stations: &[[f64; 3]], size: [f64; 3]) -> Result<(), SceneError> {
    if stations.is_empty() {
        return Err(invalid(
            "stations",
            "at least one scanner station is needed",
        ));
    }
    for (i, s) in stations.iter().enumerate() {
        // Strictly inside: a station on a wall would see half the world through it.
        if !(0..3).all(|k| s[k].is_finite() && s[k] > 0.0 && s[k] < size[k]) {
            return Err(invalid(
                format!("stations[{i}]"),
                format!("{s:?} is not inside the hall {size:?}"),
            ));
        }
    }
    Ok(())
}

/// The placed models, each distinct model loaded (and checked) once.
fn resolve_placements<E>(
    placements: &[PlacementSpec],
    mut load: impl FnMut(&str) -> Result<Mesh, E>,
) -> Result<Vec<PlacedModel>, SceneError>
where
    E: Into<Box<dyn std::error::Error + Send + Sync>>,
{
    let mut meshes: BTreeMap<String, Arc<Mesh>> = BTreeMap::new();
    let mut seen_ids = BTreeSet::new();
    let mut objects = Vec::with_capacity(placements.len());
    for (i, p) in placements.iter().enumerate() {
        let field = format!("placements[{i}]");
        if let Some(problem) = pose::rigid_problem(&p.world_from_model) {
            return Err(invalid(format!("{field}.world_from_model"), problem));
        }
        let mesh = match meshes.get(&p.model) {
            Some(m) => m.clone(),
            None => {
                let mesh = load(&p.model).map_err(|e| SceneError::Model {
                    model: p.model.clone(),
                    source: e.into(),
                })?;
                check_mesh(&mesh).map_err(|d| {
                    invalid(
                        format!("{field}.model"),
                        format!("model {:?}: {d}", p.model),
                    )
                })?;
                let mesh = Arc::new(mesh);
                meshes.insert(p.model.clone(), mesh.clone());
                mesh
            }
        };
        let facility = p.facility.clone().unwrap_or_else(|| facility_id(i + 1));
        if !seen_ids.insert(facility.clone()) {
            return Err(invalid(
                format!("{field}.facility"),
                format!("{facility} is used twice"),
            ));
        }
        let placed = PlacedModel::new(facility, p.model.clone(), mesh, p.world_from_model);
        objects.push(match &p.scan_variant {
            None => placed,
            Some(v) => placed
                .with_variant(v.clone())
                .map_err(|d| invalid(format!("{field}.scan_variant"), d))?,
        });
    }
    Ok(objects)
}

/// A mesh the ray caster can use: triangles, valid indices, finite vertices.
pub(crate) fn check_mesh(mesh: &Mesh) -> Result<(), MeshError> {
    if mesh.triangles.is_empty() {
        return Err(MeshError::NoTriangles);
    }
    if let Some(i) = mesh
        .vertices
        .iter()
        .position(|v| v.iter().any(|c| !c.is_finite()))
    {
        return Err(MeshError::NonFiniteVertex(i));
    }
    let n = mesh.vertices.len() as u32;
    if let Some(t) = mesh
        .triangles
        .iter()
        .position(|t| t.iter().any(|&i| i >= n))
    {
        return Err(MeshError::IndexPastEnd {
            triangle: t,
            vertices: n,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::box_mesh;

    const MINIMAL: &str = r#"{"library": "lib.sqlite", "hall_m": [30, 20, 7],
        "placements": [{"model": "agv", "world_from_model": [[1,0,0,5],[0,1,0,5],[0,0,1,0],[0,0,0,1]]}],
        "stations": [[15, 10, 1.6]], "step_deg": 0.2, "range_noise_m": 0.003, "max_range_m": 40, "seed": 1}"#;

    fn boxes(_: &str) -> Result<Mesh, std::convert::Infallible> {
        Ok(box_mesh([-0.5, -0.5, 0.0], [0.5, 0.5, 1.0]))
    }

    #[test]
    fn design_example_parses_and_gets_defaults() {
        let file = SceneFile::from_json(MINIMAL).unwrap();
        assert_eq!(file.elevation_min_deg, -60.0);
        let scene = Scene::resolve(&file, boxes).unwrap();
        assert_eq!(scene.objects[0].facility, "F-0001");
        assert_eq!(scene.scanner.pattern(), (1800, 701));
        let again = SceneFile::from_json(&scene.to_file().to_json()).unwrap();
        assert_eq!(Scene::resolve(&again, boxes).unwrap(), scene);
    }

    #[test]
    fn errors_name_the_field() {
        let mut file = SceneFile::from_json(MINIMAL).unwrap();
        file.stations[0] = [31.0, 1.0, 1.0];
        let e = Scene::resolve(&file, boxes).unwrap_err().to_string();
        assert!(e.starts_with("stations[0]"), "{e}");

        let mut file = SceneFile::from_json(MINIMAL).unwrap();
        file.placements[0].world_from_model[0][0] = 2.0;
        let e = Scene::resolve(&file, boxes).unwrap_err().to_string();
        assert!(e.starts_with("placements[0].world_from_model"), "{e}");

        let file = SceneFile::from_json(MINIMAL).unwrap();
        let e = Scene::resolve(&file, |_| Err::<Mesh, _>("no such model"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("\"agv\"") && e.contains("no such model"), "{e}");

        let e = SceneFile::from_json(r#"{"hall_m": [1,1,1], "stations": [], "step_dge": 1}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("step_dge"), "{e}");
    }

    #[test]
    fn grid_columns_keep_off_the_walls() {
        let cs = Hall::grid_columns([30.0, 20.0, 7.0], [10.0, 10.0]);
        assert_eq!(cs, vec![[10.0, 10.0], [20.0, 10.0]]);
    }

    #[test]
    fn a_scan_variant_and_a_drift_round_trip_through_the_scene_file() {
        let mut file = SceneFile::from_json(MINIMAL).unwrap();
        file.placements[0].scan_variant = Some(ScanVariant {
            stretch: [1.1, 1.0, 1.0],
            ..Default::default()
        });
        file.drift.end_m = 0.05;
        let text = file.to_json();
        assert!(
            text.contains("scan_variant") && text.contains("end_m"),
            "{text}"
        );
        let scene = Scene::resolve(&SceneFile::from_json(&text).unwrap(), boxes).unwrap();
        let o = &scene.objects[0];
        let v = o.variant.as_ref().unwrap();
        let e = v.mesh.bounds().unwrap().extent();
        assert!(
            (e[0] - 1.1).abs() < 1e-5 && (e[1] - 1.0).abs() < 1e-5,
            "{e:?}"
        );
        assert_eq!(scene.scanner.drift.end_m, 0.05);
        assert_eq!(Scene::resolve(&scene.to_file(), boxes).unwrap(), scene);
        // The footprint holds the stretched variant.
        let (lo, hi) = o.world_bounds();
        assert!((hi[0] - lo[0] - 1.1).abs() < 1e-5);
        file.placements[0].scan_variant = Some(ScanVariant {
            stretch: [0.0, 1.0, 1.0],
            ..Default::default()
        });
        let e = Scene::resolve(&file, boxes).unwrap_err().to_string();
        assert!(e.starts_with("placements[0].scan_variant"), "{e}");
    }
}
