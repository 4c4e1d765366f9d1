//! DXF export: the floor plan for 2D CAD (AutoCAD 2010 text DXF, the `dxf` crate).
//!
//! Millimetres (`$INSUNITS` 4), the site frame seen from above: x east, y
//! north, z up, the site origin at (0, 0). What is in it:
//! - one BLOCK per library model, named after the model (characters DXF names
//!   cannot hold become `_`): the model's footprint rectangle as a closed
//!   polyline, drawn around the model's own origin, which is the block's base
//!   point; a dummy (no library model) gets a block of its own, `dummy_F-…`;
//! - one INSERT per facility at the model origin's position (x, y and z, mm)
//!   turned by its `yaw_deg`, on the layer of its model's `layer` attribute
//!   (`[export] layer` without one), carrying its facility id as XDATA of the
//!   application `SCAN2TWIN`, which `compare` reads back;
//! - layer `HALL`: the hall outline; layer `STRUCTURE`: what the scan saw
//!   standing that no facility explains (walls, columns), as rectangles of
//!   the floor raster's rows; layer `LABELS`: each facility's id at its
//!   footprint centre.
//!
//! `dxf_tidy` repairs what the crate writes amiss (table and block-end
//! handles). The header's dates and GUIDs are fixed, so the same layout gives the same
//! bytes. Checked by ezdxf in the tests (audit, insert poses).

use ::dxf::entities::{Entity, EntityType, Insert, LwPolyline, Text};
use ::dxf::enums::{AcadVersion, HorizontalTextJustification, Units, VerticalTextJustification};
use ::dxf::tables::{AppId, Layer};
use ::dxf::{Block, Color, Drawing, LwPolylineVertex, Point, XData, XDataItem};

use super::dxf_tidy::tidy;
use super::geometry::Rect;
use super::plan::{extent_rect, Facility};
use super::{Error, ExportFile, Format, Prepared};
use scan2twin_geom::layout::Status;

/// The XDATA application whose first string on an INSERT is the facility id.
pub const XDATA_APP: &str = "SCAN2TWIN";
/// Layers besides the facilities' own.
pub const HALL_LAYER: &str = "HALL";
pub const STRUCTURE_LAYER: &str = "STRUCTURE";
pub const LABEL_LAYER: &str = "LABELS";
/// Label height: a quarter of the footprint's width, within these bounds (mm).
const LABEL_HEIGHT_MM: [f64; 2] = [100.0, 400.0];

/// The DXF of a prepared layout.
pub fn write(prepared: &Prepared<'_>, stem: &str) -> Result<ExportFile, Error> {
    let mut drawing = new_drawing();
    let mut layers = vec![
        (HALL_LAYER.to_string(), 7),
        (STRUCTURE_LAYER.to_string(), 8),
        (LABEL_LAYER.to_string(), 7),
    ];
    for f in &prepared.resolved.facilities {
        let name = dxf_name(&f.layer);
        if !layers.iter().any(|(l, _)| *l == name) {
            layers.push((name, 5));
        }
    }
    for (name, colour) in layers {
        drawing.add_layer(Layer {
            name,
            color: Color::from_index(colour),
            ..Default::default()
        });
    }
    drawing.add_app_id(AppId {
        name: XDATA_APP.into(),
        ..Default::default()
    });
    add_blocks(&mut drawing, prepared);
    add_hall(&mut drawing, prepared);
    for f in &prepared.resolved.facilities {
        add_facility(&mut drawing, f);
    }
    let mut bytes = Vec::new();
    let fail = |detail: String| Error::Write {
        format: Format::Dxf,
        detail,
    };
    drawing.save(&mut bytes).map_err(|e| fail(e.to_string()))?;
    let text =
        String::from_utf8(bytes).map_err(|e| fail(format!("the DXF text is not UTF-8: {e}")))?;
    Ok(ExportFile {
        name: format!("{stem}.dxf"),
        media_type: "image/vnd.dxf",
        bytes: tidy(&text).into_bytes(),
    })
}

/// An empty AutoCAD 2010 drawing in millimetres with a fixed header.
fn new_drawing() -> Drawing {
    let mut d = Drawing::new();
    d.header.version = AcadVersion::R2010;
    d.header.default_drawing_units = Units::Millimeters;
    let fixed = chrono::DateTime::<chrono::Utc>::from_timestamp(946_684_800, 0).unwrap_or_default();
    d.header.creation_date = fixed.with_timezone(&chrono::Local);
    d.header.update_date = d.header.creation_date;
    d.header.creation_date_universal = fixed;
    d.header.update_date_universal = fixed;
    d.header.fingerprint_guid = uuid::Uuid::from_u128(0x5ca2_7e1e_0000_4000_8000_0000_0000_0001);
    d.header.version_guid = uuid::Uuid::from_u128(0x5ca2_7e1e_0000_4000_8000_0000_0000_0002);
    d
}

/// A name DXF can hold: `<>/\":;?*|=,` and backquotes become `_`.
pub fn dxf_name(s: &str) -> String {
    let cleaned: String = s
        .chars()
        .map(|c| {
            if "<>/\\\":;?*|=,`".contains(c) || c.is_control() {
                '_'
            } else {
                c
            }
        })
        .collect();
    if cleaned.trim().is_empty() {
        "_".into()
    } else {
        cleaned
    }
}

/// The block a facility inserts.
pub fn block_name(f: &Facility) -> String {
    if f.placement.status == Status::Dummy {
        dxf_name(&format!("dummy_{}", f.placement.facility))
    } else {
        dxf_name(&f.placement.model)
    }
}

/// One block per library model (and per dummy): its footprint around its origin.
fn add_blocks(drawing: &mut Drawing, prepared: &Prepared<'_>) {
    let mut done = std::collections::BTreeSet::new();
    for f in &prepared.resolved.facilities {
        let name = block_name(f);
        if !done.insert(name.clone()) {
            continue;
        }
        let rect = match prepared.resolved.models.get(&f.placement.model) {
            Some(m) if f.placement.status != Status::Dummy => m.footprint,
            _ => extent_rect(&f.placement),
        };
        let mut outline = polyline(&rect.corners(), "0");
        outline.common.color = Color::by_block();
        drawing.add_block(Block {
            name,
            layer: "0".into(),
            base_point: Point::origin(),
            entities: vec![outline],
            ..Default::default()
        });
    }
}

/// A closed polyline through `corners` (metres, drawn in mm) on `layer`.
fn polyline(corners: &[[f64; 2]], layer: &str) -> Entity {
    let vertices = corners
        .iter()
        .map(|c| LwPolylineVertex {
            x: c[0] * 1000.0,
            y: c[1] * 1000.0,
            ..Default::default()
        })
        .collect();
    let mut e = Entity::new(EntityType::LwPolyline(LwPolyline {
        flags: 1,
        vertices,
        ..Default::default()
    }));
    e.common.layer = layer.into();
    e
}

/// The hall outline and the unexplained standing structure.
fn add_hall(drawing: &mut Drawing, prepared: &Prepared<'_>) {
    if prepared.floor.outline.len() >= 3 {
        drawing.add_entity(polyline(&prepared.floor.outline, HALL_LAYER));
    }
    for run in structure_runs(prepared) {
        drawing.add_entity(polyline(&run.corners(), STRUCTURE_LAYER));
    }
}

/// Runs of structure cells along the raster's rows that no footprint explains.
fn structure_runs(prepared: &Prepared<'_>) -> Vec<Rect> {
    let r = &prepared.floor.raster;
    let standing = |i: usize, j: usize| prepared.unexplained_structure(i, j);
    let mut runs = Vec::new();
    for j in 0..r.rows {
        let mut i = 0;
        while i < r.cols {
            if !standing(i, j) {
                i += 1;
                continue;
            }
            let start = i;
            while i < r.cols && standing(i, j) {
                i += 1;
            }
            let length_m = (i - start) as f64 * r.cell_m;
            let x0 = r.origin[0] + start as f64 * r.cell_m;
            let y = r.origin[1] + (j as f64 + 0.5) * r.cell_m;
            runs.push(Rect::new([x0 + 0.5 * length_m, y], 0.0, length_m, r.cell_m));
        }
    }
    runs
}

/// The INSERT of a facility (with its id as XDATA) and its label.
fn add_facility(drawing: &mut Drawing, f: &Facility) {
    let p = &f.placement;
    let [x, y, z] = p.position_mm;
    let mut insert = Entity::new(EntityType::Insert(Insert {
        name: block_name(f),
        location: Point::new(x, y, z),
        rotation: p.yaw_deg,
        ..Default::default()
    }));
    insert.common.layer = dxf_name(&f.layer);
    insert.common.x_data.push(XData {
        application_name: XDATA_APP.into(),
        items: vec![XDataItem::Str(p.facility.clone())],
    });
    drawing.add_entity(insert);
    let height_mm =
        (0.25 * f.footprint.width_m * 1000.0).clamp(LABEL_HEIGHT_MM[0], LABEL_HEIGHT_MM[1]);
    let at = Point::new(
        f.footprint.centre[0] * 1000.0,
        f.footprint.centre[1] * 1000.0,
        z,
    );
    let mut label = Entity::new(EntityType::Text(Text {
        location: at.clone(),
        second_alignment_point: at,
        text_height: height_mm,
        value: p.facility.clone(),
        horizontal_text_justification: HorizontalTextJustification::Center,
        vertical_text_justification: VerticalTextJustification::Middle,
        ..Default::default()
    }));
    label.common.layer = LABEL_LAYER.into();
    drawing.add_entity(label);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_lose_what_dxf_cannot_hold() {
        assert_eq!(dxf_name("conveyor_belt"), "conveyor_belt");
        assert_eq!(dxf_name("a/b:c"), "a_b_c");
        assert_eq!(dxf_name(" "), "_");
    }
}
