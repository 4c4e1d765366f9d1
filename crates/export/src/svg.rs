//! The floor plan: a top view of the layout as SVG (and, through [`super::png`], PNG).
//!
//! Drawn back to front: the scanned floor raster (light: floor seen; grey:
//! something standing that no facility explains — walls, columns), a metre grid,
//! the hall outline, ghosts of what changed since the previous version (moved:
//! dashed old footprint and an arrow to the new place; removed: dashed red with a
//! cross), every facility's footprint filled by status and outlined by its change
//! (added, moved, replaced), aisle-width violations as red dimension lines, the
//! labels (id and model, haloed so they stay legible), then the title with the
//! KPIs, a legend, a scale bar and a north arrow. The changes are drawn by
//! `svg_changes`, the frame around the plan by `svg_legend`, both with the
//! primitives of `svg_draw`.
//! North is the site's +y. Coordinates are written with one decimal: same layout,
//! same bytes.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::geometry::Rect;
use super::plan::Facility;
use super::svg_draw::{change_colour, dash_attr, label, line, status_style, View, FONT};
use super::{svg_changes, svg_legend};
use super::{ExportFile, Prepared};
use scan2twin_geom::layout::ChangeKind;

const CLEARANCE: &str = "#D62728";

/// The SVG file of a prepared layout.
pub fn file(prepared: &Prepared<'_>, stem: &str) -> ExportFile {
    ExportFile {
        name: format!("{stem}.svg"),
        media_type: "image/svg+xml",
        bytes: document(prepared).into_bytes(),
    }
}

/// The floor plan as an SVG document.
pub fn document(prepared: &Prepared<'_>) -> String {
    let ghosts = svg_changes::ghosts(prepared);
    let view = view_of(prepared, &ghosts);
    let mut body = String::new();
    floor_raster(&mut body, prepared, &view);
    svg_legend::grid(&mut body, &view);
    if prepared.floor.outline.len() >= 3 {
        let _ = writeln!(
            body,
            r##"<polygon points="{}" fill="none" stroke="#303030" stroke-width="3"/>"##,
            view.points(&prepared.floor.outline)
        );
    }
    for g in &ghosts {
        svg_changes::ghost(&mut body, &view, g);
    }
    let marks = svg_changes::change_marks(prepared);
    for f in &prepared.resolved.facilities {
        footprint(
            &mut body,
            &view,
            f,
            marks.get(f.placement.facility.as_str()).copied(),
        );
    }
    for g in &ghosts {
        if let Some(to) = g.to {
            let (from, to) = (
                svg_changes::leave(&g.rect, g.rect.centre, to.centre),
                svg_changes::leave(&to, to.centre, g.rect.centre),
            );
            svg_changes::arrow(&mut body, &view, from, to, change_colour(g.kind));
        }
    }
    clearances(&mut body, prepared, &view);
    for f in &prepared.resolved.facilities {
        label(
            &mut body,
            &view,
            &f.footprint,
            &f.placement.facility,
            &f.placement.model,
            "#111111",
        );
    }
    svg_legend::wrap(prepared, &view, &body, &marks)
}

/// The picture's extent: floor, footprints and ghosts, one metre of margin.
fn view_of(prepared: &Prepared<'_>, ghosts: &[svg_changes::Ghost]) -> View {
    let mut pts: Vec<[f64; 2]> = prepared.floor.outline.clone();
    pts.extend(
        prepared
            .resolved
            .facilities
            .iter()
            .flat_map(|f| f.footprint.corners()),
    );
    pts.extend(ghosts.iter().flat_map(|g| g.rect.corners()));
    View::fitting(&pts, [1500.0, 1000.0], 60.0, 96.0)
}

/// Floor seen (light) and unexplained standing structure (grey), as row runs.
fn floor_raster(out: &mut String, prepared: &Prepared<'_>, view: &View) {
    let r = &prepared.floor.raster;
    let is_structure = |i: usize, j: usize| prepared.unexplained_structure(i, j);
    for (layer, colour) in [(0, "#F1EDE2"), (1, "#8C8C8C")] {
        let _ = writeln!(out, r#"<g fill="{colour}" shape-rendering="crispEdges">"#);
        for j in 0..r.rows {
            let mut i = 0;
            while i < r.cols {
                let on = |i: usize| {
                    if layer == 0 {
                        r.floor[j * r.cols + i]
                    } else {
                        is_structure(i, j)
                    }
                };
                if !on(i) {
                    i += 1;
                    continue;
                }
                let start = i;
                while i < r.cols && on(i) {
                    i += 1;
                }
                let (x, y) = view.px([
                    r.origin[0] + start as f64 * r.cell_m,
                    r.origin[1] + (j + 1) as f64 * r.cell_m,
                ]);
                let w = (i - start) as f64 * r.cell_m * view.px_per_m;
                let h = r.cell_m * view.px_per_m;
                let _ = writeln!(
                    out,
                    r#"<rect x="{x:.1}" y="{y:.1}" width="{:.1}" height="{:.1}"/>"#,
                    w + 0.3,
                    h + 0.3
                );
            }
        }
        out.push_str("</g>\n");
    }
}

fn footprint(out: &mut String, view: &View, f: &Facility, change: Option<ChangeKind>) {
    let (fill, stroke, dash) = status_style(f.placement.status);
    let (stroke, width) = match change {
        Some(k) => (change_colour(k), 3.5),
        None => (stroke, 1.5),
    };
    let dash = dash_attr(dash);
    let _ = writeln!(
        out,
        r#"<polygon points="{}" fill="{fill}" stroke="{stroke}" stroke-width="{width}"{dash}/>"#,
        view.points(&f.footprint.corners())
    );
}

fn clearances(out: &mut String, prepared: &Prepared<'_>, view: &View) {
    let by_id: BTreeMap<&str, &Rect> = prepared
        .resolved
        .facilities
        .iter()
        .map(|f| (f.placement.facility.as_str(), &f.footprint))
        .collect();
    for c in &prepared.kpis.below_min_clearance {
        let (Some(a), Some(b)) = (by_id.get(c.a.as_str()), by_id.get(c.b.as_str())) else {
            continue;
        };
        let (_, p, q) = a.closest_points(b);
        line(out, view, p, q, CLEARANCE, 2.5, "");
        for end in [p, q] {
            let (x, y) = view.px(end);
            let _ = writeln!(
                out,
                r#"<circle cx="{x:.1}" cy="{y:.1}" r="3" fill="{CLEARANCE}"/>"#
            );
        }
        let (x, y) = view.px([0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])]);
        let _ = writeln!(
            out,
            r##"<text x="{x:.1}" y="{:.1}" font-family="{FONT}" font-size="12" font-weight="bold" fill="{CLEARANCE}" text-anchor="middle" paint-order="stroke" stroke="#FFFFFF" stroke-width="3">{:.2} m</text>"##,
            y - 6.0,
            c.clearance_m
        );
    }
}
