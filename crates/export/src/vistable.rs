//! plavis visTABLE block layout: an XLSX workbook (rust_xlsxwriter).
//!
//! Sheet `Layout`: a header row with units, then one row per facility in layout
//! order: id, name, model, status, x/y/z of the model origin in millimetres,
//! rotation about z in degrees, length/width/height in millimetres, box volume in
//! m³, surface type, layer, colour, the footprint centre in millimetres and the
//! fit figures. Sheet `KPIs`: floor utilisation, areas, clearances, per-layer areas.
//! The document's creation time is fixed, so the same layout gives the same bytes.

use rust_xlsxwriter::{
    DocProperties, ExcelDateTime, Format as Cell, Workbook, Worksheet, XlsxError,
};

use super::kpis::Kpis;
use super::plan::Facility;
use super::{Error, ExportFile, Format, Prepared};

const MEDIA_TYPE: &str = "application/vnd.openxmlformats-officedocument.spreadsheetml.sheet";

/// The header of sheet `Layout`, with units.
pub const COLUMNS: [&str; 20] = [
    "ID",
    "Name",
    "Model",
    "Status",
    "X [mm]",
    "Y [mm]",
    "Z [mm]",
    "Rotation [°]",
    "Length [mm]",
    "Width [mm]",
    "Height [mm]",
    "Volume [m³]",
    "Surface type",
    "Layer",
    "Colour",
    "Footprint centre X [mm]",
    "Footprint centre Y [mm]",
    "RMSE [mm]",
    "Fitness",
    "Coverage",
];

/// The workbook of a prepared layout.
pub fn write(prepared: &Prepared<'_>, stem: &str) -> Result<ExportFile, Error> {
    let bytes = workbook(prepared).map_err(|e| Error::Write {
        format: Format::Vistable,
        detail: e.to_string(),
    })?;
    Ok(ExportFile {
        name: format!("{stem}.xlsx"),
        media_type: MEDIA_TYPE,
        bytes,
    })
}

fn workbook(prepared: &Prepared<'_>) -> Result<Vec<u8>, XlsxError> {
    let mut wb = Workbook::new();
    let created = ExcelDateTime::from_ymd(2000, 1, 1)?;
    wb.set_properties(
        &DocProperties::new()
            .set_title("scan2twin layout")
            .set_creation_datetime(&created),
    );
    let sheet = wb.add_worksheet();
    sheet.set_name("Layout")?;
    layout_sheet(sheet, &prepared.resolved.facilities)?;
    let sheet = wb.add_worksheet();
    sheet.set_name("KPIs")?;
    kpi_sheet(sheet, &prepared.kpis)?;
    wb.save_to_buffer()
}

fn layout_sheet(sheet: &mut Worksheet, facilities: &[Facility]) -> Result<(), XlsxError> {
    let bold = Cell::new().set_bold();
    let mm = Cell::new().set_num_format("0.0");
    let deg = Cell::new().set_num_format("0.00");
    let share = Cell::new().set_num_format("0.000");
    for (c, name) in COLUMNS.iter().enumerate() {
        sheet.write_string_with_format(0, c as u16, *name, &bold)?;
        sheet.set_column_width(c as u16, (name.chars().count() as f64 + 2.0).max(10.0))?;
    }
    sheet.set_column_width(1, 22)?;
    sheet.set_column_width(2, 22)?;
    sheet.set_freeze_panes(1, 0)?;
    for (k, f) in facilities.iter().enumerate() {
        let r = k as u32 + 1;
        let p = &f.placement;
        let [l, w, h] = p.extent_m;
        let texts = [
            p.facility.as_str(),
            f.display_name.as_str(),
            p.model.as_str(),
            status_name(p.status),
        ];
        for (c, t) in texts.iter().enumerate() {
            sheet.write_string(r, c as u16, *t)?;
        }
        let numbers = [
            (p.position_mm[0], &mm),
            (p.position_mm[1], &mm),
            (p.position_mm[2], &mm),
            (p.yaw_deg, &deg),
            (l * 1000.0, &mm),
            (w * 1000.0, &mm),
            (h * 1000.0, &mm),
            (f.volume_m3, &share),
        ];
        for (c, (v, fmt)) in numbers.iter().enumerate() {
            sheet.write_number_with_format(r, 4 + c as u16, *v, fmt)?;
        }
        for (c, t) in [&f.surface, &f.layer, &f.colour].iter().enumerate() {
            sheet.write_string(r, 12 + c as u16, t.as_str())?;
        }
        let tail = [
            (f.footprint.centre[0] * 1000.0, &mm),
            (f.footprint.centre[1] * 1000.0, &mm),
            (p.rmse_m * 1000.0, &deg),
            (p.fitness, &share),
            (p.coverage, &share),
        ];
        for (c, (v, fmt)) in tail.iter().enumerate() {
            sheet.write_number_with_format(r, 15 + c as u16, *v, fmt)?;
        }
    }
    Ok(())
}

fn kpi_sheet(sheet: &mut Worksheet, k: &Kpis) -> Result<(), XlsxError> {
    let bold = Cell::new().set_bold();
    for (c, h) in ["KPI", "Value", "Unit"].iter().enumerate() {
        sheet.write_string_with_format(0, c as u16, *h, &bold)?;
    }
    sheet.set_column_width(0, 36)?;
    sheet.set_column_width(1, 14)?;
    sheet.set_column_width(2, 40)?;
    let mut r = 1u32;
    for (name, value, unit) in kpi_rows(k) {
        sheet.write_string(r, 0, name)?;
        match value {
            Some(v) => sheet.write_number(r, 1, (v * 1000.0).round() / 1000.0)?,
            None => sheet.write_string(r, 1, "n/a")?,
        };
        sheet.write_string(r, 2, unit)?;
        r += 1;
    }
    r += 1;
    for (c, h) in ["Layer", "Area [m²]", "Facilities"].iter().enumerate() {
        sheet.write_string_with_format(r, c as u16, *h, &bold)?;
    }
    for l in &k.layers {
        r += 1;
        sheet.write_string(r, 0, l.layer.as_str())?;
        sheet.write_number(r, 1, l.area_m2)?;
        sheet.write_number(r, 2, l.facilities as f64)?;
    }
    r += 2;
    for (c, h) in ["Below aisle width: facility", "Clearance [mm]", "Facility"]
        .iter()
        .enumerate()
    {
        sheet.write_string_with_format(r, c as u16, *h, &bold)?;
    }
    for p in &k.below_min_clearance {
        r += 1;
        sheet.write_string(r, 0, p.a.as_str())?;
        sheet.write_number(r, 1, p.clearance_m * 1000.0)?;
        sheet.write_string(r, 2, p.b.as_str())?;
    }
    Ok(())
}

/// The KPI table's rows: name, value (`None`: n/a) and unit.
fn kpi_rows(k: &Kpis) -> Vec<(&'static str, Option<f64>, String)> {
    let source = match &k.floor_source {
        super::FloorSource::Scan { file } => format!("scan hull of {file}"),
        super::FloorSource::LayoutExtent { margin_m } => {
            format!("layout extent + {margin_m} m (no scan)")
        }
    };
    vec![
        ("Facilities", Some(k.facilities as f64), String::new()),
        (
            "Occupied footprint area",
            Some(k.occupied_area_m2),
            "m²".into(),
        ),
        (
            "Usable floor area",
            Some(k.floor_area_m2),
            format!("m², {source}"),
        ),
        (
            "Floor utilisation",
            k.floor_utilisation.map(|u| u * 100.0),
            "%".into(),
        ),
        (
            "Aisle width checked",
            Some(k.min_clearance_setting_m * 1000.0),
            "mm".into(),
        ),
        (
            "Minimum clearance",
            k.min_clearance.as_ref().map(|c| c.clearance_m * 1000.0),
            k.min_clearance
                .as_ref()
                .map(|c| format!("mm, {} – {}", c.a, c.b))
                .unwrap_or_default(),
        ),
        (
            "Pairs below the aisle width",
            Some(k.below_min_clearance.len() as f64),
            String::new(),
        ),
    ]
}

pub(crate) fn status_name(s: scan2twin_geom::layout::Status) -> &'static str {
    use scan2twin_geom::layout::Status;
    match s {
        Status::Placed => "placed",
        Status::Uncertain => "uncertain",
        Status::Dummy => "dummy",
        Status::NotObserved => "not_observed",
        Status::Pending => "pending",
    }
}
