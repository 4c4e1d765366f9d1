//! Output a person can read: a plain-text table on a terminal, the JSON that
//! scripts read otherwise (`--json`, or stdout piped or redirected).

use std::io::IsTerminal;

use scan2twin::layout::Diff;
use scan2twin::library::{FilterMatch, ModelRecord};

/// Whether to print JSON: asked for, or stdout is not a terminal (a pipe, a file).
/// `SCAN2TWIN_TABLE=1` forces the table (for tests and `| less -S`).
pub fn wants_json(asked: bool) -> bool {
    if asked {
        return true;
    }
    if std::env::var_os("SCAN2TWIN_TABLE").is_some_and(|v| v == "1") {
        return false;
    }
    !std::io::stdout().is_terminal()
}

/// Left-aligned text columns, right-aligned numbers, two spaces between.
pub fn render(header: &[&str], rows: &[Vec<String>], numeric: &[bool]) -> String {
    let mut widths: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for row in rows {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let line = |cells: Vec<&str>| -> String {
        let mut out = String::new();
        for (i, (cell, w)) in cells.iter().zip(&widths).enumerate() {
            if i > 0 {
                out.push_str("  ");
            }
            let pad = w.saturating_sub(cell.chars().count());
            if numeric.get(i).copied().unwrap_or(false) {
                out.push_str(&" ".repeat(pad));
                out.push_str(cell);
            } else {
                out.push_str(cell);
                out.push_str(&" ".repeat(pad));
            }
        }
        out.trim_end().to_string() + "\n"
    };
    let mut out = line(header.to_vec());
    for row in rows {
        out.push_str(&line(row.iter().map(String::as_str).collect()));
    }
    out
}

const MODEL_HEADER: &[&str] = &[
    "ID",
    "NAME",
    "UNIT",
    "LENGTH_M",
    "WIDTH_M",
    "HEIGHT_M",
    "TRIANGLES",
    "TAGS",
];
const MODEL_NUMERIC: &[bool] = &[true, false, false, true, true, true, true, false];

fn model_row(m: &ModelRecord) -> Vec<String> {
    let mut name = m.name.clone();
    if m.retired {
        name.push_str(" (retired)");
    }
    vec![
        m.id.to_string(),
        name,
        m.unit.clone(),
        format!("{:.3}", m.length_m),
        format!("{:.3}", m.width_m),
        format!("{:.3}", m.height_m),
        m.triangles.to_string(),
        m.tags.join(","),
    ]
}

/// `library list` as a table.
pub fn models(models: &[ModelRecord]) -> String {
    if models.is_empty() {
        return "no models\n".into();
    }
    let rows: Vec<_> = models.iter().map(model_row).collect();
    render(MODEL_HEADER, &rows, MODEL_NUMERIC)
}

/// `library filter` as a table: the models with their deviation from the filter.
pub fn matches(matches: &[FilterMatch]) -> String {
    if matches.is_empty() {
        return "no model matches the filter\n".into();
    }
    let mut header = MODEL_HEADER.to_vec();
    header.push("DEVIATION");
    let mut numeric = MODEL_NUMERIC.to_vec();
    numeric.push(true);
    let rows: Vec<_> = matches
        .iter()
        .map(|m| {
            let mut row = model_row(&m.model);
            row.push(format!("{:.3}", m.deviation));
            row
        })
        .collect();
    render(&header, &rows, &numeric)
}

/// `diff` as a table: one row per change, then the facilities left alone.
pub fn diff(d: &Diff) -> String {
    let opt = |v: Option<f64>, digits: usize| v.map_or("-".into(), |v| format!("{v:.digits$}"));
    let rows: Vec<_> = d
        .changes
        .iter()
        .map(|c| {
            let kind = serde_json::to_value(c.kind)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default();
            let model = match &c.model_before {
                Some(before) => format!("{before} -> {}", c.model),
                None => c.model.clone(),
            };
            vec![
                c.facility.clone(),
                kind,
                model,
                opt(c.translation_m, 3),
                opt(c.rotation_deg, 1),
            ]
        })
        .collect();
    let mut out = format!("{} -> {}\n", d.from, d.to);
    if rows.is_empty() {
        out.push_str("no changes\n");
    } else {
        out.push_str(&render(
            &["FACILITY", "CHANGE", "MODEL", "MOVED_M", "TURNED_DEG"],
            &rows,
            &[false, false, false, true, true],
        ));
    }
    out.push_str(&format!("unchanged: {}\n", list_or_none(&d.unchanged)));
    if !d.not_observed.is_empty() {
        out.push_str(&format!("not observed: {}\n", d.not_observed.join(" ")));
    }
    out
}

fn list_or_none(ids: &[String]) -> String {
    if ids.is_empty() {
        "none".into()
    } else {
        ids.join(" ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_line_up_and_numbers_align_right() {
        let t = render(
            &["ID", "NAME"],
            &[
                vec!["1".into(), "press".into()],
                vec!["12".into(), "x".into()],
            ],
            &[true, false],
        );
        assert_eq!(t, "ID  NAME\n 1  press\n12  x\n");
    }
}
