//! A dummy becomes a scanned model: the machine's own points from a scan are
//! cut out ([`cut`]), written as a point-cloud model beside the library
//! (`<library folder>/scanned/<NAME>.ply`, in a frame standing on the floor at
//! the box's centre), imported like any model (metadata, samples, thumbnail;
//! tagged `scanned`, with the source scan and facility as attributes), and the
//! facility's placement switches to that model at the pose of its points
//! ([`adopt`]), confirmed, so tracking re-registers it from the next scan on.
//!
//! `scan2twin library import-from-scan` and `POST /api/v1/facilities/{id}/scanned-model`
//! are the two ways in; both call [`import_from_scan`].

pub mod cut;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::layout::DUMMY_MODEL;
use scan2twin_geom::layout::{Change, ChangeKind, Layout, Placement, Pose, Status};
use scan2twin_library::{ImportSettings, Imported, Library, ModelKey};

pub use cut::{Cut, CutBox, CutError, CutParams};

/// The tag every scanned model gets.
pub const SCANNED_TAG: &str = "scanned";

/// Why a scanned model could not be made.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{0}")]
    Cut(#[from] CutError),
    #[error(transparent)]
    Library(#[from] scan2twin_library::Error),
    #[error("{path}: {source}")]
    Write {
        path: PathBuf,
        source: scan2twin_geom::io::Error,
    },
    #[error("model name {0:?}: {1}")]
    BadName(String, &'static str),
    #[error("a model named {0:?} is already in the library; choose another --name")]
    NameTaken(String),
    #[error("no facility {0} in the layout")]
    UnknownFacility(String),
}

/// Where the points come from, recorded as the model's attributes.
#[derive(Debug, Clone, Default)]
pub struct Source {
    /// The scan's id (`S-…`) or file.
    pub scan: String,
    /// The facility the points were a dummy of, if any.
    pub facility: Option<String>,
}

/// What [`import_from_scan`] made.
#[derive(Debug, Clone)]
pub struct ScannedModel {
    pub imported: Imported,
    /// The model's file (a binary PLY of the points, model frame).
    pub file: PathBuf,
    /// Where the model's frame stands in the scan's (site) frame.
    pub world_from_model: Pose,
    pub cut: Cut,
}

/// `<library folder>/scanned/<name>.ply`: the SQLite file's folder, or a
/// fleet's shared folder (`[library] files`) that every worker mounts.
pub fn model_path(library_files: &Path, name: &str) -> PathBuf {
    library_files.join("scanned").join(format!("{name}.ply"))
}

/// The box of an existing placement: a dummy's own box; a model's box from its
/// extent and box centre.
pub fn box_of(p: &Placement) -> CutBox {
    let pose = p.pose();
    let world_from_box = match (p.model == DUMMY_MODEL, p.box_centre_m) {
        (false, Some(c)) => pose.compose(&Pose::from_xyz_yaw(
            [c[0], c[1], c[2] - p.extent_m[2] / 2.0],
            0.0,
        )),
        _ => pose,
    };
    CutBox {
        world_from_box,
        extent_m: p.extent_m,
    }
}

/// Cuts the machine in `cut_box` out of `cloud`, writes it as model `name` and
/// imports it into `library` (module doc).
pub fn import_from_scan(
    library: &mut Library,
    cloud: &PointCloud,
    cut_box: &CutBox,
    name: &str,
    source: &Source,
    params: &CutParams,
) -> Result<ScannedModel, Error> {
    check_name(name)?;
    if library.find(ModelKey::Name(name))?.is_some() {
        return Err(Error::NameTaken(name.to_string()));
    }
    let cut = cut::cut(cloud, cut_box, params)?;
    let file = model_path(&library.location().files_dir(), name);
    write_points(&file, &cut.points)?;
    let mut attributes = BTreeMap::from([("source_scan".to_string(), source.scan.clone())]);
    if let Some(f) = &source.facility {
        attributes.insert("source_facility".into(), f.clone());
    }
    let settings = ImportSettings {
        tags: vec![SCANNED_TAG.into()],
        attributes,
        ..ImportSettings::default()
    };
    // A file the library would not take is not left under the model's name.
    let imported = library.import_file(&file, &settings).inspect_err(|_| {
        if let Err(e) = std::fs::remove_file(&file) {
            tracing::warn!(file = %file.display(), problem = %e, "the rejected scanned model's file is left behind");
        }
    })?;
    tracing::info!(model = %imported.model.name, points = cut.points.len(), floor = cut.floor, strays = cut.strays, neighbours = cut.neighbours, file = %file.display(), "scanned model imported");
    Ok(ScannedModel {
        imported,
        file,
        world_from_model: cut.world_from_model,
        cut,
    })
}

/// The layout with facility `id` switched to the scanned `model` at the pose of
/// its points, confirmed (tracking keeps the model), and the `manual` change.
pub fn adopt(layout: &Layout, id: &str, model: &ScannedModel) -> Result<(Layout, Change), Error> {
    let mut out = layout.clone();
    let p = out
        .placements
        .iter_mut()
        .find(|p| p.facility == id)
        .ok_or_else(|| Error::UnknownFacility(id.to_string()))?;
    let before = p.world_from_model;
    let model_before = p.model.clone();
    let record = &model.imported.model;
    let mut placed = Placement::new(
        p.facility.clone(),
        record.name.clone(),
        Status::Placed,
        &model.world_from_model,
        [record.length_m, record.width_m, record.height_m],
    );
    placed.region = p.region.clone();
    placed.name = p.name.clone();
    placed.confirmed = true;
    placed.coverage = 1.0;
    placed.fitness = 1.0;
    *p = placed;
    let after = Pose::from_rows(&p.world_from_model);
    let change = Change {
        kind: ChangeKind::Manual,
        facility: id.to_string(),
        model: record.name.clone(),
        model_before: Some(model_before),
        translation_m: Some(after.translation_to(&Pose::from_rows(&before))),
        rotation_deg: Some(after.rotation_to_deg(&Pose::from_rows(&before))),
        before: Some(before),
        after: Some(p.world_from_model),
    };
    Ok((out, change))
}

fn check_name(name: &str) -> Result<(), Error> {
    let bad = |why| Err(Error::BadName(name.to_string(), why));
    if name.trim().is_empty() {
        return bad("it is empty");
    }
    if name == DUMMY_MODEL {
        return bad("`dummy` names the boxes of unknown machines");
    }
    if !name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
        || name.starts_with('.')
    {
        return bad("use letters, digits, '_', '-' and '.' (it names a file)");
    }
    Ok(())
}

/// Writes `points` as a binary PLY through a `.part` file, so a half-written
/// model is never left under its name.
fn write_points(path: &Path, points: &[[f32; 3]]) -> Result<(), Error> {
    let err = |source| Error::Write {
        path: path.to_path_buf(),
        source,
    };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| err(scan2twin_geom::io::Error::io(dir, e)))?;
    }
    let part = path.with_extension("ply.part");
    scan2twin_geom::io::ply::write(&part, &PointCloud::from_points([0.0; 3], points.to_vec()))
        .map_err(err)?;
    std::fs::rename(&part, path).map_err(|e| err(scan2twin_geom::io::Error::io(path, e)))
}
