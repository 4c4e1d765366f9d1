//! Output a person can read: a plain-text table on a terminal, the JSON that
//! scripts read otherwise (`--json`, or stdout piped or redirected).

use std::io::IsTerminal;

use comfy_table::{presets, CellAlignment, Table};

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

/// Left-aligned text columns, right-aligned numbers, two spaces between, no
/// borders; widths are display widths (comfy-table), so names in CJK or with
/// combining accents line up too. Trailing blanks are trimmed from each line.
pub fn render(header: &[&str], rows: &[Vec<String>], numeric: &[bool]) -> String {
    let mut table = Table::new();
    table.load_preset(presets::NOTHING);
    table.set_header(header.to_vec());
    for row in rows {
        table.add_row(row.clone());
    }
    let last = header.len().saturating_sub(1);
    for (i, column) in table.column_iter_mut().enumerate() {
        // The two spaces between columns are the left column's right padding.
        column.set_padding((0, if i < last { 2 } else { 0 }));
        if numeric.get(i).copied().unwrap_or(false) {
            column.set_cell_alignment(CellAlignment::Right);
        }
    }
    let mut out = String::new();
    for line in table.lines() {
        out.push_str(line.trim_end());
        out.push('\n');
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

    #[test]
    fn wide_characters_count_by_display_width() {
        // "プレス" is three characters but six columns wide.
        let t = render(
            &["NAME", "N"],
            &[
                vec!["プレス".into(), "1".into()],
                vec!["press".into(), "22".into()],
            ],
            &[false, true],
        );
        assert_eq!(t, "NAME     N\nプレス   1\npress   22\n");
    }
}
