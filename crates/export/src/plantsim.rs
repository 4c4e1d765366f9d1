//! Tecnomatix Plant Simulation import: the layout as CSV and JSON, and a
//! generated SimTalk method that reads the CSV and creates and places one object
//! per facility, as the paper's SimTalk import does.
//!
//! A facility's type and name are its model's `type` and `display_name`
//! attributes; its class is the model's `plantsim_class` attribute when set,
//! else the map's class of its type (the CSV's `class` column, which the
//! method uses).
//!
//! Files (stem `layout` unless told otherwise): `layout.csv` (one line per
//! facility, millimetres and degrees, `,`-separated, `.` decimals, RFC 4180
//! quoting), `layout.json` (the same rows as JSON) and `layout_import.st`, the
//! method's source to paste into a Method object. The method maps each type
//! string to a class path from `[export] plantsim_classes` (looked up by name at
//! run time, falling back to `plantsim_default_class`), creates the object in a
//! frame, names it after the facility id (`F-0001` → `F_0001`), puts it at the
//! footprint centre and turns it. It is generated text: it has not been run in
//! Plant Simulation here, and its parser reads unquoted fields only (ids, model
//! and type names without commas).

use std::collections::BTreeSet;
use std::fmt::Write as _;

use serde::Serialize;

use super::plan::Facility;
use super::vistable::status_name;
use super::{Error, ExportFile, ExportSettings, Format, Prepared};

/// The CSV header, in column order.
pub const CSV_COLUMNS: [&str; 15] = [
    "facility",
    "model",
    "type",
    "class",
    "x_mm",
    "y_mm",
    "z_mm",
    "rotation_deg",
    "centre_x_mm",
    "centre_y_mm",
    "length_mm",
    "width_mm",
    "height_mm",
    "status",
    "name",
];

/// One row of `layout.csv` / `layout.json`.
#[derive(Debug, Clone, Serialize)]
struct Row<'a> {
    facility: &'a str,
    model: &'a str,
    #[serde(rename = "type")]
    kind: &'a str,
    class: &'a str,
    /// Model origin.
    position_mm: [f64; 3],
    rotation_deg: f64,
    /// Footprint centre, where the object is placed.
    centre_mm: [f64; 2],
    /// Length, width, height.
    size_mm: [f64; 3],
    status: &'static str,
    /// The model's `display_name` attribute, else the model name.
    name: &'a str,
}

#[derive(Serialize)]
struct JsonFile<'a> {
    units: &'static str,
    scan: &'a str,
    facilities: Vec<Row<'a>>,
}

/// The three files of a prepared layout.
pub fn write(
    prepared: &Prepared<'_>,
    stem: &str,
    settings: &ExportSettings,
) -> Result<Vec<ExportFile>, Error> {
    let rows: Vec<Row<'_>> = prepared
        .resolved
        .facilities
        .iter()
        .map(|f| row(f, settings))
        .collect();
    let json = JsonFile {
        units: "mm",
        scan: &prepared.layout.scan.file,
        facilities: rows.clone(),
    };
    let mut json_text = serde_json::to_string_pretty(&json).map_err(|e| Error::Write {
        format: Format::Plantsim,
        detail: e.to_string(),
    })?;
    json_text.push('\n');
    let csv_name = format!("{stem}.csv");
    let kinds: BTreeSet<&str> = rows.iter().map(|r| r.kind).collect();
    Ok(vec![
        ExportFile {
            name: csv_name.clone(),
            media_type: "text/csv",
            bytes: csv(&rows).into_bytes(),
        },
        ExportFile {
            name: format!("{stem}.json"),
            media_type: "application/json",
            bytes: json_text.into_bytes(),
        },
        ExportFile {
            name: format!("{stem}_import.st"),
            media_type: "text/plain",
            bytes: simtalk(&csv_name, &kinds, settings).into_bytes(),
        },
    ])
}

fn row<'a>(f: &'a Facility, settings: &'a ExportSettings) -> Row<'a> {
    let p = &f.placement;
    let mm = |v: f64| (v * 1000.0 * 10.0).round() / 10.0;
    Row {
        facility: &p.facility,
        model: &p.model,
        kind: &f.kind,
        class: f
            .plantsim_class
            .as_deref()
            .unwrap_or_else(|| settings.plantsim_class(&f.kind)),
        position_mm: p.position_mm.map(|v| (v * 10.0).round() / 10.0),
        rotation_deg: (p.yaw_deg * 100.0).round() / 100.0,
        centre_mm: f.footprint.centre.map(mm),
        size_mm: [
            mm(f.footprint.length_m),
            mm(f.footprint.width_m),
            mm(p.extent_m[2]),
        ],
        status: status_name(p.status),
        name: &f.display_name,
    }
}

fn csv(rows: &[Row<'_>]) -> String {
    let mut out = CSV_COLUMNS.join(",");
    out.push('\n');
    for r in rows {
        let texts = [r.facility, r.model, r.kind, r.class].map(quote);
        let nums = [
            r.position_mm[0],
            r.position_mm[1],
            r.position_mm[2],
            r.rotation_deg,
            r.centre_mm[0],
            r.centre_mm[1],
            r.size_mm[0],
            r.size_mm[1],
            r.size_mm[2],
        ];
        let nums: Vec<String> = nums.iter().map(|v| format!("{v:.1}")).collect();
        let _ = writeln!(
            out,
            "{},{},{},{}",
            texts.join(","),
            nums.join(","),
            r.status,
            quote(r.name)
        );
    }
    out
}

/// RFC 4180: quote a field holding a separator, a quote or a line break.
fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A SimTalk string literal's content (no quotes or line breaks inside).
fn literal(s: &str) -> String {
    s.replace(['"', '\n', '\r'], "'")
}

/// The `switch Kind` cases: every configured type and every type of the layout.
fn class_cases(kinds: &BTreeSet<&str>, settings: &ExportSettings) -> String {
    let mut all: BTreeSet<&str> = settings
        .plantsim_classes
        .keys()
        .map(String::as_str)
        .collect();
    all.extend(kinds.iter().copied());
    per_kind(&all, settings, |kind, class| {
        format!("\tcase \"{kind}\"\n\t\tClassPath := \"{class}\"")
    })
}

/// The method's comment lines naming the class of each type in the layout.
fn class_doc(kinds: &BTreeSet<&str>, settings: &ExportSettings) -> String {
    per_kind(kinds, settings, |kind, class| {
        format!("--   {kind} -> {class}")
    })
}

/// One line per kind, from the kind and its class (both as SimTalk literals).
fn per_kind(
    kinds: &BTreeSet<&str>,
    settings: &ExportSettings,
    line: impl Fn(&str, &str) -> String,
) -> String {
    let mut out = String::new();
    for kind in kinds {
        let class = settings.plantsim_class(kind);
        let _ = writeln!(out, "{}", line(&literal(kind), &literal(class)));
    }
    out
}

/// The SimTalk 2.0 method that reads `csv_name` and builds the layout.
fn simtalk(csv_name: &str, kinds: &BTreeSet<&str>, settings: &ExportSettings) -> String {
    let map = class_cases(kinds, settings);
    let doc = class_doc(kinds, settings);
    format!(
        r#"-- scan2twin: creates and places the facilities of a scanned layout.
-- Paste into a Method object and call it, e.g. layout_import("C:\\plant\\{csv}", .Models.Frame).
-- Reads {csv} (written with this method; columns: {columns}).
-- Types in this layout and their classes:
{doc}-- Each object is named after its facility id (F-0001 -> F_0001), placed at the
-- footprint centre (x right, y up in the hall; a 2D frame's y points down),
-- scaled by PxPerM pixels per metre, and turned by rotation_deg.
param Path: string := "{csv}", Frame: object := self.~.Location
var PxPerM: real := 20
var File: object
var Line, Kind, ClassPath, Name: string
var Fields: list[string]
var Cls, Obj: object
var X, Y, Rotation: real
File := .InformationFlow.FileInterface.createObject(Frame, 0, 0)
File.FileName := Path
File.open
Line := File.readLn -- the header
while not File.EOF loop
	Line := File.readLn
	if strLen(Line) > 0 then
		Fields := []
		while pos(",", Line) > 0 loop
			Fields.append(copy(Line, 1, pos(",", Line) - 1))
			Line := omit(Line, 1, pos(",", Line))
		end
		Fields.append(Line)
		Kind := Fields[3]
		switch Kind
{map}		else
			ClassPath := "{default}"
		end
		if strLen(Fields[4]) > 0 then
			ClassPath := Fields[4] -- the model's own class (plantsim_class attribute) or the map's
		end
		Cls := str_to_obj(ClassPath)
		if Cls = void then
			Cls := str_to_obj("{default}")
		end
		Name := Fields[1]
		while pos("-", Name) > 0 loop
			Name := copy(Name, 1, pos("-", Name) - 1) + "_" + omit(Name, 1, pos("-", Name))
		end
		X := str_to_num(Fields[9]) / 1000
		Y := str_to_num(Fields[10]) / 1000
		Rotation := str_to_num(Fields[8])
		Obj := Cls.createObject(Frame, round(X * PxPerM), round(-Y * PxPerM), Name)
		Obj.rotateObject(Rotation)
	end
end
File.close
File.deleteObject
"#,
        csv = literal(csv_name),
        columns = CSV_COLUMNS.join(","),
        default = literal(&settings.plantsim_default_class),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_with_separators_are_quoted() {
        assert_eq!(quote("F-0001"), "F-0001");
        assert_eq!(quote("a,\"b\""), "\"a,\"\"b\"\"\"");
    }

    #[test]
    fn the_method_maps_every_type_and_reads_its_csv() {
        let settings = ExportSettings::default();
        let kinds: BTreeSet<&str> = ["conveyor", "press"].into_iter().collect();
        let m = simtalk("hall.csv", &kinds, &settings);
        assert!(m.contains("param Path: string := \"hall.csv\""));
        assert!(m.contains("case \"conveyor\"\n\t\tClassPath := \".MaterialFlow.Conveyor\""));
        assert!(m.contains("case \"press\"\n\t\tClassPath := \".MaterialFlow.SingleProc\""));
    }
}
