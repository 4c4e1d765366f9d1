//! A planned layout from a visTABLE XLSX (calamine): the sheet `Layout` as
//! `export --format vistable` writes it (else the workbook's first sheet), the
//! header in its first non-blank row, one facility per row after it. Row
//! numbers in messages are the spreadsheet's own (1 = the first row).

use std::path::Path;

use calamine::{open_workbook, Data, Reader, Xlsx};

use super::plan::{Plan, PlanError, PlanFormat, PlanOptions};
use super::table::{facilities, Cell};

/// The sheet `export --format vistable` writes the facilities to.
pub const SHEET: &str = "Layout";

pub(crate) fn read(path: &Path, options: &PlanOptions) -> Result<Plan, PlanError> {
    let mut book: Xlsx<_> = open_workbook(path)
        .map_err(|e| PlanError::bad(path, format!("not a readable XLSX workbook: {e}")))?;
    let names = book.sheet_names();
    let sheet = names
        .iter()
        .find(|n| n.eq_ignore_ascii_case(SHEET))
        .or_else(|| names.first())
        .cloned()
        .ok_or_else(|| PlanError::bad(path, "the workbook has no sheet"))?;
    let range = book
        .worksheet_range(&sheet)
        .map_err(|e| PlanError::bad(path, format!("sheet {sheet:?}: {e}")))?;
    let first_row = range.start().map(|(r, _)| r as usize).unwrap_or(0);
    let first_col = range.start().map(|(_, c)| c as usize).unwrap_or(0);
    let mut rows = range.rows().enumerate().map(|(i, cells)| {
        let mut row = vec![Cell::Empty; first_col];
        row.extend(cells.iter().map(cell));
        (first_row + i + 1, row)
    });
    let header = rows
        .by_ref()
        .find(|(_, cells)| cells.iter().any(|c| *c != Cell::Empty))
        .map(|(_, cells)| cells)
        .ok_or_else(|| PlanError::bad(path, format!("sheet {sheet:?} is empty")))?;
    let (unit, facilities) = facilities(path, &header, rows, options).map_err(|e| match e {
        PlanError::Bad { file, detail } => PlanError::Bad {
            file,
            detail: format!("sheet {sheet:?}, {detail}"),
        },
        other => other,
    })?;
    Ok(Plan {
        file: path.to_path_buf(),
        format: PlanFormat::Vistable,
        unit,
        facilities,
    })
}

fn cell(d: &Data) -> Cell {
    match d {
        Data::Empty => Cell::Empty,
        Data::Int(v) => Cell::Number(*v as f64),
        Data::Float(v) => Cell::Number(*v),
        Data::Bool(b) => Cell::Text(b.to_string()),
        Data::String(s) | Data::DateTimeIso(s) | Data::DurationIso(s) => Cell::Text(s.clone()),
        Data::DateTime(t) => Cell::Number(t.as_f64()),
        Data::Error(e) => Cell::Text(format!("#{e:?}")),
    }
}
