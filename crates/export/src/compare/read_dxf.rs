//! A planned layout from a DXF floor plan (the `dxf` crate): every INSERT in
//! model space is a planned facility.
//!
//! - **Model**: the block's name, or what [`PlanOptions::block_models`] maps it
//!   to. With a mapping table only the blocks it names count (a planner's
//!   drawing also inserts doors and title blocks); without one every insert
//!   does. `dummy` and `dummy_…` blocks (what `export --format dxf` writes for
//!   dummies) are dummies. Anonymous blocks (`*…`) never count.
//! - **Pose**: the insertion point is the model origin (x, y, z), the rotation
//!   the yaw in degrees, counter-clockwise from +x. An insert that is mirrored,
//!   scaled or not upright (extrusion other than +z) is refused by its handle.
//! - **Facility id**: the first string of the insert's `SCAN2TWIN` XDATA (what
//!   the export writes), else an attribute tagged `FACILITY` or `ID`.
//! - **Units**: `$INSUNITS` (mm, cm, m, in, ft); unitless drawings are read as
//!   millimetres unless the options say otherwise.

use std::path::Path;

use ::dxf::entities::{Entity, EntityType, Insert};
use ::dxf::enums::Units;
use ::dxf::{Drawing, XDataItem};

use scan2twin_geom::layout::DUMMY_MODEL;
use scan2twin_geom::units::LengthUnit;

use super::super::dxf_plan::XDATA_APP;
use super::plan::{
    planned_pose, unit_of, Plan, PlanError, PlanFormat, PlanOptions, PlannedFacility,
};

/// How far an insert's scale may be from 1 and its extrusion from +z.
const RIGID_TOLERANCE: f64 = 1e-6;

pub(crate) fn read(path: &Path, bytes: &[u8], options: &PlanOptions) -> Result<Plan, PlanError> {
    let drawing = Drawing::load(&mut std::io::Cursor::new(bytes))
        .map_err(|e| PlanError::bad(path, format!("not a readable DXF: {e}")))?;
    let stated = match drawing.header.default_drawing_units {
        Units::Millimeters => Some(LengthUnit::Mm),
        Units::Centimeters => Some(LengthUnit::Cm),
        Units::Meters => Some(LengthUnit::M),
        Units::Inches => Some(LengthUnit::In),
        Units::Feet => Some(LengthUnit::Ft),
        Units::Unitless => None,
        other => {
            return Err(PlanError::bad(
                path,
                format!("$INSUNITS {other:?} is not a unit a plan is read in (mm, cm, m, in, ft); say --unit"),
            ))
        }
    };
    let unit = unit_of(options, stated);
    let mut facilities = Vec::new();
    for e in drawing.entities() {
        let EntityType::Insert(ins) = &e.specific else {
            continue;
        };
        if e.common.is_in_paper_space || ins.name.starts_with('*') {
            continue;
        }
        let Some(model) = model_of(&ins.name, options) else {
            continue;
        };
        let handle = format!("INSERT {:X}", e.common.handle.0);
        check_rigid(ins).map_err(|why| {
            PlanError::bad(path, format!("{handle} (block {:?}): {why}", ins.name))
        })?;
        let m = unit.metres();
        let xyz = [ins.location.x * m, ins.location.y * m, ins.location.z * m];
        facilities.push(PlannedFacility {
            facility: facility_id(e, ins),
            model,
            pose: planned_pose(xyz, ins.rotation),
            extent_m: block_extent(&drawing, &ins.name).map(|[l, w]| [l * m, w * m, 0.0]),
            source: handle,
        });
    }
    Ok(Plan {
        file: path.to_path_buf(),
        format: PlanFormat::Dxf,
        unit,
        facilities,
    })
}

/// The model a block stands for, `None` when it stands for none.
fn model_of(block: &str, options: &PlanOptions) -> Option<String> {
    if !options.block_models.is_empty() {
        return options.block_models.get(block).cloned();
    }
    let lower = block.to_ascii_lowercase();
    if lower == DUMMY_MODEL || lower.starts_with("dummy_") {
        return Some(DUMMY_MODEL.into());
    }
    Some(block.to_string())
}

fn check_rigid(ins: &Insert) -> Result<(), String> {
    let scales = [ins.x_scale_factor, ins.y_scale_factor, ins.z_scale_factor];
    if scales.iter().any(|s| (s - 1.0).abs() > RIGID_TOLERANCE) {
        return Err(format!(
            "scaled or mirrored ({scales:?}): a facility keeps its model's size"
        ));
    }
    let n = &ins.extrusion_direction;
    if n.x.abs() > RIGID_TOLERANCE
        || n.y.abs() > RIGID_TOLERANCE
        || (n.z - 1.0).abs() > RIGID_TOLERANCE
    {
        return Err(format!(
            "extrusion ({}, {}, {}) is not +z: the insert is not upright",
            n.x, n.y, n.z
        ));
    }
    if ins.row_count > 1 || ins.column_count > 1 {
        return Err("an array insert (MINSERT) stands for several facilities: explode it".into());
    }
    if !ins.location.x.is_finite() || !ins.location.y.is_finite() || !ins.rotation.is_finite() {
        return Err("its insertion point or rotation is not a finite number".into());
    }
    Ok(())
}

/// The facility id of an insert: its `SCAN2TWIN` XDATA, else a `FACILITY`/`ID` attribute.
fn facility_id(e: &Entity, ins: &Insert) -> Option<String> {
    let from_xdata = e
        .common
        .x_data
        .iter()
        .filter(|x| x.application_name.eq_ignore_ascii_case(XDATA_APP))
        .flat_map(|x| x.items.iter())
        .find_map(|item| match item {
            XDataItem::Str(s) if !s.trim().is_empty() => Some(s.trim().to_string()),
            _ => None,
        });
    from_xdata.or_else(|| {
        ins.attributes()
            .find(|a| ["FACILITY", "ID"].contains(&a.attribute_tag.to_ascii_uppercase().as_str()))
            .map(|a| a.value.trim().to_string())
            .filter(|v| !v.is_empty())
    })
}

/// Length and width (file units) of the box around a block's polylines and lines.
fn block_extent(drawing: &Drawing, name: &str) -> Option<[f64; 2]> {
    let block = drawing.blocks().find(|b| b.name == name)?;
    let mut pts: Vec<[f64; 2]> = Vec::new();
    for e in &block.entities {
        match &e.specific {
            EntityType::LwPolyline(p) => pts.extend(p.vertices.iter().map(|v| [v.x, v.y])),
            EntityType::Line(l) => pts.extend([[l.p1.x, l.p1.y], [l.p2.x, l.p2.y]]),
            _ => {}
        }
    }
    let span = |k: usize| {
        let (lo, hi) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p[k]), hi.max(p[k]))
            });
        (hi - lo).is_finite().then_some(hi - lo)
    };
    Some([span(0)?, span(1)?])
}
