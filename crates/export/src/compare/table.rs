//! Planned facilities from a table with named columns: the visTABLE sheet and
//! the Plant Simulation CSV share this.
//!
//! Columns are found by name, case-insensitive, with the unit in brackets,
//! parentheses or after an underscore: `X [mm]`, `x_mm`, `Rotation [°]`,
//! `rotation_deg`. Needed: model, x, y; optional: id (`ID`, `facility`), z,
//! rotation (degrees, or `rad`), length, width, height. A length column's unit
//! is its header's (`mm`, `cm`, `m`, `in`, `ft`), else millimetres; the plan
//! options' unit overrides every one. Blank rows are skipped; a bad cell is an
//! error naming its row and column.

use std::path::Path;

use scan2twin_geom::units::LengthUnit;

use super::plan::{planned_pose, unit_of, PlanError, PlanOptions, PlannedFacility};

/// A cell as read.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Cell {
    Empty,
    Number(f64),
    Text(String),
}

impl Cell {
    fn text(&self) -> Option<String> {
        match self {
            Cell::Empty => None,
            Cell::Number(v) => Some(format!("{v}")),
            Cell::Text(t) => Some(t.trim().to_string()).filter(|t| !t.is_empty()),
        }
    }

    fn number(&self) -> Result<Option<f64>, String> {
        match self {
            Cell::Empty => Ok(None),
            Cell::Number(v) if v.is_finite() => Ok(Some(*v)),
            Cell::Number(v) => Err(format!("{v} is not a finite number")),
            Cell::Text(t) if t.trim().is_empty() => Ok(None),
            Cell::Text(t) => match t.trim().parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(Some(v)),
                _ => Err(format!("{t:?} is not a number")),
            },
        }
    }
}

/// A column: where it is, its header and its unit (metres or radians per unit).
#[derive(Debug, Clone)]
struct Column {
    index: usize,
    header: String,
    scale: f64,
}

/// The columns of a header row.
#[derive(Debug, Default)]
struct Columns {
    id: Option<Column>,
    model: Option<Column>,
    xyz: [Option<Column>; 3],
    rotation: Option<Column>,
    size: [Option<Column>; 3],
}

/// The base name and the unit of a header: `X [mm]` → (`x`, `mm`).
fn split_header(h: &str) -> (String, Option<String>) {
    let h = h.trim().to_lowercase();
    for (open, close) in [('[', ']'), ('(', ')')] {
        if let (Some(a), true) = (h.rfind(open), h.ends_with(close)) {
            return (
                h[..a].trim().to_string(),
                Some(h[a + 1..h.len() - 1].trim().to_string()),
            );
        }
    }
    if let Some((base, unit)) = h.rsplit_once('_') {
        if ["mm", "cm", "m", "in", "ft", "deg", "rad"].contains(&unit) {
            return (base.to_string(), Some(unit.to_string()));
        }
    }
    (h, None)
}

fn columns(
    path: &Path,
    header: &[Cell],
    options: &PlanOptions,
) -> Result<(Columns, LengthUnit), PlanError> {
    let mut cols = Columns::default();
    let mut plan_unit = None;
    for (index, cell) in header.iter().enumerate() {
        let Some(text) = cell.text() else { continue };
        let (base, unit) = split_header(&text);
        let length_unit = match unit.as_deref() {
            Some(u) => u.parse::<LengthUnit>().ok(),
            None => None,
        };
        let unit = unit_of(options, length_unit);
        let length = Column {
            index,
            header: text.clone(),
            scale: unit.metres(),
        };
        let slot = match base.as_str() {
            "id" | "facility" | "facility id" => &mut cols.id,
            "model" => &mut cols.model,
            "x" => {
                plan_unit = Some(unit);
                &mut cols.xyz[0]
            }
            "y" => &mut cols.xyz[1],
            "z" => &mut cols.xyz[2],
            "length" => &mut cols.size[0],
            "width" => &mut cols.size[1],
            "height" => &mut cols.size[2],
            "rotation" | "rot" | "yaw" => {
                let scale = if text.to_lowercase().contains("rad") {
                    1f64.to_degrees()
                } else {
                    1.0
                };
                cols.rotation = Some(Column { scale, ..length });
                continue;
            }
            _ => continue,
        };
        if slot.is_none() {
            *slot = Some(length);
        }
    }
    for (name, col) in [
        ("model", &cols.model),
        ("x", &cols.xyz[0]),
        ("y", &cols.xyz[1]),
    ] {
        if col.is_none() {
            return Err(PlanError::bad(
                path,
                format!("no {name} column in the header row"),
            ));
        }
    }
    Ok((cols, plan_unit.unwrap_or(LengthUnit::Mm)))
}

/// The planned facilities of a table: `rows` are (row number, cells) after the header.
pub(crate) fn facilities(
    path: &Path,
    header: &[Cell],
    rows: impl IntoIterator<Item = (usize, Vec<Cell>)>,
    options: &PlanOptions,
) -> Result<(LengthUnit, Vec<PlannedFacility>), PlanError> {
    let (cols, unit) = columns(path, header, options)?;
    let mut out = Vec::new();
    for (row_no, cells) in rows {
        if cells.iter().all(|c| c.text().is_none()) {
            continue;
        }
        let cell = |c: &Column| cells.get(c.index).cloned().unwrap_or(Cell::Empty);
        let number = |c: &Option<Column>| -> Result<Option<f64>, PlanError> {
            let Some(c) = c else { return Ok(None) };
            cell(c)
                .number()
                .map(|v| v.map(|v| v * c.scale))
                .map_err(|e| {
                    PlanError::bad(path, format!("row {row_no}, column {:?}: {e}", c.header))
                })
        };
        let model = cols
            .model
            .as_ref()
            .and_then(|c| cell(c).text())
            .ok_or_else(|| PlanError::bad(path, format!("row {row_no}: no model")))?;
        let mut xyz = [0.0; 3];
        for k in 0..3 {
            match (number(&cols.xyz[k])?, k) {
                (Some(v), _) => xyz[k] = v,
                (None, 2) => {}
                (None, _) => {
                    return Err(PlanError::bad(
                        path,
                        format!("row {row_no}: no {} coordinate", ["x", "y"][k]),
                    ))
                }
            }
        }
        let yaw_deg = number(&cols.rotation)?.unwrap_or(0.0);
        let size = [
            number(&cols.size[0])?,
            number(&cols.size[1])?,
            number(&cols.size[2])?,
        ];
        let extent_m = match size {
            [Some(l), Some(w), h] => Some([l, w, h.unwrap_or(0.0)]),
            _ => None,
        };
        out.push(PlannedFacility {
            facility: cols.id.as_ref().and_then(|c| cell(c).text()),
            model,
            pose: planned_pose(xyz, yaw_deg),
            extent_m,
            source: format!("row {row_no}"),
        });
    }
    Ok((unit, out))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(v: &[&str]) -> Vec<Cell> {
        v.iter().map(|s| Cell::Text(s.to_string())).collect()
    }

    #[test]
    fn headers_give_names_and_units() {
        assert_eq!(split_header("X [mm]"), ("x".into(), Some("mm".into())));
        assert_eq!(
            split_header("rotation_deg"),
            ("rotation".into(), Some("deg".into()))
        );
        assert_eq!(split_header("Model"), ("model".into(), None));
        assert_eq!(
            split_header("centre_x_mm"),
            ("centre_x".into(), Some("mm".into()))
        );
    }

    #[test]
    fn a_table_in_metres_reads_and_a_bad_cell_names_its_row() {
        let header = text(&["ID", "Model", "X [m]", "Y [m]", "Rotation [°]"]);
        let rows = vec![
            (2, text(&["F-0001", "press", "1.5", "2", "90"])),
            (3, text(&["", "", "", "", ""])),
            (4, text(&["", "lathe", "3", "4", ""])),
        ];
        let p = Path::new("plan.xlsx");
        let (unit, fs) = facilities(p, &header, rows, &PlanOptions::default()).unwrap();
        assert_eq!(unit, LengthUnit::M);
        assert_eq!(fs.len(), 2);
        assert_eq!(fs[0].facility.as_deref(), Some("F-0001"));
        assert!((fs[0].pose.translation()[0] - 1.5).abs() < 1e-12);
        assert!((fs[0].pose.yaw_deg() - 90.0).abs() < 1e-9);
        assert_eq!(
            (fs[1].facility.as_deref(), fs[1].source.as_str()),
            (None, "row 4")
        );
        let bad = vec![(7, text(&["F-1", "press", "abc", "2", "0"]))];
        let err = facilities(p, &header, bad, &PlanOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("plan.xlsx") && err.contains("row 7") && err.contains("X [m]"),
            "{err}"
        );
        let err = facilities(p, &text(&["ID", "X"]), vec![], &PlanOptions::default()).unwrap_err();
        assert!(err.to_string().contains("no model column"), "{err}");
    }
}
