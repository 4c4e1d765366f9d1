//! Models out to other tools: a catalogued model as binary STL or GLB, in
//! metres, with z or y up as asked.
//!
//! The geometry is the model file read again with the unit and up axis it was
//! imported with ([`super::shape::read_shape`]), so a model imported from
//! millimetres comes out in metres. STL defaults to z up (CAD and scanners),
//! GLB to y up (glTF's own convention); `up = y` maps (x, y, z) ↦ (x, z, −y).
//! Point-cloud models have no triangles and cannot be converted: their original
//! file is what there is.

use serde_json::json;

use super::error::{Error, Result};
use super::record::ModelRecord;
use super::shape::read_shape;
use scan2twin_geom::mesh::{Mesh, ModelShape};
use scan2twin_geom::units::UpAxis;

/// A conversion target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutFormat {
    Stl,
    Glb,
}

impl std::str::FromStr for OutFormat {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "stl" => Ok(OutFormat::Stl),
            "glb" => Ok(OutFormat::Glb),
            other => Err(format!(
                "unknown model format {other:?} (expected stl or glb)"
            )),
        }
    }
}

impl OutFormat {
    pub fn extension(self) -> &'static str {
        match self {
            OutFormat::Stl => "stl",
            OutFormat::Glb => "glb",
        }
    }

    pub fn media_type(self) -> &'static str {
        match self {
            OutFormat::Stl => "model/stl",
            OutFormat::Glb => "model/gltf-binary",
        }
    }

    /// The up axis a format is written with unless told otherwise.
    pub fn default_up(self) -> UpAxis {
        match self {
            OutFormat::Stl => UpAxis::Z,
            OutFormat::Glb => UpAxis::Y,
        }
    }
}

/// The model as `format` bytes, metres, `up` (default: the format's own).
pub fn convert(record: &ModelRecord, format: OutFormat, up: Option<UpAxis>) -> Result<Vec<u8>> {
    let mesh = match read_shape(record)? {
        ModelShape::Mesh(m) => m,
        ModelShape::Points(_) => {
            return Err(Error::Convert {
                model: record.name.clone(),
                detail: format!(
                    "is a point cloud ({}); only its original file can be downloaded",
                    record.format
                ),
            })
        }
    };
    let mut mesh = mesh;
    if up.unwrap_or(format.default_up()) == UpAxis::Y {
        mesh.map_vertices(|p| [p[0], p[2], -p[1]]);
    }
    Ok(match format {
        OutFormat::Stl => stl_bytes(&mesh),
        OutFormat::Glb => glb_bytes(&mesh, &record.name),
    })
}

/// Binary STL of a converted model ([`scan2twin_geom::mesh::stl_write::stl_bytes`]).
pub fn stl_bytes(mesh: &Mesh) -> Vec<u8> {
    scan2twin_geom::mesh::stl_write::stl_bytes(mesh, "scan2twin model export, metres")
}

/// A one-mesh GLB (glTF 2.0 binary): positions and u32 indices.
pub fn glb_bytes(mesh: &Mesh, name: &str) -> Vec<u8> {
    let mut bin = Vec::with_capacity(mesh.vertices.len() * 12 + mesh.triangles.len() * 12);
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for v in &mesh.vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
            bin.extend_from_slice(&v[k].to_le_bytes());
        }
    }
    let positions_len = bin.len();
    let indices: Vec<u32> = mesh
        .triangles
        .iter()
        .filter(|t| t.iter().all(|&i| (i as usize) < mesh.vertices.len()))
        .flatten()
        .copied()
        .collect();
    for i in &indices {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    if mesh.vertices.is_empty() {
        lo = [0.0; 3];
        hi = [0.0; 3];
    }
    let doc = json!({
        "asset": {"version": "2.0", "generator": "scan2twin"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": name, "mesh": 0}],
        "meshes": [{"name": name, "primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": positions_len, "target": 34962},
            {"buffer": 0, "byteOffset": positions_len, "byteLength": indices.len() * 4, "target": 34963}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": mesh.vertices.len(), "type": "VEC3",
             "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5125, "count": indices.len(), "type": "SCALAR"}
        ]
    });
    let mut text = doc.to_string().into_bytes();
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let total = 12 + 8 + text.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stl_and_glb_round_trip_through_the_readers() {
        let dir = tempfile::tempdir().unwrap();
        let mesh = scan2twin_geom::mesh::primitives::corner_box([2.0, 1.0, 0.5]);
        let stl = dir.path().join("box.stl");
        std::fs::write(&stl, stl_bytes(&mesh)).unwrap();
        let back = scan2twin_geom::mesh::read_model(&stl, &Default::default()).unwrap();
        let ModelShape::Mesh(m) = back.shape else {
            panic!()
        };
        assert_eq!(m.triangles.len(), mesh.triangles.len());
        let glb = dir.path().join("box.glb");
        std::fs::write(&glb, glb_bytes(&mesh, "box")).unwrap();
        // The project's glTF reader takes y up by spec and brings it back to z up.
        let back = scan2twin_geom::mesh::read_model(&glb, &Default::default()).unwrap();
        let ModelShape::Mesh(m) = back.shape else {
            panic!()
        };
        assert_eq!(m.triangles.len(), mesh.triangles.len());
    }
}
