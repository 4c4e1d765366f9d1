//! The comparison as a picture: the plan's footprints as dashed outlines over
//! the as-is footprints, filled by what became of them (matched, deviates,
//! unplanned, other model), a missing facility dashed red and crossed, an
//! arrow from each deviating facility's planned place to its as-is place with
//! the deviation written beside it, and a title with the counts and the KPI
//! deltas. SVG; [`png`] renders it with the floor plan's renderer. North is +y.

use std::fmt::Write as _;

use super::super::geometry::Rect;
use super::super::svg_changes::{arrow, leave};
use super::super::svg_draw::{dash_attr, escape, label, line, open_document, View, FONT};
use super::super::svg_legend::grid;
use super::super::Error;
use super::report::{Entry, EntryKind};
use super::Comparison;

const PLAN_STROKE: &str = "#222222";
const LEGEND_W: f64 = 320.0;
/// Shortest deviation arrow drawn (pixels).
const MIN_ARROW_PX: f64 = 36.0;

/// Fill and stroke of an as-is footprint by its kind.
fn style(kind: EntryKind) -> (&'static str, &'static str) {
    match kind {
        EntryKind::Matched => ("#C6DBEF", "#2F5D8A"),
        EntryKind::Deviates => ("#FDD0A2", "#E6550D"),
        EntryKind::Unplanned => ("#C7E9C0", "#2CA02C"),
        EntryKind::OtherModel => ("#DADAEB", "#8E44AD"),
        EntryKind::Missing => ("none", "#D62728"),
    }
}

/// The overlay as an SVG document.
pub fn svg(c: &Comparison) -> String {
    let view = view_of(c);
    let mut body = String::new();
    if c.floor.outline.len() >= 3 {
        let _ = writeln!(
            body,
            r##"<polygon points="{}" fill="#F6F3EA" stroke="#303030" stroke-width="3"/>"##,
            view.points(&c.floor.outline)
        );
    }
    grid(&mut body, &view);
    let rects = Rects::of(c);
    for (e, r) in c.report.facilities.iter().zip(&rects.as_is) {
        if let Some(r) = r {
            let (fill, stroke) = style(e.kind);
            let _ = writeln!(
                body,
                r#"<polygon points="{}" fill="{fill}" stroke="{stroke}" stroke-width="2"/>"#,
                view.points(&r.corners())
            );
        }
    }
    for (e, r) in c.report.facilities.iter().zip(&rects.planned) {
        if let Some(r) = r {
            plan_outline(&mut body, &view, e, r);
        }
    }
    // Labels, then the arrows over them.
    for (e, p, a) in rects.lines(c) {
        entry_label(&mut body, &view, e, a.as_ref().or(p.as_ref()));
    }
    for (e, p, a) in rects.lines(c) {
        if let (EntryKind::Deviates, Some(p), Some(a)) = (e.kind, p, a) {
            deviation_arrow(&mut body, &view, p, a);
        }
    }
    wrap(c, &view, &body)
}

/// The overlay as PNG.
pub fn png(c: &Comparison) -> Result<Vec<u8>, Error> {
    super::super::png::rasterise(&svg(c))
}

/// The footprints of each report line, planned and as-is (in report order).
struct Rects {
    planned: Vec<Option<Rect>>,
    as_is: Vec<Option<Rect>>,
}

impl Rects {
    fn of(c: &Comparison) -> Rects {
        let mut planned = Vec::new();
        let mut as_is = Vec::new();
        let mut next_plan = c.planned.facilities.iter();
        for e in &c.report.facilities {
            let p = match e.kind {
                EntryKind::Unplanned => None,
                _ => next_plan.next().map(|f| f.footprint),
            };
            let a = e
                .facility
                .as_deref()
                .filter(|_| e.as_is.is_some())
                .and_then(|id| {
                    c.as_is
                        .facilities
                        .iter()
                        .find(|f| f.placement.facility == id)
                        .map(|f| f.footprint)
                });
            planned.push(p);
            as_is.push(a);
        }
        Rects { planned, as_is }
    }

    /// Each report line of `c` with its planned and its as-is footprint.
    fn lines<'a>(
        &'a self,
        c: &'a Comparison,
    ) -> impl Iterator<Item = (&'a Entry, &'a Option<Rect>, &'a Option<Rect>)> {
        c.report
            .facilities
            .iter()
            .zip(&self.planned)
            .zip(&self.as_is)
            .map(|((e, p), a)| (e, p, a))
    }
}

/// The arrow from the planned to the as-is footprint: between their edges when
/// they are apart, else from centre to centre, drawn at least
/// [`MIN_ARROW_PX`] long so that a move of centimetres still shows its direction.
fn deviation_arrow(out: &mut String, view: &View, p: &Rect, a: &Rect) {
    let (from, to) = if p.overlaps(a) {
        (p.centre, a.centre)
    } else {
        (leave(p, p.centre, a.centre), leave(a, a.centre, p.centre))
    };
    let length_px = (to[0] - from[0]).hypot(to[1] - from[1]) * view.px_per_m;
    let to = if length_px < MIN_ARROW_PX && length_px > 0.0 {
        let k = MIN_ARROW_PX / length_px;
        [
            from[0] + k * (to[0] - from[0]),
            from[1] + k * (to[1] - from[1]),
        ]
    } else {
        to
    };
    arrow(out, view, from, to, style(EntryKind::Deviates).1);
}

fn plan_outline(out: &mut String, view: &View, e: &Entry, r: &Rect) {
    let missing = e.kind == EntryKind::Missing;
    let (stroke, width) = if missing {
        (style(EntryKind::Missing).1, 2.5)
    } else {
        (PLAN_STROKE, 1.8)
    };
    let fill = if missing {
        r##" fill="#F9D6D5" fill-opacity="0.6""##
    } else {
        r#" fill="none""#
    };
    let _ = writeln!(
        out,
        r#"<polygon points="{}"{fill} stroke="{stroke}" stroke-width="{width}" stroke-dasharray="8 5"/>"#,
        view.points(&r.corners())
    );
    if missing {
        let c = r.corners();
        for (a, b) in [(c[0], c[2]), (c[1], c[3])] {
            line(out, view, a, b, stroke, 1.5, "");
        }
    }
}

/// Id and what happened: `F-0003` over `412 mm, 3.2°` (or `missing: model`).
fn entry_label(out: &mut String, view: &View, e: &Entry, r: Option<&Rect>) {
    let Some(r) = r else { return };
    let id = e
        .facility
        .as_deref()
        .or(e.planned_facility.as_deref())
        .unwrap_or("(no id)");
    let what = match (e.kind, &e.deviation) {
        (EntryKind::Deviates, Some(d)) => format!("{:.0} mm, {:.1}°", d.translation_mm, d.yaw_deg),
        (EntryKind::Missing, _) => {
            format!("missing: {}", e.planned_model.as_deref().unwrap_or("?"))
        }
        (EntryKind::Unplanned, _) => format!("unplanned: {}", e.model.as_deref().unwrap_or("?")),
        (EntryKind::OtherModel, _) => format!(
            "{} (plan: {})",
            e.model.as_deref().unwrap_or("?"),
            e.planned_model.as_deref().unwrap_or("?")
        ),
        _ => e.model.clone().unwrap_or_default(),
    };
    let colour = match e.kind {
        EntryKind::Matched => "#111111",
        k => style(k).1,
    };
    // A deviation's label sits below its footprint's centre, clear of the arrow.
    let shifted;
    let r = if e.kind == EntryKind::Deviates {
        shifted = Rect {
            centre: [r.centre[0], r.centre[1] - 24.0 / view.px_per_m],
            ..*r
        };
        &shifted
    } else {
        r
    };
    label(out, view, r, id, &what, colour);
}

/// The picture's extent: floor and every footprint, one metre of margin.
fn view_of(c: &Comparison) -> View {
    let mut pts: Vec<[f64; 2]> = c.floor.outline.clone();
    for f in c.planned.facilities.iter().chain(&c.as_is.facilities) {
        pts.extend(f.footprint.corners());
    }
    View::fitting(&pts, [1400.0, 950.0], 60.0, 110.0)
}

/// The document: title with counts and KPI deltas, the plan, the legend.
fn wrap(c: &Comparison, view: &View, body: &str) -> String {
    let (plan_w, plan_h) = (view.width_px(), view.height_px());
    let width = view.left + plan_w + 40.0 + LEGEND_W;
    let height = (view.top + plan_h + 50.0).max(view.top + 260.0);
    let mut out = String::new();
    open_document(&mut out, width, height);
    let r = &c.report;
    let s = &r.summary;
    let d = &r.kpis.delta;
    let pct = |v: Option<f64>| {
        v.map(|v| format!("{:+.2} %", v * 100.0))
            .unwrap_or_else(|| "n/a".into())
    };
    let metres = |v: Option<f64>| {
        v.map(|v| format!("{v:+.2} m"))
            .unwrap_or_else(|| "n/a".into())
    };
    let lines = [
        (20.0, format!("Planned vs as-is: {} vs {}", r.planned, r.as_is)),
        (14.0, format!(
            "{} matched · {} deviate (over {} mm or {}°) · {} missing · {} unplanned · {} other model",
            s.matched, s.deviates, r.tolerance_mm, r.tolerance_deg, s.missing, s.unplanned, s.other_model
        )),
        (14.0, format!(
            "as-is − plan: floor utilisation {} · minimum clearance {} · pairs below the aisle width {:+}",
            pct(d.floor_utilisation), metres(d.min_clearance_m), d.below_min_clearance
        )),
    ];
    let mut y = 34.0;
    for (size, text) in lines {
        let weight = if size > 15.0 { "bold" } else { "normal" };
        let _ = writeln!(
            out,
            r##"<text x="{:.0}" y="{y:.0}" font-family="{FONT}" font-size="{size}" font-weight="{weight}" fill="#111111">{}</text>"##,
            view.left,
            escape(&text)
        );
        y += size + 10.0;
    }
    out.push_str(body);
    legend(&mut out, view.left + plan_w + 40.0, view.top);
    out.push_str("</svg>\n");
    out
}

fn legend(out: &mut String, x: f64, top: f64) {
    let mut y = top;
    let _ = writeln!(
        out,
        r##"<text x="{x:.0}" y="{y:.0}" font-family="{FONT}" font-size="14" font-weight="bold" fill="#111111">Legend</text>"##
    );
    // An as-is footprint's row: its kind's fill and stroke, no dashes.
    let as_is = |kind: EntryKind, text: &'static str| {
        let (fill, stroke) = style(kind);
        (fill, stroke, "", text)
    };
    let rows: [(&str, &str, &str, &str); 6] = [
        ("none", PLAN_STROKE, "8 5", "planned (dashed outline)"),
        as_is(EntryKind::Matched, "as-is, where planned"),
        as_is(EntryKind::Deviates, "as-is, deviates (arrow: plan → as-is)"),
        (
            "#F9D6D5",
            style(EntryKind::Missing).1,
            "8 5",
            "missing (planned, not there)",
        ),
        as_is(EntryKind::Unplanned, "unplanned (there, not planned)"),
        as_is(EntryKind::OtherModel, "another model than planned"),
    ];
    for (fill, stroke, dash, text) in rows {
        y += 26.0;
        let dash = dash_attr(dash);
        let _ = writeln!(
            out,
            r#"<rect x="{x:.0}" y="{:.0}" width="30" height="16" fill="{fill}" stroke="{stroke}" stroke-width="2"{dash}/>"#,
            y - 12.0
        );
        let _ = writeln!(
            out,
            r##"<text x="{:.0}" y="{y:.0}" font-family="{FONT}" font-size="12" fill="#111111">{}</text>"##,
            x + 40.0,
            escape(text)
        );
    }
}
