//! What changed since the previous layout, in the viewer: arrows for moves,
//! ghost boxes at the last pose of removed facilities, highlighted boxes for
//! added and replaced ones (in 3-D and on the plan), and one text entry per
//! change under `log/changes`.

use rerun::{Arrows2D, Arrows3D, FillMode, LineStrips2D, TextLog, TextLogLevel};

use super::{colour, footprint_strip, local_box, obb_boxes, Context, Result, Scan};
use crate::meshes::MeshCache;
use crate::scene::{self, Obb};
use scan2twin_geom::layout::{Change, ChangeKind, Layout};

/// A labelled arrow: (origin, vector) and its text.
type Arrow = (([f32; 3], [f32; 3]), String);

fn change_text(c: &Change) -> String {
    let kind = match c.kind {
        ChangeKind::Added => "added",
        ChangeKind::Removed => "removed",
        ChangeKind::Moved => "moved",
        ChangeKind::Replaced => "replaced",
        ChangeKind::Manual => "manual edit",
        ChangeKind::Appeared => "appeared",
    };
    let mut text = format!("{kind} {} {}", c.facility, c.model);
    if let Some(before) = &c.model_before {
        text.push_str(&format!(" (was {before})"));
    }
    if let (Some(t), Some(r)) = (c.translation_m, c.rotation_deg) {
        text.push_str(&format!(" by {t:.3} m, {r:.1}°"));
    }
    text
}

pub(super) fn log_changes(
    ctx: &Context<'_>,
    scan: &mut Scan<'_>,
    changes: &[Change],
    previous: Option<&Layout>,
    meshes: &mut MeshCache,
) -> Result {
    let extent_before = |f: &str| {
        previous
            .and_then(|l| l.facility(f))
            .map_or([1.0; 3], |p| p.extent_m)
    };
    let (mut arrows, mut ghosts, mut highlights) = (Vec::new(), Vec::new(), Vec::new());
    for c in changes {
        match (c.kind, &c.before, &c.after) {
            (ChangeKind::Moved, Some(b), Some(a)) => {
                arrows.push((scene::arrow(ctx.frame, b, a), change_text(c)))
            }
            (ChangeKind::Removed, Some(b), _) => {
                let local = local_box(meshes, &c.model, extent_before(&c.facility));
                ghosts.push((ctx.frame.obb(b, &local), change_text(c)));
            }
            (ChangeKind::Added | ChangeKind::Appeared | ChangeKind::Replaced, _, Some(a)) => {
                let local = local_box(meshes, &c.model, [1.0; 3]);
                highlights.push((ctx.frame.obb(a, &local), change_text(c)));
            }
            _ => {}
        }
        let level = if c.kind == ChangeKind::Removed {
            TextLogLevel::WARN
        } else {
            TextLogLevel::INFO
        };
        ctx.stream.log(
            "log/changes",
            &TextLog::new(change_text(c)).with_level(level),
        )?;
    }
    log_moves(scan, &arrows)?;
    for (entity, list, rgba, fill) in [
        ("removed", &ghosts, scene::REMOVED, FillMode::Solid),
        ("added", &highlights, scene::ADDED, FillMode::MajorWireframe),
    ] {
        log_boxes(scan, entity, list, rgba, fill)?;
    }
    Ok(())
}

/// The moves as labelled arrows from the old to the new position.
fn log_moves(scan: &mut Scan<'_>, arrows: &[Arrow]) -> Result {
    if arrows.is_empty() {
        return Ok(());
    }
    let labels: Vec<&String> = arrows.iter().map(|(_, t)| t).collect();
    scan.log(
        &["world", "changes", "moved"],
        &Arrows3D::from_vectors(arrows.iter().map(|((_, v), _)| *v))
            .with_origins(arrows.iter().map(|((o, _), _)| *o))
            .with_labels(labels.iter().map(|t| t.as_str()))
            .with_colors([colour(scene::MOVED)])
            .with_radii([0.04f32]),
    )?;
    scan.log(
        &["plan", "changes", "moved"],
        &Arrows2D::from_vectors(arrows.iter().map(|((_, v), _)| [v[0], -v[1]]))
            .with_origins(arrows.iter().map(|((o, _), _)| [o[0], -o[1]]))
            .with_labels(labels.iter().map(|t| t.as_str()))
            .with_colors([colour(scene::MOVED)]),
    )
}

/// Labelled boxes of one kind of change (`entity`), in 3-D and on the plan.
fn log_boxes(
    scan: &mut Scan<'_>,
    entity: &str,
    list: &[(Obb, String)],
    rgba: scene::Rgba,
    fill: FillMode,
) -> Result {
    if list.is_empty() {
        return Ok(());
    }
    scan.log(
        &["world", "changes", entity],
        &obb_boxes(list.iter().map(|(b, _)| b))
            .with_labels(list.iter().map(|(_, t)| t.as_str()))
            .with_colors([colour(rgba)])
            .with_fill_mode(fill)
            .with_radii([0.03f32]),
    )?;
    scan.log(
        &["plan", "changes", entity],
        &LineStrips2D::new(list.iter().map(|(b, _)| footprint_strip(b)))
            .with_labels(list.iter().map(|(_, t)| t.as_str()))
            .with_colors([colour(rgba)])
            .with_radii([0.05f32]),
    )
}
