//! STEP (ISO 10303-21, `.step`/`.stp`) reader: every shell of the file's B-rep
//! solids and surface models, tessellated in pure Rust.
//!
//! truck-stepio parses the exchange structure and turns each `CLOSED_SHELL` /
//! `OPEN_SHELL` into a truck shell; truck-meshalgo tessellates it with
//! `robust_triangulation`. The chordal tolerance is relative to the part: 0.1 %
//! of its size (the box around the shells' vertices and points along their
//! edges), so a 10 mm bracket and a 10 m frame get the same number of triangles
//! per feature. Corners shared by
//! neighbouring faces are welded (truck meshes each face on its own and the two
//! copies of an edge point differ in the last digits) so closed solids give
//! closed meshes.
//!
//! The length unit is read from the file text by [`units`] and returned as
//! `declared_unit_m`. STEP has no up axis; z is assumed.
//!
//! Limits: assemblies are not placed (shells stay in their own frames, which
//! for single parts is the part frame), and a face truck cannot tessellate is
//! dropped with a warning. truck may panic on odd geometry; each shell is meshed
//! under `catch_unwind`, so one bad shell fails the file with an error naming the
//! shell instead of bringing the process down.

mod units;

use std::collections::HashMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use truck_meshalgo::prelude::*;
use truck_stepio::r#in::{ruststep, Table};

use super::{Mesh, RawMesh};
use crate::io::{Error, Result};

/// Chordal tolerance as a fraction of the part's vertex-box diagonal.
const RELATIVE_TOLERANCE: f64 = 1e-3;
/// Corners closer than this fraction of the chordal tolerance are one point.
const WELD_FRACTION: f64 = 1e-2;

/// Reads a STEP file in its own units (declared in the file) and axes.
pub fn read(path: &Path) -> Result<RawMesh> {
    super::read_with(path, parse)
}

/// Parses STEP bytes; `path` only names the file in errors.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<RawMesh> {
    super::refuse_empty(path, bytes, "STEP")?;
    let text = std::str::from_utf8(bytes).map_err(|e| {
        Error::format(
            path,
            format!(
                "STEP: not UTF-8/ASCII text (byte offset {})",
                e.valid_up_to()
            ),
        )
    })?;
    if !text.trim_start().starts_with("ISO-10303-21") {
        return Err(Error::format(
            path,
            "STEP: does not start with ISO-10303-21; (not a STEP exchange file)",
        ));
    }
    let entities = units::entities(text);
    let declared_unit_m = units::length_unit_m(&entities);
    if declared_unit_m.is_none() {
        tracing::warn!(file = %path.display(), "STEP: no length unit understood; the file's numbers are taken as metres");
    }
    let schema = schema_name(text);

    let size = units::geometry_diagonal(&entities);
    let mesh = guarded(path, "parsing", || mesh_all(path, text, size))??;
    let format = match schema {
        Some(s) => format!("STEP {s}"),
        None => "STEP".to_string(),
    };
    Ok(RawMesh {
        mesh,
        format,
        declared_unit_m,
        declared_up: None,
    })
}

/// Runs `f`, turning a panic inside truck into an error naming the file and the step.
fn guarded<T>(path: &Path, what: &str, f: impl FnOnce() -> T) -> Result<T> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|panic| {
        let msg = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        Error::format(
            path,
            format!("STEP: the truck CAD kernel failed while {what}: {msg}"),
        )
    })
}

/// `AUTOMOTIVE_DESIGN { 1 0 10303 214 … }` → `AP214`, else the schema name.
fn schema_name(text: &str) -> Option<String> {
    let i = text.find("FILE_SCHEMA")?;
    let rest = &text[i..];
    let name = rest.split('\'').nth(1)?;
    for (needle, ap) in [
        ("10303 214", "AP214"),
        ("10303 203", "AP203"),
        ("10303 242", "AP242"),
    ] {
        if name.contains(needle) {
            return Some(ap.into());
        }
    }
    let upper = name.to_ascii_uppercase();
    Some(match upper.as_str() {
        s if s.starts_with("AUTOMOTIVE_DESIGN") => "AP214".into(),
        s if s.starts_with("CONFIG_CONTROL_DESIGN") => "AP203".into(),
        s if s.starts_with("AP242") => "AP242".into(),
        _ => name.split_whitespace().next().unwrap_or(name).to_string(),
    })
}

fn mesh_all(path: &Path, text: &str, points_diagonal: f64) -> Result<Mesh> {
    let exchange = ruststep::parser::parse(text)
        .map_err(|e| Error::format(path, format!("STEP: syntax error: {e}")))?;
    let data = exchange
        .data
        .first()
        .ok_or_else(|| Error::format(path, "STEP: no DATA section"))?;
    // Table::from_data_section prints unsupported entities to stderr; push
    // them one by one so the noise goes to the log instead.
    let mut table = Table::default();
    let mut skipped = 0usize;
    for instance in &data.entities {
        if let Err(e) = table.push_instance(instance) {
            skipped += 1;
            tracing::debug!(file = %path.display(), error = %e, "STEP: entity not understood");
        }
    }
    if skipped > 0 {
        tracing::debug!(file = %path.display(), skipped, "STEP: entities skipped");
    }
    // HashMap order is random: mesh shells by entity id so output is deterministic.
    let mut ids: Vec<u64> = table.shell.keys().copied().collect();
    ids.sort_unstable();
    if ids.is_empty() {
        return Err(Error::format(
            path,
            "STEP: no CLOSED_SHELL or OPEN_SHELL (no B-rep geometry to mesh)",
        ));
    }
    let mut shells = Vec::with_capacity(ids.len());
    for id in &ids {
        let holder = &table.shell[id];
        let shell = table
            .to_compressed_shell(holder)
            .map_err(|e| Error::format(path, format!("STEP: shell #{id}: {e}")))?;
        shells.push((*id, shell));
    }
    let mut size = Bounds::default();
    for (id, shell) in &shells {
        size.extend(&shell.vertices);
        // Edge curves bound every face; a few samples per edge catch the arcs
        // between vertices (a cylinder's seam has its two vertices on one line).
        let samples = guarded(path, &format!("sampling the edges of shell #{id}"), || {
            edge_samples(shell.edges.iter().map(|e| &e.curve))
        })?;
        size.extend(&samples);
    }
    let diagonal = size.diagonal().unwrap_or(points_diagonal);
    let tolerance = if diagonal > 0.0 {
        diagonal * RELATIVE_TOLERANCE
    } else {
        RELATIVE_TOLERANCE
    };
    let mut out = Mesh::default();
    let mut failed_faces = 0usize;
    for (id, shell) in &shells {
        let (meshed, used) = mesh_shell(path, *id, shell, tolerance)?;
        failed_faces += meshed.faces.iter().filter(|f| f.surface.is_none()).count();
        out.append(&weld(&meshed.to_polygon(), used * WELD_FRACTION));
    }
    if failed_faces > 0 {
        tracing::warn!(file = %path.display(), failed_faces, "STEP: faces truck could not tessellate were dropped");
    }
    Ok(out)
}

/// Points along bounded edge curves.
fn edge_samples<'a, C>(curves: impl Iterator<Item = &'a C>) -> Vec<Point3>
where
    C: ParametricCurve<Point = Point3> + 'a,
{
    const PER_EDGE: usize = 8;
    let mut out = Vec::new();
    for curve in curves {
        if let Some((t0, t1)) = curve.try_range_tuple() {
            out.extend(
                (0..=PER_EDGE).map(|i| curve.subs(t0 + (t1 - t0) * i as f64 / PER_EDGE as f64)),
            );
        }
    }
    out
}

/// Meshes one shell at `tolerance`. truck asserts that the tolerance is below
/// every sphere and torus radius, which a tiny fillet on a large part breaks:
/// after a panic, try again ten and a hundred times finer before giving up.
fn mesh_shell<S: RobustMeshableShape>(
    path: &Path,
    id: u64,
    shell: &S,
    tolerance: f64,
) -> Result<(S::MeshedShape, f64)> {
    let mut tol = tolerance;
    let mut attempt = 0;
    loop {
        match guarded(
            path,
            &format!("meshing shell #{id} at tolerance {tol:e}"),
            || shell.robust_triangulation(tol),
        ) {
            Ok(meshed) => return Ok((meshed, tol)),
            Err(e) if attempt >= 2 => return Err(e),
            Err(e) => {
                tracing::warn!(file = %path.display(), error = %e, "STEP: retrying with a finer tolerance");
                attempt += 1;
                tol *= 0.1;
            }
        }
    }
}

/// A growing axis-aligned box in file units.
#[derive(Default)]
struct Bounds {
    min: Option<[f64; 3]>,
    max: [f64; 3],
}

impl Bounds {
    fn extend<'a>(&mut self, points: impl IntoIterator<Item = &'a Point3>) {
        for p in points {
            let p = [p[0], p[1], p[2]];
            if !p.iter().all(|v| v.is_finite()) {
                continue;
            }
            match &mut self.min {
                None => {
                    self.min = Some(p);
                    self.max = p;
                }
                Some(min) => {
                    for k in 0..3 {
                        min[k] = min[k].min(p[k]);
                        self.max[k] = self.max[k].max(p[k]);
                    }
                }
            }
        }
    }

    /// The diagonal's length, if there was a point and it is not zero.
    fn diagonal(&self) -> Option<f64> {
        let min = self.min?;
        let d = (0..3)
            .map(|k| (self.max[k] - min[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        (d > 0.0).then_some(d)
    }
}

/// truck's polygon as a scan2twin mesh, with corners closer than `weld_tol`
/// merged. truck meshes each face on its own and evaluates boundary points on
/// each face's surface, so the two copies of a shared edge point differ in the
/// last digits; without welding no solid would be closed.
fn weld(polygon: &PolygonMesh, weld_tol: f64) -> Mesh {
    let positions = polygon.positions();
    let cell = |p: &Point3| [0, 1, 2].map(|k| (p[k] / weld_tol).floor() as i64);
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    let mut kept: Vec<Point3> = Vec::new();
    let mut map = Vec::with_capacity(positions.len());
    for p in positions {
        let c = cell(p);
        let mut found = None;
        // First come, first kept: the nearest earlier representative within
        // the tolerance, searched in the 27 cells around the point.
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(list) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                        for &i in list {
                            if (kept[i as usize] - p).magnitude() <= weld_tol {
                                found = Some(i);
                                break 'search;
                            }
                        }
                    }
                }
            }
        }
        let i = found.unwrap_or_else(|| {
            let i = kept.len() as u32;
            kept.push(*p);
            grid.entry(c).or_default().push(i);
            i
        });
        map.push(i);
    }
    let mut triangles = Vec::new();
    for t in polygon.faces().triangle_iter() {
        let tri = [map[t[0].pos], map[t[1].pos], map[t[2].pos]];
        // Welding can collapse a sliver triangle; it carries no surface.
        if tri[0] != tri[1] && tri[1] != tri[2] && tri[0] != tri[2] {
            triangles.push(tri);
        }
    }
    let vertices = kept
        .iter()
        .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
        .collect();
    let mut mesh = Mesh {
        vertices,
        triangles,
    };
    mesh.remove_unused_vertices();
    mesh
}
