//! A layout resolved for export: every facility with its footprint on the floor,
//! its planner attributes and (when the library has it) its model's mesh.
//!
//! A facility's footprint is its model's upright minimum-area rectangle carried
//! to the facility's pose. With the model in the library the rectangle is taken
//! from the model's own vertices (a model's origin need not be its footprint
//! centre). Without it — a dummy, a model missing from the library, no library
//! at all — the rectangle is `extent_m`'s length × width centred on the pose's
//! origin along its x axis, which is exact for dummies (their pose sits at the
//! footprint centre) and a fair guess otherwise.

use std::collections::BTreeMap;

use scan2twin_geom::footprint::min_area_footprint;
use scan2twin_geom::layout::{Layout, Placement, Pose, Status};
use scan2twin_geom::mesh::{Mesh, ModelShape};
use scan2twin_library::{shape::read_shape, Library, ModelRecord};

use super::geometry::Rect;
use super::{Error, ExportSettings};

/// A model as the exports need it: its record, its mesh and its footprint (model frame).
#[derive(Debug, Clone)]
pub struct ModelGeometry {
    pub record: ModelRecord,
    /// `None` for a point-cloud model (drawn as its bounding box).
    pub mesh: Option<Mesh>,
    /// The model's footprint rectangle in its own frame.
    pub footprint: Rect,
}

/// One facility, resolved.
#[derive(Debug, Clone)]
pub struct Facility {
    pub placement: Placement,
    pub pose: Pose,
    /// The footprint on the floor, world frame.
    pub footprint: Rect,
    /// Type string (Plant Simulation): the `type` attribute (or `type=…` tag), a
    /// tag the class map names, or the model.
    pub kind: String,
    /// The model's `plantsim_class` attribute: a class path that wins over the
    /// `[export] plantsim_classes` map.
    pub plantsim_class: Option<String>,
    pub layer: String,
    pub colour: String,
    pub surface: String,
    /// The `display_name` attribute (or tag), else the model name.
    pub display_name: String,
    /// Box volume `length · width · height`, m³.
    pub volume_m3: f64,
}

/// The facilities of a layout and the models they use.
#[derive(Debug, Clone, Default)]
pub struct Resolved {
    /// In layout order.
    pub facilities: Vec<Facility>,
    /// By model name.
    pub models: BTreeMap<String, ModelGeometry>,
}

/// Resolves every placement of `layout`. A model the library does not hold is
/// not an error (it is drawn from `extent_m`); a library that fails is.
pub fn resolve(
    layout: &Layout,
    library: Option<&Library>,
    settings: &ExportSettings,
) -> Result<Resolved, Error> {
    let mut models = BTreeMap::new();
    if let Some(lib) = library {
        for p in &layout.placements {
            if p.status == Status::Dummy || models.contains_key(&p.model) {
                continue;
            }
            if let Some(record) = lib.find(p.model.as_str().into())? {
                models.insert(p.model.clone(), model_geometry(record)?);
            }
        }
    }
    let facilities = layout
        .placements
        .iter()
        .map(|p| facility(p, models.get(&p.model), settings))
        .collect::<Result<_, _>>()?;
    Ok(Resolved { facilities, models })
}

fn model_geometry(record: ModelRecord) -> Result<ModelGeometry, Error> {
    let shape = read_shape(&record)?;
    let (mesh, xy): (Option<Mesh>, Vec<[f64; 2]>) = match shape {
        ModelShape::Mesh(m) => {
            let xy = m
                .vertices
                .iter()
                .map(|v| [v[0] as f64, v[1] as f64])
                .collect();
            (Some(m), xy)
        }
        ModelShape::Points(c) => {
            let xy = c
                .points
                .iter()
                .map(|v| [v[0] as f64 + c.origin[0], v[1] as f64 + c.origin[1]])
                .collect();
            (None, xy)
        }
    };
    let footprint = footprint_of(&xy);
    Ok(ModelGeometry {
        record,
        mesh,
        footprint,
    })
}

/// The minimum-area rectangle of xy points, with its centre.
pub fn footprint_of(xy: &[[f64; 2]]) -> Rect {
    let f = min_area_footprint(xy);
    let yaw_rad = f.yaw_deg.to_radians();
    let (s, c) = yaw_rad.sin_cos();
    let span = |axis: [f64; 2]| {
        xy.iter()
            .map(|p| p[0] * axis[0] + p[1] * axis[1])
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), d| {
                (lo.min(d), hi.max(d))
            })
    };
    let ((lo_u, hi_u), (lo_v, hi_v)) = (span([c, s]), span([-s, c]));
    if !(lo_u.is_finite() && lo_v.is_finite()) {
        return Rect {
            centre: [0.0, 0.0],
            yaw_rad: 0.0,
            length_m: 0.0,
            width_m: 0.0,
        };
    }
    let (mu, mv) = (0.5 * (lo_u + hi_u), 0.5 * (lo_v + hi_v));
    Rect {
        centre: [mu * c - mv * s, mu * s + mv * c],
        yaw_rad,
        length_m: hi_u - lo_u,
        width_m: hi_v - lo_v,
    }
}

/// A placement with a pose that is not a finite rigid transform cannot be drawn.
fn check_placement(p: &Placement) -> Result<(), Error> {
    let finite = p.world_from_model.iter().flatten().all(|v| v.is_finite())
        && p.extent_m.iter().all(|v| v.is_finite() && *v >= 0.0);
    if !finite {
        return Err(Error::BadLayout(format!(
            "facility {}: world_from_model and extent_m must be finite (extent ≥ 0)",
            p.facility
        )));
    }
    let r = &p.world_from_model;
    let det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
        - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
        + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
    if (det - 1.0).abs() > 0.05 {
        return Err(Error::BadLayout(format!(
            "facility {}: world_from_model is not a rotation (determinant {det:.3})",
            p.facility
        )));
    }
    Ok(())
}

/// The footprint of a model's rectangle `model_rect` at `pose`, on the floor.
pub fn placed_rect(model_rect: &Rect, pose: &Pose) -> Rect {
    let c = pose.apply([model_rect.centre[0], model_rect.centre[1], 0.0]);
    let tip = pose.apply([
        model_rect.centre[0] + model_rect.yaw_rad.cos(),
        model_rect.centre[1] + model_rect.yaw_rad.sin(),
        0.0,
    ]);
    Rect {
        centre: [c[0], c[1]],
        yaw_rad: (tip[1] - c[1]).atan2(tip[0] - c[0]),
        ..*model_rect
    }
}

/// The model-frame footprint of a placement without library geometry.
pub fn extent_rect(p: &Placement) -> Rect {
    Rect {
        centre: [0.0, 0.0],
        yaw_rad: 0.0,
        length_m: p.extent_m[0],
        width_m: p.extent_m[1],
    }
}

fn facility(
    p: &Placement,
    model: Option<&ModelGeometry>,
    settings: &ExportSettings,
) -> Result<Facility, Error> {
    check_placement(p)?;
    let pose = p.pose();
    let model_rect = model.map(|m| m.footprint).unwrap_or_else(|| extent_rect(p));
    let footprint = placed_rect(&model_rect, &pose);
    let tags: &[String] = model.map(|m| m.record.tags.as_slice()).unwrap_or(&[]);
    // The model's attributes first (library set, sidecar, PUT /models/{id}),
    // then the older `key=value` tags.
    let attr = |key: &str| {
        model
            .and_then(|m| m.record.attributes.get(key))
            .filter(|v| !v.trim().is_empty())
            .cloned()
            .or_else(|| tag_value(tags, key))
    };
    let kind = attr("type")
        .or_else(|| {
            tags.iter()
                .find(|t| !t.contains(['=', ':']) && settings.plantsim_classes.contains_key(*t))
                .cloned()
        })
        .unwrap_or_else(|| p.model.clone());
    let [l, w, h] = p.extent_m;
    Ok(Facility {
        pose,
        footprint,
        kind,
        plantsim_class: attr("plantsim_class"),
        layer: attr("layer").unwrap_or_else(|| settings.layer.clone()),
        colour: attr("colour")
            .or_else(|| attr("color"))
            .unwrap_or_else(|| settings.colour.clone()),
        surface: attr("surface_type").unwrap_or_else(|| settings.surface.clone()),
        display_name: attr("display_name").unwrap_or_else(|| p.model.clone()),
        volume_m3: l * w * h,
        placement: p.clone(),
    })
}

/// The value of a `key=value` (or `key:value`) tag.
fn tag_value(tags: &[String], key: &str) -> Option<String> {
    tags.iter().find_map(|t| {
        let (k, v) = t.split_once(['=', ':'])?;
        (k.trim() == key && !v.trim().is_empty()).then(|| v.trim().to_string())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_off_centre_turned_model_footprint_follows_the_pose() {
        // A 4 × 2 m model whose origin is at one corner of its footprint.
        let xy = [[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]];
        let model = footprint_of(&xy);
        assert!((model.centre[0] - 2.0).abs() < 1e-9 && (model.centre[1] - 1.0).abs() < 1e-9);
        assert!((model.length_m - 4.0).abs() < 1e-9 && (model.width_m - 2.0).abs() < 1e-9);
        let placed = placed_rect(&model, &Pose::from_xyz_yaw([10.0, 5.0, 0.0], 90.0));
        assert!((placed.centre[0] - 9.0).abs() < 1e-9, "{placed:?}");
        assert!((placed.centre[1] - 7.0).abs() < 1e-9, "{placed:?}");
        assert!((placed.yaw_rad.to_degrees().rem_euclid(180.0) - 90.0).abs() < 1e-6);
    }

    #[test]
    fn tags_give_attributes() {
        let tags = vec!["conveyor".to_string(), "layer=Logistics".to_string()];
        assert_eq!(tag_value(&tags, "layer").as_deref(), Some("Logistics"));
        assert_eq!(tag_value(&tags, "colour"), None);
    }
}
