//! Library models as viewer meshes, read once per model and kept.
//!
//! A model that cannot be read (file gone, a point-cloud model, no library)
//! is remembered as missing and drawn as its box only; that is a WARN once,
//! not a failure.

use std::collections::BTreeMap;
use std::sync::Arc;

use scan2twin_geom::mesh::ModelShape;
use scan2twin_library::{shape::read_shape, LibraryLocation, ModelKey};

use super::scene::LocalBox;

/// One model's mesh as the viewer gets it.
#[derive(Debug)]
pub struct VizMesh {
    pub positions: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
    /// Per vertex, area-weighted (the viewer shades with them).
    pub normals: Vec<[f32; 3]>,
    pub bounds: LocalBox,
}

/// Why a model has no viewer mesh (it is drawn as its box).
#[derive(Debug, thiserror::Error)]
pub enum NoMesh {
    #[error("the library does not exist")]
    NoLibrary,
    #[error("not in the library")]
    NotInLibrary,
    #[error("an empty mesh")]
    Empty,
    #[error("a point-cloud model or an empty mesh")]
    NotAMesh,
    #[error("{0}")]
    Library(#[from] scan2twin_library::Error),
}

/// Meshes by model name, read from the library on first use.
#[derive(Debug)]
pub struct MeshCache {
    library: LibraryLocation,
    meshes: BTreeMap<String, Option<Arc<VizMesh>>>,
}

impl MeshCache {
    pub fn new(library: impl Into<LibraryLocation>) -> MeshCache {
        MeshCache {
            library: library.into(),
            meshes: BTreeMap::new(),
        }
    }

    /// The mesh of `model`, `None` when it has none (a dummy, a missing file).
    pub fn get(&mut self, model: &str) -> Option<Arc<VizMesh>> {
        if model == scan2twin_geom::layout::DUMMY_MODEL {
            return None;
        }
        if let Some(m) = self.meshes.get(model) {
            return m.clone();
        }
        let mesh = match self.read(model) {
            Ok(m) => Some(Arc::new(m)),
            Err(why) => {
                tracing::warn!(model, library = %self.library, why = %why, "viz: no mesh for this model; drawn as its box");
                None
            }
        };
        self.meshes.insert(model.to_string(), mesh.clone());
        mesh
    }

    fn read(&self, model: &str) -> Result<VizMesh, NoMesh> {
        if !self.library.exists() {
            return Err(NoMesh::NoLibrary);
        }
        let library = self.library.open()?;
        let record = library
            .find(ModelKey::Name(model))?
            .ok_or(NoMesh::NotInLibrary)?;
        match read_shape(&record)? {
            ModelShape::Mesh(m) if !m.triangles.is_empty() => {
                let b = m.bounds().ok_or(NoMesh::Empty)?;
                let normals = vertex_normals(&m.vertices, &m.triangles);
                Ok(VizMesh {
                    positions: m.vertices,
                    triangles: m.triangles,
                    normals,
                    bounds: LocalBox {
                        min: b.min,
                        max: b.max,
                    },
                })
            }
            _ => Err(NoMesh::NotAMesh),
        }
    }
}

/// Area-weighted vertex normals; a vertex of degenerate triangles only gets +z.
fn vertex_normals(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut acc = vec![[0.0f32; 3]; vertices.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| vertices.get(i as usize).copied().unwrap_or_default());
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        for &i in t {
            if let Some(s) = acc.get_mut(i as usize) {
                for k in 0..3 {
                    s[k] += n[k];
                }
            }
        }
    }
    acc.into_iter()
        .map(|n| {
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            if len > 0.0 {
                [n[0] / len, n[1] / len, n[2] / len]
            } else {
                [0.0, 0.0, 1.0]
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_of_a_flat_triangle_point_up() {
        let n = vertex_normals(
            &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            &[[0, 1, 2]],
        );
        assert_eq!(n, vec![[0.0, 0.0, 1.0]; 3]);
    }

    #[test]
    fn a_missing_library_gives_no_mesh_and_no_error() {
        let mut cache = MeshCache::new(std::path::PathBuf::from("/nonexistent/lib.sqlite"));
        assert!(cache.get("conveyor").is_none());
        assert!(cache.get("dummy").is_none());
    }
}
