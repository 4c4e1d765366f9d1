//! The floor plan's frame: the SVG document around the plan, its title with the
//! KPIs, the metre grid, the legend (statuses, changes, floor, aisle check and
//! the facility list), the scale bar and the north arrow.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::floor::FloorSource;
use super::svg_draw::{change_colour, dash_attr, escape, open_document, status_style, View, FONT};
use super::Prepared;
use scan2twin_geom::layout::{ChangeKind, Status};

const LEGEND_W: f64 = 330.0;
const LINE_H: f64 = 22.0;
/// Facilities listed by name in the legend; the rest are counted.
const MAX_LISTED: usize = 40;

/// A "nice" step (1, 2 or 5 × 10ⁿ metres) at least `min_px` long.
fn nice_step_m(px_per_m: f64, min_px: f64) -> f64 {
    let raw = min_px / px_per_m;
    let mag = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|k| k * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag)
}

/// Light grid lines with coordinates in metres along the bottom and left edges.
pub(crate) fn grid(out: &mut String, view: &View) {
    let step = nice_step_m(view.px_per_m, 70.0);
    let (bottom, right) = (view.top + view.height_px(), view.left + view.width_px());
    out.push_str("<g stroke=\"#E2E2E2\" stroke-width=\"1\">\n");
    let mut labels = String::new();
    let mut x = (view.min[0] / step).ceil() * step;
    while x <= view.max[0] {
        let (px, _) = view.px([x, 0.0]);
        let _ = writeln!(
            out,
            r#"<line x1="{px:.1}" y1="{:.1}" x2="{px:.1}" y2="{bottom:.1}"/>"#,
            view.top
        );
        let _ = writeln!(
            labels,
            r#"<text x="{px:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            bottom + 14.0,
            metres(x)
        );
        x += step;
    }
    let mut y = (view.min[1] / step).ceil() * step;
    while y <= view.max[1] {
        let (_, py) = view.px([0.0, y]);
        let _ = writeln!(
            out,
            r#"<line x1="{:.1}" y1="{py:.1}" x2="{right:.1}" y2="{py:.1}"/>"#,
            view.left
        );
        let _ = writeln!(
            labels,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            view.left - 5.0,
            py + 4.0,
            metres(y)
        );
        y += step;
    }
    out.push_str("</g>\n");
    let _ = writeln!(
        out,
        r##"<g font-family="{FONT}" font-size="11" fill="#888888">{labels}</g>"##
    );
}

fn metres(v: f64) -> String {
    let v = if v.abs() < 1e-9 { 0.0 } else { v };
    if (v - v.round()).abs() < 1e-6 {
        format!("{v:.0} m")
    } else {
        format!("{v:.1} m")
    }
}

/// The whole document: title, plan `body`, legend, scale bar, north arrow.
pub(crate) fn wrap(
    prepared: &Prepared<'_>,
    view: &View,
    body: &str,
    marks: &BTreeMap<&str, ChangeKind>,
) -> String {
    let (plan_w, plan_h) = (view.width_px(), view.height_px());
    let mut legend = String::new();
    let legend_h = legend_panel(
        &mut legend,
        prepared,
        view.left + plan_w + 40.0,
        view.top,
        marks,
    );
    let width = view.left + plan_w + 40.0 + LEGEND_W + 20.0;
    let height = (view.top + plan_h + 80.0).max(view.top + legend_h + 20.0);
    let mut out = String::new();
    open_document(&mut out, width, height);
    title(&mut out, prepared, view.left);
    out.push_str(body);
    scale_bar(&mut out, view, view.top + plan_h + 48.0);
    north_arrow(&mut out, view.left + plan_w - 28.0, view.top + 16.0);
    out.push_str(&legend);
    out.push_str("</svg>\n");
    out
}

fn title(out: &mut String, prepared: &Prepared<'_>, x: f64) {
    let k = &prepared.kpis;
    let scan = std::path::Path::new(&prepared.layout.scan.file)
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "layout".into());
    let _ = writeln!(
        out,
        r##"<text x="{x:.1}" y="34" font-family="{FONT}" font-size="22" font-weight="bold" fill="#111111">Floor plan · {}</text>"##,
        escape(&scan)
    );
    let util = k
        .floor_utilisation
        .map(|u| format!("{:.1} %", 100.0 * u))
        .unwrap_or_else(|| "n/a".into());
    let clearance = match &k.min_clearance {
        Some(c) => format!("min. clearance {:.2} m ({} – {})", c.clearance_m, c.a, c.b),
        None => "min. clearance n/a".into(),
    };
    let flagged = k.below_min_clearance.len();
    // Objects seen once are not facilities yet (the daemon's summary says the same).
    let pending = prepared
        .layout
        .placements
        .iter()
        .filter(|p| p.status == scan2twin_geom::layout::Status::Pending)
        .count();
    let counted = match pending {
        0 => format!("{} facilities", k.facilities),
        n => format!(
            "{} facilities and {n} pending",
            k.facilities.saturating_sub(n)
        ),
    };
    let _ = writeln!(
        out,
        r##"<text x="{x:.1}" y="60" font-family="{FONT}" font-size="15" fill="#222222">{counted} · floor utilisation {util} ({:.1} of {:.1} m²) · {} · <tspan fill="{}" font-weight="bold">{flagged} pair{} below {:.2} m</tspan></text>"##,
        k.occupied_area_m2,
        k.floor_area_m2,
        escape(&clearance),
        if flagged > 0 { "#D62728" } else { "#2CA02C" },
        if flagged == 1 { "" } else { "s" },
        k.min_clearance_setting_m
    );
    let source = match &k.floor_source {
        FloorSource::Scan { .. } => {
            "usable floor = scanned hall outline (convex hull of the scan)".to_string()
        }
        FloorSource::LayoutExtent { margin_m } => {
            format!("usable floor = layout extent + {margin_m:.2} m (scan not readable)")
        }
    };
    let _ = writeln!(
        out,
        r##"<text x="{x:.1}" y="80" font-family="{FONT}" font-size="12" fill="#777777">{} · north = site +y · grid and scale in metres</text>"##,
        escape(&source)
    );
}

fn scale_bar(out: &mut String, view: &View, y: f64) {
    let step = nice_step_m(view.px_per_m, 50.0);
    let seg = step * view.px_per_m;
    let x0 = view.left;
    for i in 0..4 {
        let fill = if i % 2 == 0 { "#222222" } else { "#FFFFFF" };
        let _ = writeln!(
            out,
            r##"<rect x="{:.1}" y="{y:.1}" width="{seg:.1}" height="8" fill="{fill}" stroke="#222222" stroke-width="1"/>"##,
            x0 + i as f64 * seg
        );
    }
    for i in [0usize, 2, 4] {
        let _ = writeln!(
            out,
            r##"<text x="{:.1}" y="{:.1}" font-family="{FONT}" font-size="12" fill="#222222" text-anchor="middle">{}</text>"##,
            x0 + i as f64 * seg,
            y + 24.0,
            metres(i as f64 * step)
        );
    }
}

fn north_arrow(out: &mut String, x: f64, y: f64) {
    let _ = writeln!(
        out,
        r##"<g><circle cx="{x:.1}" cy="{:.1}" r="20" fill="#FFFFFF" fill-opacity="0.85" stroke="#444444"/><polygon points="{x:.1},{:.1} {:.1},{:.1} {x:.1},{:.1} {:.1},{:.1}" fill="#222222"/><text x="{x:.1}" y="{:.1}" font-family="{FONT}" font-size="13" font-weight="bold" text-anchor="middle" fill="#222222">N</text></g>"##,
        y + 30.0,
        y + 12.0,
        x + 8.0,
        y + 44.0,
        y + 36.0,
        x - 8.0,
        y + 44.0,
        y + 8.0
    );
}

/// Draws the legend from (`x`, `y`) down; returns its height.
fn legend_panel(
    out: &mut String,
    prepared: &Prepared<'_>,
    x: f64,
    y: f64,
    marks: &BTreeMap<&str, ChangeKind>,
) -> f64 {
    let mut legend = Legend {
        out,
        x,
        row: y + 8.0,
    };
    legend.statuses(prepared);
    legend.changes(prepared);
    legend.hall(prepared);
    legend.facilities(prepared, marks);
    legend.row - y
}

/// The legend being drawn: where it stands and the row it has reached.
struct Legend<'o> {
    out: &'o mut String,
    x: f64,
    row: f64,
}

impl Legend<'_> {
    fn heading(&mut self, text: &str) {
        self.row += 10.0;
        let _ = writeln!(
            self.out,
            r##"<text x="{:.1}" y="{:.1}" font-family="{FONT}" font-size="14" font-weight="bold" fill="#111111">{text}</text>"##,
            self.x,
            self.row + 4.0
        );
        self.row += LINE_H;
    }

    fn entry(&mut self, swatch: String, text: &str) {
        let _ = writeln!(self.out, "{swatch}");
        let _ = writeln!(
            self.out,
            r##"<text x="{:.1}" y="{:.1}" font-family="{FONT}" font-size="13" fill="#222222">{}</text>"##,
            self.x + 46.0,
            self.row + 4.0,
            escape(text)
        );
        self.row += LINE_H;
    }

    /// A filled swatch on the current row.
    fn rect(&self, fill: &str, stroke: &str, width: f64, dash: &str) -> String {
        let dash = dash_attr(dash);
        format!(
            r#"<rect x="{:.1}" y="{:.1}" width="34" height="16" fill="{fill}" stroke="{stroke}" stroke-width="{width}"{dash}/>"#,
            self.x,
            self.row - 9.0
        )
    }

    /// A line swatch on the current row.
    fn line(&self, stroke: &str, width: &str) -> String {
        format!(
            r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{stroke}" stroke-width="{width}"/>"##,
            self.x,
            self.row,
            self.x + 34.0,
            self.row
        )
    }

    fn statuses(&mut self, prepared: &Prepared<'_>) {
        let count = |s: Status| {
            prepared
                .resolved
                .facilities
                .iter()
                .filter(|f| f.placement.status == s)
                .count()
        };
        self.heading("Status");
        for (s, name) in [
            (Status::Placed, "placed"),
            (Status::Uncertain, "uncertain (check the model)"),
            (Status::Dummy, "dummy (no library model fits)"),
            (Status::NotObserved, "not observed (last known pose)"),
            (Status::Pending, "pending (seen once, not yet a facility)"),
        ] {
            let (fill, stroke, dash) = status_style(s);
            let swatch = self.rect(fill, stroke, 1.5, dash);
            self.entry(swatch, &format!("{name}: {}", count(s)));
        }
    }

    fn changes(&mut self, prepared: &Prepared<'_>) {
        let Some((diff, _)) = &prepared.changes else {
            return;
        };
        self.heading("Changes since the previous layout");
        let n = |k: ChangeKind| diff.changes.iter().filter(|c| c.kind == k).count();
        for (k, name, dash) in [
            (ChangeKind::Added, "added", ""),
            (ChangeKind::Appeared, "appeared (pending: seen once)", "3 3"),
            (ChangeKind::Moved, "moved (dashed: before, arrow)", "7 5"),
            (ChangeKind::Removed, "removed (dashed, crossed)", "7 5"),
            (ChangeKind::Replaced, "replaced (other model)", ""),
        ] {
            let fill = if k == ChangeKind::Removed {
                "#F9D6D5"
            } else {
                "#FFFFFF"
            };
            let swatch = self.rect(fill, change_colour(k), 3.0, dash);
            self.entry(swatch, &format!("{name}: {}", n(k)));
        }
    }

    fn hall(&mut self, prepared: &Prepared<'_>) {
        self.heading("Hall");
        let swatch = self.rect("#F1EDE2", "none", 0.0, "");
        self.entry(swatch, "floor seen by the scan");
        let swatch = self.rect("#8C8C8C", "none", 0.0, "");
        self.entry(swatch, "walls, columns, other structure");
        let swatch = self.line("#303030", "3");
        self.entry(swatch, "hall outline");
        let k = &prepared.kpis;
        let swatch = self.line("#D62728", "2.5");
        self.entry(
            swatch,
            &format!("aisle below {:.2} m (clearance)", k.min_clearance_setting_m),
        );
    }

    fn facilities(&mut self, prepared: &Prepared<'_>, marks: &BTreeMap<&str, ChangeKind>) {
        self.heading("Facilities");
        for f in prepared.resolved.facilities.iter().take(MAX_LISTED) {
            let (fill, stroke, dash) = status_style(f.placement.status);
            let stroke = marks
                .get(f.placement.facility.as_str())
                .map(|c| change_colour(*c))
                .unwrap_or(stroke);
            let p = &f.placement;
            let swatch = self.rect(fill, stroke, 1.5, dash);
            self.entry(
                swatch,
                &format!("{}  {}  ({:.0}°)", p.facility, p.model, p.yaw_deg),
            );
        }
        let more = prepared
            .resolved
            .facilities
            .len()
            .saturating_sub(MAX_LISTED);
        if more > 0 {
            self.entry(String::new(), &format!("… and {more} more"));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps() {
        assert_eq!(nice_step_m(50.0, 70.0), 2.0);
        assert_eq!(nice_step_m(10.0, 70.0), 10.0);
        assert_eq!(nice_step_m(200.0, 70.0), 0.5);
    }
}
