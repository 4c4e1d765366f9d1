//! A planned layout from the Plant Simulation files of `export --format
//! plantsim`: the CSV (RFC 4180: `,`-separated, `"`-quoted fields, `.`
//! decimals, a header row; `x_mm`, `rotation_deg`, … name their units) or the
//! JSON beside it (`{"units": "mm", "facilities": [{facility, model,
//! position_mm, rotation_deg, size_mm}]}`). Line numbers count from 1 (the header).

use std::path::Path;

use scan2twin_geom::units::LengthUnit;

use super::plan::{
    planned_pose, unit_of, Plan, PlanError, PlanFormat, PlanOptions, PlannedFacility,
};
use super::table::{facilities, Cell};

pub(crate) fn read(path: &Path, bytes: &[u8], options: &PlanOptions) -> Result<Plan, PlanError> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| PlanError::bad(path, format!("not UTF-8 text at byte {}", e.valid_up_to())))?;
    let records = parse(text)
        .map_err(|(line, detail)| PlanError::bad(path, format!("line {line}: {detail}")))?;
    let mut rows = records.into_iter();
    let (_, header) = rows
        .next()
        .ok_or_else(|| PlanError::bad(path, "empty file: no header line"))?;
    let to_cells = |fields: Vec<String>| fields.into_iter().map(Cell::Text).collect::<Vec<_>>();
    let (unit, facilities) = facilities(
        path,
        &to_cells(header),
        rows.map(|(line, fields)| (line, to_cells(fields))),
        options,
    )
    .map_err(|e| match e {
        PlanError::Bad { file, detail } => PlanError::Bad {
            file,
            detail: detail.replacen("row", "line", 1),
        },
        other => other,
    })?;
    Ok(Plan {
        file: path.to_path_buf(),
        format: PlanFormat::Plantsim,
        unit,
        facilities,
    })
}

/// A record: the line it starts on and its fields.
type Record = (usize, Vec<String>);

/// RFC 4180 records (a quoted field may span lines); an error is (line, what).
fn parse(text: &str) -> Result<Vec<Record>, (usize, String)> {
    let mut records = Vec::new();
    let (mut fields, mut field) = (Vec::new(), String::new());
    let (mut quoted, mut line, mut start) = (false, 1usize, 1usize);
    let mut chars = text.trim_start_matches('\u{feff}').chars().peekable();
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            (true, '"') => quoted = false,
            (false, '"') if field.is_empty() => quoted = true,
            (false, '"') => return Err((line, "a quote inside an unquoted field".into())),
            (false, ',') => fields.push(std::mem::take(&mut field)),
            (false, '\r') => {}
            (false, '\n') => {
                fields.push(std::mem::take(&mut field));
                records.push((start, std::mem::take(&mut fields)));
                line += 1;
                start = line;
            }
            (_, c) => {
                if c == '\n' {
                    line += 1;
                }
                field.push(c);
            }
        }
    }
    if quoted {
        return Err((start, "a quoted field is not closed".into()));
    }
    if !field.is_empty() || !fields.is_empty() {
        fields.push(field);
        records.push((start, fields));
    }
    Ok(records)
}

/// The Plant Simulation JSON: `facilities` with `position_mm` and `rotation_deg`.
pub(crate) fn from_plantsim_json(
    path: &Path,
    value: &serde_json::Value,
    options: &PlanOptions,
) -> Result<Plan, PlanError> {
    let stated = value
        .get("units")
        .and_then(|u| u.as_str())
        .and_then(|u| u.parse::<LengthUnit>().ok());
    let unit = unit_of(options, stated);
    let list = value["facilities"]
        .as_array()
        .ok_or_else(|| PlanError::bad(path, "\"facilities\" is not a list"))?;
    let mut out = Vec::new();
    for (i, f) in list.iter().enumerate() {
        let bad = |what: &str| PlanError::bad(path, format!("facilities[{i}]: {what}"));
        let model = f["model"].as_str().ok_or_else(|| bad("no \"model\""))?;
        let number = |v: &serde_json::Value| v.as_f64().filter(|x| x.is_finite());
        let pos = f["position_mm"]
            .as_array()
            .ok_or_else(|| bad("no \"position_mm\" list"))?;
        let mut xyz = [0.0; 3];
        for (k, v) in pos.iter().take(3).enumerate() {
            xyz[k] = number(v)
                .ok_or_else(|| bad("position_mm holds a value that is not a number"))?
                * unit.metres();
        }
        let size = f["size_mm"].as_array().and_then(|s| {
            let v: Vec<f64> = s
                .iter()
                .filter_map(number)
                .map(|x| x * unit.metres())
                .collect();
            (v.len() == 3).then(|| [v[0], v[1], v[2]])
        });
        out.push(PlannedFacility {
            facility: f["facility"]
                .as_str()
                .filter(|s| !s.trim().is_empty())
                .map(str::to_string),
            model: model.to_string(),
            pose: planned_pose(xyz, number(&f["rotation_deg"]).unwrap_or(0.0)),
            extent_m: size,
            source: format!("facilities[{i}]"),
        });
    }
    Ok(Plan {
        file: path.to_path_buf(),
        format: PlanFormat::Plantsim,
        unit,
        facilities: out,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quoted_fields_hold_commas_quotes_and_newlines() {
        let r = parse("a,b\n\"x, y\",\"say \"\"hi\"\"\"\n\"two\nlines\",3\n").unwrap();
        assert_eq!(r.len(), 3);
        assert_eq!(r[1].1, vec!["x, y".to_string(), "say \"hi\"".to_string()]);
        assert_eq!((r[2].0, r[2].1[0].as_str()), (3, "two\nlines"));
        assert!(parse("a,\"b\n").is_err());
    }

    #[test]
    fn the_plantsim_csv_reads_in_millimetres() {
        let csv = "facility,model,type,class,x_mm,y_mm,z_mm,rotation_deg,centre_x_mm,centre_y_mm,length_mm,width_mm,height_mm,status,name\n\
                   F-0001,press,press,.MaterialFlow.SingleProc,1500.0,2000.0,0.0,90.00,1500.0,2000.0,2000.0,1000.0,1500.0,placed,Press\n";
        let plan = read(Path::new("p.csv"), csv.as_bytes(), &PlanOptions::default()).unwrap();
        let f = &plan.facilities[0];
        assert_eq!(plan.unit, LengthUnit::Mm);
        assert!(
            (f.pose.translation()[1] - 2.0).abs() < 1e-12 && (f.pose.yaw_deg() - 90.0).abs() < 1e-9
        );
        assert_eq!(f.extent_m, Some([2.0, 1.0, 1.5]));
        let err = read(
            Path::new("p.csv"),
            b"facility,model,x_mm,y_mm\nF-1,press,1,oops\n",
            &PlanOptions::default(),
        )
        .unwrap_err();
        assert!(err.to_string().contains("line 2"), "{err}");
    }
}
