//! CAD models as triangle meshes: readers per format, unit and up-axis handling.
//!
//! [`read_model`] turns a model file (STL, OBJ, PLY with faces, glTF/GLB, STEP,
//! COLLADA, or a point-cloud file used as a scanned reference object) into a
//! [`ModelFile`] in scan2twin's frame: metres, z up. Errors reuse
//! [`crate::io::Error`], which names the file and what is wrong with it.

pub mod dae;
pub mod gltf;
pub mod obj;
pub mod parametric;
pub mod primitives;
pub mod step;
pub mod stl;
pub mod stl_write;

use std::path::Path;

use crate::cloud::{Aabb, PointCloud};
use crate::io::{self, CloudFormat, Error, Result};
use crate::units::{LengthUnit, UpAxis};

/// An indexed triangle mesh. Invariant: every index is `< vertices.len()`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    pub fn bounds(&self) -> Option<Aabb> {
        Aabb::of_points(&self.vertices)
    }

    /// Appends another mesh, re-indexing its triangles.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.triangles.extend(
            other
                .triangles
                .iter()
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
    }

    /// Applies `f` to every vertex (in f64) and stores the result.
    pub fn map_vertices(&mut self, f: impl Fn([f64; 3]) -> [f64; 3]) {
        for v in &mut self.vertices {
            let w = f(v.map(f64::from));
            *v = w.map(|c| c as f32);
        }
    }

    /// Drops vertices no triangle uses (keeping the order of the rest), so
    /// bounds and samples describe the surface only. Indices must be valid.
    pub fn remove_unused_vertices(&mut self) {
        let mut new_index = vec![u32::MAX; self.vertices.len()];
        let mut kept = Vec::with_capacity(self.vertices.len());
        for t in &mut self.triangles {
            for i in t.iter_mut() {
                let slot = &mut new_index[*i as usize];
                if *slot == u32::MAX {
                    *slot = kept.len() as u32;
                    kept.push(self.vertices[*i as usize]);
                }
                *i = *slot;
            }
        }
        self.vertices = kept;
    }
}

/// The geometry of a model: triangles, or points for a scanned reference object.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelShape {
    Mesh(Mesh),
    Points(PointCloud),
}

/// A model file as read, already in metres and z up.
#[derive(Debug, Clone)]
pub struct ModelFile {
    pub shape: ModelShape,
    /// Format and variant, e.g. `"STL binary"`, `"STEP AP214"`.
    pub format: String,
    /// Metres per file unit that was applied.
    pub unit_m: f64,
    /// The file's up axis that was applied (given, declared by the file, or z).
    pub up: UpAxis,
}

/// How to interpret a model file on import.
#[derive(Debug, Clone, Copy, Default)]
pub struct ImportOptions {
    /// The file's length unit. `None`: what the file declares (STEP, COLLADA), else metres.
    pub unit: Option<LengthUnit>,
    /// The file's up axis. `None`: what the file declares (glTF is y-up by spec,
    /// COLLADA says so in `<up_axis>`), else z.
    pub up: Option<UpAxis>,
}

/// A mesh read by a format reader, before unit and axis are applied.
#[derive(Debug, Clone)]
pub struct RawMesh {
    pub mesh: Mesh,
    pub format: String,
    /// Metres per unit the file itself declares, if it declares one.
    pub declared_unit_m: Option<f64>,
    /// The up axis the file itself declares, if it declares one.
    pub declared_up: Option<UpAxis>,
}

/// The model formats, by extension.
fn mesh_reader(path: &Path) -> Option<fn(&Path) -> Result<RawMesh>> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    Some(match ext.as_str() {
        "stl" => stl::read,
        "obj" => obj::read,
        "gltf" | "glb" => gltf::read,
        "step" | "stp" => step::read,
        "dae" => dae::read,
        _ => return None,
    })
}

/// Reads a model file and brings it into metres, z up.
pub fn read_model(path: &Path, opts: &ImportOptions) -> Result<ModelFile> {
    io::check_input_file(path)?;
    let transform = |declared: Option<f64>, declared_up: Option<UpAxis>| {
        let scale = opts
            .unit
            .map(LengthUnit::metres)
            .or(declared)
            .unwrap_or(1.0);
        let up = opts.up.or(declared_up).unwrap_or_default();
        (scale, up, move |p: [f64; 3]| {
            up.to_z_up([p[0] * scale, p[1] * scale, p[2] * scale])
        })
    };
    if let Some(reader) = mesh_reader(path) {
        let raw = reader(path)?;
        warn_if_unit_overridden(path, opts.unit, raw.declared_unit_m);
        let (scale, up, f) = transform(raw.declared_unit_m, raw.declared_up);
        let mut mesh = raw.mesh;
        mesh.map_vertices(f);
        return finish_mesh(path, mesh, raw.format, scale, up);
    }
    match CloudFormat::from_extension(path) {
        Some(CloudFormat::Ply) => {
            let ply = io::ply::read(path)?;
            let (scale, up, f) = transform(None, None);
            match ply.faces {
                Some(faces) if !faces.is_empty() => {
                    let mut mesh = Mesh { vertices: ply.file.cloud.points.clone(), triangles: faces };
                    let origin = ply.file.cloud.origin;
                    mesh.map_vertices(|p| f([p[0] + origin[0], p[1] + origin[1], p[2] + origin[2]]));
                    finish_mesh(path, mesh, ply.file.format, scale, up)
                }
                _ => Ok(points_model(ply.file, scale, up, f)),
            }
        }
        Some(_) => {
            let file = io::read_cloud(path)?;
            let (scale, up, f) = transform(None, None);
            Ok(points_model(file, scale, up, f))
        }
        None => Err(Error::unsupported(
            path,
            "unknown model extension (expected .stl, .obj, .ply, .gltf, .glb, .step, .stp, .dae, or a scan format)",
        )),
    }
}

/// A unit given for a file that declares another one (STEP, COLLADA, glTF)
/// overrides the file: allowed, but said, since it is usually a mistake.
fn warn_if_unit_overridden(path: &Path, given: Option<LengthUnit>, declared_m: Option<f64>) {
    let (Some(given), Some(declared_m)) = (given, declared_m) else {
        return;
    };
    if (given.metres() - declared_m).abs() > 1e-9 * declared_m.abs() {
        tracing::warn!(
            "{}: the file declares its unit as {declared_m} m; the given unit {} ({} m) overrides it",
            path.display(),
            given.as_str(),
            given.metres()
        );
    }
}

fn finish_mesh(
    path: &Path,
    mesh: Mesh,
    format: String,
    unit_m: f64,
    up: UpAxis,
) -> Result<ModelFile> {
    if mesh.triangles.is_empty() {
        return Err(Error::format(path, "model holds no triangles"));
    }
    Ok(ModelFile {
        shape: ModelShape::Mesh(mesh),
        format,
        unit_m,
        up,
    })
}

fn points_model(
    file: io::CloudFile,
    unit_m: f64,
    up: UpAxis,
    f: impl Fn([f64; 3]) -> [f64; 3],
) -> ModelFile {
    let cloud = &file.cloud;
    let points: Vec<[f32; 3]> = (0..cloud.len())
        .map(|i| f(cloud.world(i)).map(|c| c as f32))
        .collect();
    let normals = cloud.normals.as_ref().map(|ns| {
        ns.iter()
            .map(|n| {
                f([
                    n[0] as f64 / unit_m,
                    n[1] as f64 / unit_m,
                    n[2] as f64 / unit_m,
                ])
                .map(|c| c as f32)
            })
            .collect()
    });
    let out = PointCloud {
        origin: [0.0; 3],
        points,
        normals,
        colors: cloud.colors.clone(),
        intensity: cloud.intensity.clone(),
        sensor_origins: vec![],
    };
    ModelFile {
        shape: ModelShape::Points(out),
        format: file.format,
        unit_m,
        up,
    }
}

/// Reads `path` whole and hands its bytes to a format's `parse` (every mesh
/// reader's `read`).
pub(crate) fn read_with(
    path: &Path,
    parse: fn(&Path, &[u8]) -> Result<RawMesh>,
) -> Result<RawMesh> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse(path, &bytes)
}

/// The error `"<format>: file is empty"` for an empty file, which no mesh
/// format allows.
pub(crate) fn refuse_empty(path: &Path, bytes: &[u8], format: &str) -> Result<()> {
    if bytes.is_empty() {
        return Err(Error::format(path, format!("{format}: file is empty")));
    }
    Ok(())
}

/// The three finite coordinates at the front of `words`, for the text mesh
/// formats (OBJ `v`, STL `vertex`); `what` names the statement in errors,
/// `err` makes an error that names the file and the line.
pub(crate) fn coordinates<'w>(
    words: &mut impl Iterator<Item = &'w str>,
    what: &str,
    err: &dyn Fn(String) -> Error,
) -> Result<[f32; 3]> {
    let mut p = [0f32; 3];
    for (k, slot) in p.iter_mut().enumerate() {
        let word = words
            .next()
            .ok_or_else(|| err(format!("{what} has {k} coordinates, expected 3")))?;
        let v: f32 = word
            .parse()
            .map_err(|_| err(format!("vertex coordinate {word:?} is not a number")))?;
        if !v.is_finite() {
            return Err(err(format!("vertex coordinate {word:?} is not finite")));
        }
        *slot = v;
    }
    Ok(p)
}
