//! One scan into Rerun entities (the tree in the `viz` module doc).
//!
//! Meshes are logged once per `(model, status)` entity and placed by instance
//! poses each scan; an entity that was drawn last scan and has nothing now is
//! cleared at this scan's time, so scrubbing back still shows it. What changed
//! since the previous layout is drawn by [`changes`].

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;

use rerun::datatypes::Mat3x3;
use rerun::{
    Boxes2D, Boxes3D, Clear, Color, EntityPath, EntityPathPart, InstancePoses3D, LineStrips2D,
    Mesh3D, Points2D, Points3D, RecordingStream, RecordingStreamError, TextLog, TextLogLevel,
    TimeCell, ViewCoordinates,
};

mod changes;

use super::meshes::{MeshCache, VizMesh};
use super::scene::{self, Frame, LocalBox, Obb, Rgba};
use scan2twin_geom::layout::{Layout, Placement};
use scan2twin_twin::ScanReport;

/// Most points of the top-down plan (a thinning of the 3-D points).
const PLAN_MAX_POINTS: usize = 200_000;

type Result<T = ()> = std::result::Result<T, RecordingStreamError>;

/// Where and when one scan is logged.
pub struct Context<'a> {
    pub stream: &'a RecordingStream,
    pub frame: &'a Frame,
    pub max_points: usize,
    pub seq: i64,
    pub time_ns: i64,
}

/// What a stream holds already.
#[derive(Debug, Default)]
pub struct Logged {
    statics: bool,
    /// Mesh entities that hold a mesh now.
    meshes: BTreeSet<String>,
    /// Per-scan entities logged at the last scan.
    transient: BTreeSet<String>,
}

/// Entity path of escaped parts (model names may hold `/` or spaces).
fn path(parts: &[&str]) -> EntityPath {
    EntityPath::new(parts.iter().map(|p| EntityPathPart::new(*p)).collect())
}

fn colour(c: Rgba) -> Color {
    Color::from_unmultiplied_rgba(c[0], c[1], c[2], c[3])
}

/// Logs `archetype` at `parts` and remembers it as drawn this scan.
struct Scan<'a> {
    stream: &'a RecordingStream,
    now: BTreeSet<String>,
}

impl Scan<'_> {
    fn log(&mut self, parts: &[&str], archetype: &impl rerun::AsComponents) -> Result {
        let p = path(parts);
        self.now.insert(p.to_string());
        self.stream.log(p, archetype)
    }
}

pub fn log_scan(
    ctx: &Context<'_>,
    report: &ScanReport,
    previous: Option<&Layout>,
    meshes: &mut MeshCache,
    logged: &mut Logged,
) -> Result {
    let stream = ctx.stream;
    if !logged.statics {
        stream.log_static("world", &ViewCoordinates::RIGHT_HAND_Z_UP())?;
        super::blueprint::send(stream);
        logged.statics = true;
    }
    stream.set_time_sequence("scan", ctx.seq);
    stream.set_time(
        "time",
        TimeCell::from_timestamp_nanos_since_epoch(ctx.time_ns),
    );
    let mut scan = Scan {
        stream,
        now: BTreeSet::new(),
    };
    let layout = &report.layout;
    let boxes: Vec<(String, Obb)> = layout
        .placements
        .iter()
        .map(|p| {
            (
                p.facility.clone(),
                ctx.frame.obb(
                    &p.world_from_model,
                    &local_box(meshes, &p.model, p.extent_m),
                ),
            )
        })
        .collect();
    log_points(ctx, &mut scan, report, &boxes)?;
    log_regions(ctx, &mut scan, report)?;
    log_meshes(ctx, stream, layout, meshes, logged)?;
    log_facilities(&mut scan, layout, &boxes)?;
    if let Some(diff) = &report.diff {
        changes::log_changes(ctx, &mut scan, &diff.changes, previous, meshes)?;
    }
    let summary = format!(
        "{}: {} facilities, {} changes, {} points ({:.1} s)",
        layout.scan.id.as_deref().unwrap_or(&layout.scan.file),
        layout.placements.len(),
        report.diff.as_ref().map_or(0, |d| d.changes.len()),
        layout.scan.points,
        report.timings.total_secs
    );
    stream.log(
        "log/scans",
        &TextLog::new(summary).with_level(TextLogLevel::INFO),
    )?;
    for gone in logged.transient.difference(&scan.now) {
        stream.log(gone.as_str(), &Clear::flat())?;
    }
    logged.transient = scan.now;
    Ok(())
}

fn local_box(meshes: &mut MeshCache, model: &str, extent_m: [f64; 3]) -> LocalBox {
    meshes
        .get(model)
        .map_or(LocalBox::of_extent(extent_m), |m| m.bounds)
}

fn log_points(
    ctx: &Context<'_>,
    scan: &mut Scan<'_>,
    report: &ScanReport,
    boxes: &[(String, Obb)],
) -> Result {
    let thin = scene::thin_points(
        &report.points,
        &report.regions,
        &report.layout,
        boxes,
        ctx.frame,
        ctx.max_points,
    );
    let (thin, ceiling) = scene::split_ceiling(thin, boxes);
    if !ceiling.positions.is_empty() {
        scan.log(
            &["world", "scan", "ceiling"],
            &Points3D::new(ceiling.positions.iter().copied())
                .with_colors(ceiling.colours.iter().map(|c| colour(*c)))
                .with_radii([0.01f32]),
        )?;
    }
    if !thin.positions.is_empty() {
        let colours: Vec<Color> = thin.colours.iter().map(|c| colour(*c)).collect();
        scan.log(
            &["world", "scan", "points"],
            &Points3D::new(thin.positions.iter().copied())
                .with_colors(colours.iter().copied())
                .with_radii([0.01f32]),
        )?;
        let step = thin.positions.len().div_ceil(PLAN_MAX_POINTS).max(1);
        scan.log(
            &["plan", "points"],
            &Points2D::new(thin.positions.iter().step_by(step).map(|p| [p[0], -p[1]]))
                .with_colors(colours.iter().step_by(step).copied())
                .with_radii([0.02f32]),
        )?;
    }
    let cloud = &report.points.cloud;
    if !cloud.sensor_origins.is_empty() {
        scan.log(
            &["world", "scan", "stations"],
            &Points3D::new(
                cloud
                    .sensor_origins
                    .iter()
                    .map(|s| ctx.frame.point(s.position)),
            )
            .with_labels((1..=cloud.sensor_origins.len()).map(|k| format!("station {k}")))
            .with_show_labels(false)
            .with_colors([colour([255, 255, 255, 255])])
            .with_radii([0.12f32]),
        )?;
    }
    Ok(())
}

fn log_regions(ctx: &Context<'_>, scan: &mut Scan<'_>, report: &ScanReport) -> Result {
    if report.regions.is_empty() {
        return Ok(());
    }
    let (mut centres, mut halves, mut labels) = (Vec::new(), Vec::new(), Vec::new());
    for r in &report.regions {
        let b = r.aabb();
        let c = ctx.frame.point(b.center());
        let e = b.extent();
        centres.push(c);
        halves.push([e[0] as f32 / 2.0, e[1] as f32 / 2.0, e[2] as f32 / 2.0]);
        labels.push(r.id.clone());
    }
    scan.log(
        &["world", "regions"],
        // Labelled, but not shown: a region's label would sit on its facility's.
        &Boxes3D::from_centers_and_half_sizes(centres.iter().copied(), halves.iter().copied())
            .with_labels(labels.iter().cloned())
            .with_show_labels(false)
            .with_colors([colour(scene::REGION)])
            .with_radii([0.01f32]),
    )?;
    scan.log(
        &["plan", "regions"],
        &Boxes2D::from_centers_and_half_sizes(
            centres.iter().map(|c| [c[0], -c[1]]),
            halves.iter().map(|h| [h[0], h[1]]),
        )
        .with_labels(labels)
        .with_show_labels(false)
        .with_colors([colour(scene::REGION)]),
    )
}

/// Column-major, as Rerun's `Mat3x3` stores it.
fn mat3(r: [[f32; 3]; 3]) -> Mat3x3 {
    Mat3x3(std::array::from_fn(|k| r[k % 3][k / 3]))
}

#[allow(clippy::type_complexity)] // a group key and its members, used right here
fn log_meshes(
    ctx: &Context<'_>,
    stream: &RecordingStream,
    layout: &Layout,
    meshes: &mut MeshCache,
    logged: &mut Logged,
) -> Result {
    let mut groups: BTreeMap<(String, &'static str), (Arc<VizMesh>, Rgba, Vec<&Placement>)> =
        BTreeMap::new();
    for p in &layout.placements {
        let Some(mesh) = meshes.get(&p.model) else {
            continue;
        };
        let status = scene::status_name(p.status);
        groups
            .entry((p.model.clone(), status))
            .or_insert_with(|| (mesh, scene::status_colour(p.status), Vec::new()))
            .2
            .push(p);
    }
    let mut now = BTreeSet::new();
    for ((model, status), (mesh, rgba, placements)) in &groups {
        let entity = path(&["world", "models", model, status]);
        let key = entity.to_string();
        if !logged.meshes.contains(&key) {
            stream.log(
                entity.clone(),
                &Mesh3D::new(mesh.positions.iter().copied())
                    .with_triangle_indices(mesh.triangles.iter().copied())
                    .with_vertex_normals(mesh.normals.iter().copied())
                    .with_albedo_factor(rerun::Rgba32::from_unmultiplied_rgba(
                        rgba[0], rgba[1], rgba[2], rgba[3],
                    )),
            )?;
        }
        let poses: Vec<_> = placements
            .iter()
            .map(|p| ctx.frame.pose(&p.world_from_model))
            .collect();
        stream.log(
            entity,
            &InstancePoses3D::new()
                .with_translations(poses.iter().map(|(_, t)| *t))
                .with_mat3x3(poses.iter().map(|(r, _)| mat3(*r))),
        )?;
        now.insert(key);
    }
    for gone in logged.meshes.difference(&now) {
        stream.log(gone.as_str(), &Clear::flat())?;
    }
    logged.meshes = now;
    Ok(())
}

fn log_facilities(scan: &mut Scan<'_>, layout: &Layout, boxes: &[(String, Obb)]) -> Result {
    if boxes.is_empty() {
        return Ok(());
    }
    let colours: Vec<Color> = layout
        .placements
        .iter()
        .map(|p| colour(scene::status_colour(p.status)))
        .collect();
    let labels: Vec<String> = layout
        .placements
        .iter()
        .map(scene::facility_label)
        .collect();
    scan.log(
        &["world", "facilities"],
        &obb_boxes(boxes.iter().map(|(_, b)| b))
            .with_colors(colours.iter().copied())
            .with_labels(labels.iter().cloned())
            .with_radii([0.008f32]),
    )?;
    scan.log(
        &["plan", "facilities"],
        &LineStrips2D::new(boxes.iter().map(|(_, b)| footprint_strip(b)))
            .with_colors(colours)
            .with_labels(labels),
    )
}

fn obb_boxes<'a>(boxes: impl Iterator<Item = &'a Obb> + Clone) -> Boxes3D {
    Boxes3D::from_centers_and_half_sizes(
        boxes.clone().map(|b| b.centre),
        boxes.clone().map(|b| b.half_size),
    )
    .with_quaternions(boxes.map(|b| rerun::Quaternion::from_xyzw(b.quaternion)))
}

/// The footprint as a closed strip, y flipped for the plan.
fn footprint_strip(b: &Obb) -> Vec<[f32; 2]> {
    let mut s: Vec<[f32; 2]> = b.footprint.iter().map(|c| [c[0], -c[1]]).collect();
    s.push(s[0]);
    s
}
