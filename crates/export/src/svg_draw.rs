//! Drawing primitives the floor plan's parts share: the world-to-picture
//! [`View`] (and the one that fits a set of points), the document's opening,
//! the colours of statuses and changes, lines, haloed labels and XML escaping.
//! It sits below `svg`, `svg_changes`, `svg_legend` and the comparison's
//! overlay, which all draw through it, and knows nothing of layouts beyond a
//! status and a change kind.

use std::fmt::Write as _;

use super::geometry::Rect;
use scan2twin_geom::layout::{ChangeKind, Status};

/// Fill and stroke of a status.
pub(crate) fn status_style(s: Status) -> (&'static str, &'static str, &'static str) {
    match s {
        Status::Placed => ("#C6DBEF", "#2F5D8A", ""),
        Status::Uncertain => ("#FDE3A0", "#A87400", ""),
        Status::Dummy => ("#E3E3E3", "#666666", ""),
        Status::NotObserved => ("#F4F6FA", "#7A8CA5", "6 4"),
        Status::Pending => ("#E6F6F8", "#138A96", "3 3"),
    }
}

/// Stroke colour of a change.
pub(crate) fn change_colour(k: ChangeKind) -> &'static str {
    match k {
        ChangeKind::Added => "#2CA02C",
        ChangeKind::Moved => "#F07800",
        ChangeKind::Removed => "#D62728",
        ChangeKind::Replaced => "#8E44AD",
        ChangeKind::Manual => "#1F77B4",
        ChangeKind::Appeared => "#17BECF",
    }
}

pub(crate) const FONT: &str = "DejaVu Sans, Arial, Helvetica, sans-serif";

/// World (metres, y north) to picture (pixels, y down).
pub(crate) struct View {
    pub min: [f64; 2],
    pub max: [f64; 2],
    pub px_per_m: f64,
    pub left: f64,
    pub top: f64,
}

impl View {
    /// The view of everything at `pts` with one metre of margin (of 0–10 m
    /// when there is nothing), at the scale that fits `fit_px` (width,
    /// height), 2–200 px/m; the plan's top left corner at `left`, `top`.
    pub fn fitting(pts: &[[f64; 2]], fit_px: [f64; 2], left: f64, top: f64) -> View {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in pts {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if !lo[0].is_finite() {
            (lo, hi) = ([0.0, 0.0], [10.0, 10.0]);
        }
        let (min, max) = ([lo[0] - 1.0, lo[1] - 1.0], [hi[0] + 1.0, hi[1] + 1.0]);
        let (w, h) = (max[0] - min[0], max[1] - min[1]);
        let px_per_m = (fit_px[0] / w).min(fit_px[1] / h).clamp(2.0, 200.0);
        View {
            min,
            max,
            px_per_m,
            left,
            top,
        }
    }

    pub fn px(&self, p: [f64; 2]) -> (f64, f64) {
        (
            self.left + (p[0] - self.min[0]) * self.px_per_m,
            self.top + (self.max[1] - p[1]) * self.px_per_m,
        )
    }

    pub fn width_px(&self) -> f64 {
        (self.max[0] - self.min[0]) * self.px_per_m
    }

    pub fn height_px(&self) -> f64 {
        (self.max[1] - self.min[1]) * self.px_per_m
    }

    pub fn points(&self, poly: &[[f64; 2]]) -> String {
        let pts: Vec<String> = poly
            .iter()
            .map(|p| {
                let (x, y) = self.px(*p);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        pts.join(" ")
    }
}

/// The document's opening: the XML declaration, the `<svg>` element of
/// `width` × `height` pixels and its white background.
pub(crate) fn open_document(out: &mut String, width: f64, height: f64) {
    let _ = writeln!(out, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}">"#
    );
    let _ = writeln!(
        out,
        r##"<rect width="{width:.0}" height="{height:.0}" fill="#FFFFFF"/>"##
    );
}

/// ` stroke-dasharray="…"` for a non-empty dash pattern, else nothing.
pub(crate) fn dash_attr(dash: &str) -> String {
    if dash.is_empty() {
        String::new()
    } else {
        format!(r#" stroke-dasharray="{dash}""#)
    }
}

pub(crate) fn line(
    out: &mut String,
    view: &View,
    a: [f64; 2],
    b: [f64; 2],
    colour: &str,
    width: f64,
    dash: &str,
) {
    if width <= 0.0 {
        return;
    }
    let ((x1, y1), (x2, y2)) = (view.px(a), view.px(b));
    let dash = dash_attr(dash);
    let _ = writeln!(
        out,
        r#"<line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{colour}" stroke-width="{width}"{dash}/>"#
    );
}

/// Id (bold) over model name at the footprint centre, with a white halo.
pub(crate) fn label(out: &mut String, view: &View, r: &Rect, id: &str, model: &str, colour: &str) {
    let (x, y) = view.px(r.centre);
    let halo =
        r##"paint-order="stroke" stroke="#FFFFFF" stroke-width="3" stroke-linejoin="round""##;
    let _ = writeln!(
        out,
        r#"<text x="{x:.1}" y="{:.1}" font-family="{FONT}" font-size="13" font-weight="bold" fill="{colour}" text-anchor="middle" {halo}>{}</text>"#,
        y - 2.0,
        escape(id)
    );
    let _ = writeln!(
        out,
        r#"<text x="{x:.1}" y="{:.1}" font-family="{FONT}" font-size="11" fill="{colour}" text-anchor="middle" {halo}>{}</text>"#,
        y + 11.0,
        escape(model)
    );
}

/// Text for XML content and attributes.
pub(crate) fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// `#RRGGBB` as bytes (black when malformed).
pub(crate) fn rgb(hex: &str) -> [u8; 3] {
    let h = hex.trim_start_matches('#');
    let at = |i: usize| {
        h.get(i..i + 2)
            .and_then(|s| u8::from_str_radix(s, 16).ok())
            .unwrap_or(0)
    };
    [at(0), at(2), at(4)]
}
