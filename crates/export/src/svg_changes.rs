//! What changed since the previous layout, on the floor plan: ghosts of the old
//! footprints (moved: dashed, with an arrow to the new place; removed: dashed red,
//! crossed and labelled) and the change that outlines each current facility.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::geometry::Rect;
use super::plan::Facility;
use super::svg_draw::{change_colour, label, line, View};
use super::Prepared;
use scan2twin_geom::layout::ChangeKind;

/// A footprint of the previous version that is no longer where it was.
pub(crate) struct Ghost {
    pub rect: Rect,
    pub facility: String,
    pub model: String,
    pub kind: ChangeKind,
    /// For a move: the new footprint.
    pub to: Option<Rect>,
}

pub(crate) fn ghosts(prepared: &Prepared<'_>) -> Vec<Ghost> {
    let Some((diff, before)) = &prepared.changes else {
        return Vec::new();
    };
    let old = |id: &str, pose: Option<&[[f64; 4]; 4]>| -> Option<&Facility> {
        before
            .facilities
            .iter()
            .find(|f| pose.is_some_and(|p| &f.placement.world_from_model == p))
            .or_else(|| {
                before
                    .facilities
                    .iter()
                    .find(|f| f.placement.facility == id)
            })
    };
    let now = |id: &str| {
        prepared
            .resolved
            .facilities
            .iter()
            .find(|f| f.placement.facility == id)
    };
    diff.changes
        .iter()
        .filter(|c| matches!(c.kind, ChangeKind::Moved | ChangeKind::Removed))
        .filter_map(|c| {
            let was = old(&c.facility, c.before.as_ref())?;
            Some(Ghost {
                rect: was.footprint,
                facility: c.facility.clone(),
                model: was.placement.model.clone(),
                kind: c.kind,
                to: now(&c.facility)
                    .map(|f| f.footprint)
                    .filter(|_| c.kind == ChangeKind::Moved),
            })
        })
        .collect()
}

/// Which change outlines each current facility.
pub(crate) fn change_marks<'p>(prepared: &'p Prepared<'_>) -> BTreeMap<&'p str, ChangeKind> {
    let mut marks = BTreeMap::new();
    if let Some((diff, _)) = &prepared.changes {
        for c in &diff.changes {
            if c.kind != ChangeKind::Removed {
                marks.insert(c.facility.as_str(), c.kind);
            }
        }
    }
    marks
}

pub(crate) fn ghost(out: &mut String, view: &View, g: &Ghost) {
    let colour = change_colour(g.kind);
    let fill = if g.kind == ChangeKind::Removed {
        "#F9D6D5"
    } else {
        "none"
    };
    let _ = writeln!(
        out,
        r#"<polygon points="{}" fill="{fill}" fill-opacity="0.7" stroke="{colour}" stroke-width="2" stroke-dasharray="7 5"/>"#,
        view.points(&g.rect.corners())
    );
    if g.kind == ChangeKind::Removed {
        let c = g.rect.corners();
        for (a, b) in [(c[0], c[2]), (c[1], c[3])] {
            line(out, view, a, b, colour, 1.5, "");
        }
        let what = format!("removed: {}", g.model);
        label(out, view, &g.rect, &g.facility, &what, colour);
    }
}

/// Where the segment from `inside` (in `r`) to `outside` leaves `r` (bisection).
pub(crate) fn leave(r: &Rect, inside: [f64; 2], outside: [f64; 2]) -> [f64; 2] {
    let at = |t: f64| {
        [
            inside[0] + t * (outside[0] - inside[0]),
            inside[1] + t * (outside[1] - inside[1]),
        ]
    };
    if r.contains(outside, 0.0) {
        return inside;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if r.contains(at(mid), 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    at(hi)
}

pub(crate) fn arrow(out: &mut String, view: &View, from: [f64; 2], to: [f64; 2], colour: &str) {
    let ((x1, y1), (x2, y2)) = (view.px(from), view.px(to));
    let len = (x2 - x1).hypot(y2 - y1);
    if len < 4.0 {
        return;
    }
    let (ux, uy) = ((x2 - x1) / len, (y2 - y1) / len);
    let head = 12.0f64.min(0.5 * len);
    let (bx, by) = (x2 - head * ux, y2 - head * uy);
    let _ = writeln!(
        out,
        r#"<line x1="{x1:.1}" y1="{y1:.1}" x2="{bx:.1}" y2="{by:.1}" stroke="{colour}" stroke-width="3"/>"#
    );
    let _ = writeln!(
        out,
        r#"<polygon points="{x2:.1},{y2:.1} {:.1},{:.1} {:.1},{:.1}" fill="{colour}"/>"#,
        bx - 0.5 * head * uy,
        by + 0.5 * head * ux,
        bx + 0.5 * head * uy,
        by - 0.5 * head * ux
    );
}
