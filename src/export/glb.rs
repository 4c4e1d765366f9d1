//! The whole layout as one binary glTF 2.0 file (GLB), for any glTF viewer.
//!
//! Scene graph: one root node `site` that turns scan2twin's z-up frame into
//! glTF's y-up (−90° about x: (x, y, z) ↦ (x, z, −y)), under it one node per
//! facility, named by its id, with `world_from_model` as its matrix and the
//! facility's model, status and fit figures in `extras`, plus a `floor` node
//! (the hall outline). A model the library holds is its mesh; a dummy, a
//! point-cloud model or a model missing from the library is a box of its
//! footprint and height. Materials colour by status (placed, uncertain, dummy,
//! not observed; the last half transparent). Meshes carry no normals: glTF
//! viewers shade them flat, as the format prescribes.
//!
//! The container is written here (it is a 12-byte header, a JSON chunk and a
//! binary chunk); nothing in it depends on time or hashing order.

use std::collections::BTreeMap;

use serde_json::{json, Value};

use super::geometry::Rect;
use super::plan::{extent_rect, Facility};
use super::vistable::status_name;
use super::{Error, ExportFile, Format, Prepared};
use crate::layout::Status;
use crate::mesh::Mesh;

/// Base colours (sRGB hex) and opacity of the status materials, in [`Status`] order.
pub const STATUS_COLOURS: [(Status, &str, f64); 4] = [
    (Status::Placed, "#4C78A8", 1.0),
    (Status::Uncertain, "#F2B701", 1.0),
    (Status::Dummy, "#9E9E9E", 1.0),
    (Status::NotObserved, "#B0C4DE", 0.5),
];

/// Triangles of one shape, model frame.
struct Shape {
    vertices: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
}

/// The GLB of a prepared layout.
pub fn write(prepared: &Prepared<'_>, stem: &str) -> Result<ExportFile, Error> {
    let mut builder = Builder::default();
    let mut children = Vec::new();
    for f in &prepared.resolved.facilities {
        let key = shape_key(f, prepared);
        let mesh = match builder.shapes.get(&key) {
            Some(&i) => Some(i),
            None => shape_of(f, prepared).map(|s| builder.add_shape(key.clone(), &s)),
        };
        children.push(builder.add_facility(f, mesh));
    }
    if let Some(floor) = floor_shape(&prepared.floor.outline, prepared.floor.floor_z_m) {
        let accessors = builder.add_accessors(&floor);
        builder.meshes.push(json!({"name": "floor", "primitives": [
            {"attributes": {"POSITION": accessors.0}, "indices": accessors.1, "material": STATUS_COLOURS.len()}]}));
        builder
            .nodes
            .push(json!({"name": "floor", "mesh": builder.meshes.len() - 1}));
        children.push(builder.nodes.len() - 1);
    }
    let bytes = builder.finish(children).map_err(|detail| Error::Write {
        format: Format::Gltf,
        detail,
    })?;
    Ok(ExportFile {
        name: format!("{stem}.glb"),
        media_type: "model/gltf-binary",
        bytes,
    })
}

/// Facilities of one model share its mesh; boxes are per facility.
fn shape_key(f: &Facility, prepared: &Prepared<'_>) -> String {
    match prepared.resolved.models.get(&f.placement.model) {
        Some(m) if m.mesh.is_some() && f.placement.status != Status::Dummy => {
            format!("model:{}", f.placement.model)
        }
        _ => format!("box:{}", f.placement.facility),
    }
}

fn shape_of(f: &Facility, prepared: &Prepared<'_>) -> Option<Shape> {
    let model = prepared.resolved.models.get(&f.placement.model);
    if let Some(Mesh {
        vertices,
        triangles,
    }) = model.and_then(|m| m.mesh.as_ref())
    {
        if f.placement.status != Status::Dummy && !triangles.is_empty() {
            return Some(Shape {
                vertices: vertices.clone(),
                triangles: triangles.clone(),
            });
        }
    }
    let (rect, z) = match model {
        Some(m) if f.placement.status != Status::Dummy => (
            m.footprint,
            [m.record.bounds.min[2], m.record.bounds.max[2]],
        ),
        _ => (extent_rect(&f.placement), [0.0, f.placement.extent_m[2]]),
    };
    (rect.area_m2() > 0.0 && z[1] > z[0]).then(|| box_shape(&rect, z))
}

/// A closed box over `rect` from `z[0]` to `z[1]`, outward-facing triangles.
fn box_shape(rect: &Rect, z: [f64; 2]) -> Shape {
    let c = rect.corners();
    let vertices: Vec<[f32; 3]> = z
        .iter()
        .flat_map(|&h| c.iter().map(move |p| [p[0] as f32, p[1] as f32, h as f32]))
        .collect();
    let mut triangles = vec![[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7]];
    for i in 0..4u32 {
        let j = (i + 1) % 4;
        triangles.push([i, j, j + 4]);
        triangles.push([i, j + 4, i + 4]);
    }
    Shape {
        vertices,
        triangles,
    }
}

/// The hall outline as a triangle fan (the outline is convex).
fn floor_shape(outline: &[[f64; 2]], z: f64) -> Option<Shape> {
    if outline.len() < 3 {
        return None;
    }
    let vertices = outline
        .iter()
        .map(|p| [p[0] as f32, p[1] as f32, z as f32])
        .collect();
    let triangles = (1..outline.len() as u32 - 1)
        .map(|i| [0, i, i + 1])
        .collect();
    Some(Shape {
        vertices,
        triangles,
    })
}

#[derive(Default)]
struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    meshes: Vec<Value>,
    nodes: Vec<Value>,
    /// Shape key → accessor pair (positions, indices).
    shapes: BTreeMap<String, (usize, usize)>,
    /// (shape accessors, status) → mesh index.
    mesh_of: BTreeMap<(usize, usize), usize>,
}

impl Builder {
    fn add_view(&mut self, bytes: &[u8], target: u32) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views.push(json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len(), "target": target}));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }

    fn add_accessors(&mut self, s: &Shape) -> (usize, usize) {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        let mut pos = Vec::with_capacity(12 * s.vertices.len());
        for v in &s.vertices {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
                pos.extend_from_slice(&v[k].to_le_bytes());
            }
        }
        let idx: Vec<u8> = s
            .triangles
            .iter()
            .flatten()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        let pv = self.add_view(&pos, 34962);
        self.accessors.push(
            json!({"bufferView": pv, "componentType": 5126, "count": s.vertices.len(),
            "type": "VEC3", "min": lo, "max": hi}),
        );
        let iv = self.add_view(&idx, 34963);
        self.accessors.push(json!({"bufferView": iv, "componentType": 5125, "count": 3 * s.triangles.len(), "type": "SCALAR"}));
        (self.accessors.len() - 2, self.accessors.len() - 1)
    }

    fn add_shape(&mut self, key: String, s: &Shape) -> (usize, usize) {
        let a = self.add_accessors(s);
        self.shapes.insert(key, a);
        a
    }

    fn add_facility(&mut self, f: &Facility, shape: Option<(usize, usize)>) -> usize {
        let p = &f.placement;
        let status = STATUS_COLOURS
            .iter()
            .position(|(s, _, _)| *s == p.status)
            .unwrap_or(0);
        let mut node = json!({
            "name": p.facility,
            "matrix": column_major(&p.world_from_model),
            "extras": {"facility": p.facility, "model": p.model, "status": status_name(p.status),
                       "rmse_m": p.rmse_m, "fitness": p.fitness, "coverage": p.coverage},
        });
        if let Some(a) = shape {
            let mesh = match self.mesh_of.get(&(a.0, status)) {
                Some(&m) => m,
                None => {
                    self.meshes.push(json!({"name": p.model, "primitives": [
                        {"attributes": {"POSITION": a.0}, "indices": a.1, "material": status}]}));
                    self.mesh_of.insert((a.0, status), self.meshes.len() - 1);
                    self.meshes.len() - 1
                }
            };
            node["mesh"] = json!(mesh);
        }
        self.nodes.push(node);
        self.nodes.len() - 1
    }

    fn finish(mut self, children: Vec<usize>) -> Result<Vec<u8>, String> {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        self.nodes
            .push(json!({"name": "site", "rotation": [-h, 0.0, 0.0, h], "children": children}));
        let root = self.nodes.len() - 1;
        let mut materials: Vec<Value> = STATUS_COLOURS
            .iter()
            .map(|(s, hex, alpha)| material(status_name(*s), hex, *alpha))
            .collect();
        materials.push(material("floor", "#E8E8E8", 1.0));
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut doc = json!({
            "asset": {"version": "2.0", "generator": concat!("scan2twin ", env!("CARGO_PKG_VERSION"))},
            "scene": 0,
            "scenes": [{"name": "layout", "nodes": [root]}],
            "nodes": self.nodes,
            "materials": materials,
        });
        if !self.bin.is_empty() {
            doc["meshes"] = Value::Array(self.meshes);
            doc["accessors"] = Value::Array(self.accessors);
            doc["bufferViews"] = Value::Array(self.views);
            doc["buffers"] = json!([{"byteLength": self.bin.len()}]);
        }
        let mut text = serde_json::to_vec(&doc).map_err(|e| e.to_string())?;
        while !text.len().is_multiple_of(4) {
            text.push(b' ');
        }
        let bin_chunk = if self.bin.is_empty() {
            0
        } else {
            8 + self.bin.len()
        };
        let total = 12 + 8 + text.len() + bin_chunk;
        let total =
            u32::try_from(total).map_err(|_| format!("{total} bytes is more than GLB can hold"))?;
        let mut out = Vec::with_capacity(total as usize);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&total.to_le_bytes());
        out.extend_from_slice(&(text.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&text);
        if !self.bin.is_empty() {
            out.extend_from_slice(&(self.bin.len() as u32).to_le_bytes());
            out.extend_from_slice(b"BIN\0");
            out.extend_from_slice(&self.bin);
        }
        Ok(out)
    }
}

fn material(name: &str, hex: &str, alpha: f64) -> Value {
    let [r, g, b] = super::svg::rgb(hex).map(|c| srgb_to_linear(c as f64 / 255.0));
    let mut m = json!({"name": name, "doubleSided": true,
        "pbrMetallicRoughness": {"baseColorFactor": [r, g, b, alpha], "metallicFactor": 0.0, "roughnessFactor": 0.8}});
    if alpha < 1.0 {
        m["alphaMode"] = json!("BLEND");
    }
    m
}

fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// glTF matrices are column-major.
fn column_major(rows: &[[f64; 4]; 4]) -> [f64; 16] {
    let mut m = [0.0; 16];
    for (c, col) in m.chunks_mut(4).enumerate() {
        for (r, v) in col.iter_mut().enumerate() {
            *v = rows[r][c];
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrices_are_written_column_major() {
        let rows = [
            [1.0, 0.0, 0.0, 4.0],
            [0.0, 1.0, 0.0, 5.0],
            [0.0, 0.0, 1.0, 6.0],
            [0.0, 0.0, 0.0, 1.0],
        ];
        let m = column_major(&rows);
        assert_eq!(&m[12..15], &[4.0, 5.0, 6.0]);
    }

    #[test]
    fn a_box_is_closed_and_outward() {
        let r = Rect {
            centre: [0.0, 0.0],
            yaw_rad: 0.3,
            length_m: 2.0,
            width_m: 1.0,
        };
        let s = box_shape(&r, [0.0, 1.0]);
        assert_eq!(s.triangles.len(), 12);
        // Signed volume by the divergence theorem: positive for outward faces, = 2 m³.
        let v: f64 = s
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| s.vertices[i as usize].map(f64::from));
                a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                    + a[2] * (b[0] * c[1] - b[1] * c[0])
            })
            .sum::<f64>()
            / 6.0;
        assert!((v - 2.0).abs() < 1e-5, "{v}");
    }
}
