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
//! This module decides what goes into the file; `glb_doc` writes it (the glTF
//! JSON through `gltf-json`'s types, and the GLB container).

use super::geometry::Rect;
use super::glb_doc::{Accessors, Builder, NodeIndex, Shape};
use super::plan::{extent_rect, Facility};
use super::vistable::status_name;
use super::{Error, ExportFile, Format, Prepared};
use scan2twin_geom::layout::Status;
use scan2twin_geom::mesh::Mesh;

/// Base colours (sRGB hex) and opacity of the status materials, in [`Status`] order.
pub const STATUS_COLOURS: [(Status, &str, f64); 4] = [
    (Status::Placed, "#4C78A8", 1.0),
    (Status::Uncertain, "#F2B701", 1.0),
    (Status::Dummy, "#9E9E9E", 1.0),
    (Status::NotObserved, "#B0C4DE", 0.5),
];

/// The GLB of a prepared layout.
pub fn write(prepared: &Prepared<'_>, stem: &str) -> Result<ExportFile, Error> {
    let fail = |detail: String| Error::Write {
        format: Format::Gltf,
        detail,
    };
    let mut builder = Builder::default();
    let mut children = Vec::new();
    for f in &prepared.resolved.facilities {
        let key = shape_key(f, prepared);
        let mesh = match builder.shapes.get(&key) {
            Some(&i) => Some(i),
            None => shape_of(f, prepared).map(|s| builder.add_shape(key.clone(), &s)),
        };
        children.push(facility_node(&mut builder, f, mesh).map_err(|e| fail(e.to_string()))?);
    }
    if let Some(floor) = floor_shape(&prepared.floor.outline, prepared.floor.floor_z_m) {
        let accessors = builder.add_accessors(&floor);
        children.push(builder.add_floor(accessors, STATUS_COLOURS.len()));
    }
    let mut materials: Vec<(&str, &str, f64)> = STATUS_COLOURS
        .iter()
        .map(|(s, hex, alpha)| (status_name(*s), *hex, *alpha))
        .collect();
    materials.push(("floor", "#E8E8E8", 1.0));
    let bytes = builder
        .finish(children, &materials)
        .map_err(|e| fail(e.to_string()))?;
    Ok(ExportFile {
        name: format!("{stem}.glb"),
        media_type: "model/gltf-binary",
        bytes,
    })
}

/// The node of a facility: its pose, its shape in its status's material, and
/// its model, status and fit figures in `extras`.
fn facility_node(
    builder: &mut Builder,
    f: &Facility,
    shape: Option<Accessors>,
) -> Result<NodeIndex, serde_json::Error> {
    let p = &f.placement;
    let status = STATUS_COLOURS
        .iter()
        .position(|(s, _, _)| *s == p.status)
        .unwrap_or(0);
    let extras = serde_json::json!({
        "facility": p.facility, "model": p.model, "status": status_name(p.status),
        "rmse_m": p.rmse_m, "fitness": p.fitness, "coverage": p.coverage,
    });
    builder.add_node(
        &p.facility,
        &p.model,
        &p.world_from_model,
        &extras,
        shape.map(|a| (a, status)),
    )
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
    let (vertices, triangles) = rect.closed_box(z);
    Shape {
        vertices: vertices.iter().map(|v| v.map(|c| c as f32)).collect(),
        triangles: triangles.iter().map(|t| t.map(|i| i as u32)).collect(),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::glb_doc::column_major;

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
        let r = Rect::new([0.0, 0.0], 0.3, 2.0, 1.0);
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
