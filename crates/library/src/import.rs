//! Importing model files and folders into the catalogue.
//!
//! Folders are walked recursively in sorted order (so names like `base_link-2`
//! come out the same on every machine); inside folders, files without a model
//! extension (README, URDF, textures) and hidden entries are skipped, and the
//! generic text extensions `.txt`/`.csv`/`.asc` are only imported when named
//! explicitly. A file named explicitly with an unknown extension is an error.
//! Each file is hashed first: a SHA-256 already in the catalogue is reported
//! as [`ImportStatus::AlreadyPresent`] without reading the file again (the
//! given tags are still added). Dedupe is by file content, so a DAE and the STL
//! converted from it are two models even when their geometry is the same.
//! One failing file is reported and the rest still import. A sidecar
//! `NAME.toml` or `_import.toml` beside a file adds its settings
//! ([`super::sidecar`]); `.toml` files are never models.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use super::catalogue::{Library, ModelKey, NewModel, NewVersion};
use super::descriptor::ShapeDescriptor;
use super::error::{Error, Result};
pub use super::imported::{ImportOutcome, ImportStatus, Imported};
use super::metadata;
use super::samples::{fallback_spacing_m, sample_shape, seed_from_sha256, Samples};
pub use super::settings::ImportSettings;
pub use super::walk::{collect_files, is_model};
use scan2twin_geom::mesh::ModelFile;
use scan2twin_geom::units::LengthUnit;

/// Reported before each file is imported.
#[derive(Debug, Clone, Copy)]
pub struct ImportProgress<'a> {
    /// 0-based position of this file among all files found.
    pub index: usize,
    pub total: usize,
    pub path: &'a Path,
}

/// SHA-256 of a file's bytes, lower-case hex.
pub fn sha256_file(path: &Path) -> Result<String> {
    let io_err = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = std::fs::File::open(path).map_err(io_err)?;
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = file.read(&mut buf).map_err(io_err)?;
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
    }
    Ok(hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

/// How the applied unit is written in the catalogue.
fn unit_label(unit_m: f64) -> String {
    LengthUnit::label(unit_m)
}

/// A model file read and ready to store: where it came from, its hash, its
/// shape and the (normalised) tags and attributes it gets.
pub(crate) struct Incoming<'a> {
    pub(crate) path: &'a Path,
    pub(crate) sha256: &'a str,
    pub(crate) model: ModelFile,
    pub(crate) tags: &'a [String],
    pub(crate) attributes: &'a BTreeMap<String, String>,
}

/// The absolute path of a model file as the catalogue stores it (text) and the
/// file stem it is named by.
fn catalogue_path(path: &Path) -> Result<(String, String)> {
    let absolute = std::fs::canonicalize(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |detail: String| Error::BadModel {
        path: path.to_path_buf(),
        detail,
    };
    let path_text = absolute
        .to_str()
        .ok_or_else(|| bad("path is not valid UTF-8; the catalogue stores text paths".into()))?;
    let stem = absolute
        .file_stem()
        .and_then(|s| s.to_str())
        .filter(|s| !s.is_empty())
        .ok_or_else(|| bad("file name has no usable stem to name the model by".into()))?;
    Ok((path_text.to_string(), stem.to_string()))
}

/// The thumbnail of a model, or `None` (logged) when it cannot be rendered.
fn thumbnail_of(path: &Path, shape: &scan2twin_geom::mesh::ModelShape) -> Option<Vec<u8>> {
    match super::thumbnail::render_png(shape) {
        Ok(png) => Some(png),
        Err(e) => {
            tracing::warn!(file = %path.display(), error = %e, "no thumbnail rendered");
            None
        }
    }
}

impl Library {
    /// Imports files and folders; one outcome per file found (or per path that
    /// could not be walked), in walk order. Never stops at a failing file.
    pub fn import(
        &mut self,
        paths: &[PathBuf],
        settings: &ImportSettings,
        mut on_progress: impl FnMut(ImportProgress<'_>),
    ) -> Vec<ImportOutcome> {
        let _span = tracing::info_span!("library_import", db = %self.db.display()).entered();
        let files = collect_files(paths);
        let total = files.len();
        let mut outcomes = Vec::with_capacity(total);
        for (index, file) in files.into_iter().enumerate() {
            let outcome = match file {
                Ok(path) => {
                    on_progress(ImportProgress {
                        index,
                        total,
                        path: &path,
                    });
                    self.import_walked(path, settings)
                }
                Err(e) => {
                    let path = match &e {
                        Error::Io { path, .. } => path.clone(),
                        _ => PathBuf::new(),
                    };
                    tracing::debug!("{e}");
                    ImportOutcome {
                        path,
                        result: Err(e),
                    }
                }
            };
            outcomes.push(outcome);
        }
        outcomes
    }

    /// Imports one file a walk found, with its sidecar settings on top.
    fn import_walked(&mut self, path: PathBuf, settings: &ImportSettings) -> ImportOutcome {
        let result =
            super::sidecar::settings_for(&path, settings).and_then(|s| self.import_file(&path, &s));
        match &result {
            Ok(done) => {
                tracing::info!(file = %path.display(), model = %done.model.name, status = ?done.status, "model imported")
            }
            // Returned in the outcome: the caller reports it, once.
            Err(e) => tracing::debug!("{e}"),
        }
        ImportOutcome { path, result }
    }

    /// Imports one model file: hash, skip if catalogued, read, describe, sample, store.
    pub fn import_file(&mut self, path: &Path, settings: &ImportSettings) -> Result<Imported> {
        if !is_model(path) {
            return Err(Error::Read(scan2twin_geom::io::Error::unsupported(
                path,
                "unknown model extension (expected .stl, .obj, .gltf, .glb, .step, .stp, .dae, or a scan format: .ply, .pcd, .xyz, .pts, .txt, .csv, .las, .laz, .e57)",
            )));
        }
        let (tags, attributes) = settings.tags_and_attributes()?;
        let sha256 = sha256_file(path)?;
        if let Some(existing) = self.find_by_sha256(&sha256)? {
            if settings.force {
                return self.reimport(path, &sha256, existing, settings);
            }
            super::unit_checks::warn_if_unit_differs(path, &existing, settings);
        }
        self.store_new(
            path,
            &sha256,
            || settings.read_model(path),
            &tags,
            &attributes,
        )
    }

    /// Imports a model already read into memory; `path` is the file it came
    /// from (hashed for identity, stored as its absolute path). The lower-level
    /// half of [`Library::import_file`], usable without any format reader.
    pub fn import_model(
        &mut self,
        path: &Path,
        model: ModelFile,
        settings: &ImportSettings,
    ) -> Result<Imported> {
        let (tags, attributes) = settings.tags_and_attributes()?;
        let sha256 = sha256_file(path)?;
        self.store_new(path, &sha256, || Ok(model), &tags, &attributes)
    }

    /// Stores the model of `path` (read by `model` only when needed) as a new
    /// entry, unless its bytes (`sha256`) are catalogued already.
    fn store_new(
        &mut self,
        path: &Path,
        sha256: &str,
        model: impl FnOnce() -> Result<ModelFile>,
        tags: &[String],
        attributes: &BTreeMap<String, String>,
    ) -> Result<Imported> {
        if let Some(done) = self.already_present(sha256, tags)? {
            return Ok(done);
        }
        let incoming = Incoming {
            path,
            sha256,
            model: model()?,
            tags,
            attributes,
        };
        self.store(incoming, None)
    }

    pub(crate) fn already_present(
        &mut self,
        sha256: &str,
        tags: &[String],
    ) -> Result<Option<Imported>> {
        let Some(existing) = self.find_by_sha256(sha256)? else {
            return Ok(None);
        };
        let model = if tags.is_empty() {
            existing
        } else {
            self.tag(ModelKey::Id(existing.id), tags)?
        };
        Ok(Some(Imported {
            status: ImportStatus::AlreadyPresent,
            model,
        }))
    }

    /// Describes, samples, renders and stores a model read from `path`. With
    /// `as_version` it is stored under exactly that name as that version.
    pub(crate) fn store(
        &mut self,
        incoming: Incoming<'_>,
        as_version: Option<(String, NewVersion)>,
    ) -> Result<Imported> {
        let Incoming {
            path,
            sha256,
            model,
            tags,
            attributes,
        } = incoming;
        let (path_text, stem) = catalogue_path(path)?;
        let metrics = metadata::metrics(&model.shape).map_err(|e| Error::BadModel {
            path: path.to_path_buf(),
            detail: e.to_string(),
        })?;
        let unit = unit_label(model.unit_m);
        super::unit_checks::warn_if_implausible_size(path, metrics.bounds.extent(), &unit);
        let samples = self.sample_levels(path, &model.shape, &metrics, seed_from_sha256(sha256));
        let thumbnail = thumbnail_of(path, &model.shape);
        let (name, version) = match as_version {
            Some((name, v)) => (name, Some(v)),
            None => (stem, None),
        };
        let id = self.insert(&NewModel {
            name_stem: &name,
            path: &path_text,
            sha256,
            format: &model.format,
            unit: &unit,
            unit_m: model.unit_m,
            up: model.up,
            metrics: &metrics,
            tags,
            attributes,
            thumbnail_png: thumbnail.as_deref(),
            samples: &samples,
            version,
        })?;
        let model = self.get(ModelKey::Id(id))?;
        self.store_finest_descriptor(path, &model.name, &samples, metrics.bounds.min[2]);
        Ok(Imported {
            status: ImportStatus::Imported,
            model,
        })
    }

    /// The model's samples at every configured spacing its size allows; when
    /// it allows none, one coarser level (both logged).
    fn sample_levels(
        &self,
        path: &Path,
        shape: &scan2twin_geom::mesh::ModelShape,
        metrics: &metadata::ModelMetrics,
        seed: u64,
    ) -> Vec<Samples> {
        let mut samples: Vec<Samples> = Vec::new();
        let e = metrics.bounds.extent();
        let diagonal_m = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
        for spacing_m in self.params.samples.spacings_for(diagonal_m) {
            match sample_shape(shape, spacing_m, seed, &self.params.samples) {
                Some(s) => samples.push(s),
                None => {
                    tracing::warn!(file = %path.display(), spacing_m, "model too large to sample at this spacing; not stored")
                }
            }
        }
        if samples.is_empty() {
            if let Some(spacing_m) = metrics
                .surface_area_m2
                .and_then(|a| fallback_spacing_m(a, &self.params.samples))
            {
                tracing::warn!(file = %path.display(), spacing_m, "model too large for every configured spacing; sampled coarser");
                samples.extend(sample_shape(shape, spacing_m, seed, &self.params.samples));
            }
        }
        samples
    }

    /// Stores the shape descriptor preselection ranks by, from the finest
    /// samples; a failure is logged (registration computes it again).
    fn store_finest_descriptor(
        &mut self,
        path: &Path,
        name: &str,
        samples: &[Samples],
        floor_z: f64,
    ) {
        if let Some(finest) = samples
            .iter()
            .min_by(|a, b| a.spacing_m.total_cmp(&b.spacing_m))
        {
            let d = ShapeDescriptor::of_points(&finest.points, floor_z);
            if let Err(e) = self.store_descriptor(name, &d) {
                tracing::warn!(file = %path.display(), error = %e, "shape descriptor not stored; registration computes it again");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::testing::both::{on_both, Db};

    on_both!(
        import_model_stores_metadata_tags_and_samples,
        same_bytes_twice_is_already_present_and_names_are_deduplicated,
        failing_files_are_reported_and_do_not_stop_the_rest,
        a_model_too_large_for_every_spacing_is_sampled_coarser,
        empty_tags_are_refused
    );

    use super::*;
    use crate::catalogue::LibraryParams;
    use scan2twin_geom::mesh::primitives::corner_box as box_mesh;
    use scan2twin_geom::mesh::ModelShape;
    use scan2twin_geom::units::UpAxis;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A fresh scratch folder under the system temp dir.
    fn scratch(tag: &str) -> PathBuf {
        static N: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "scan2twin-lib-{}-{tag}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::SeqCst)
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn box_file(size: [f32; 3]) -> ModelFile {
        ModelFile {
            shape: ModelShape::Mesh(box_mesh(size)),
            format: "test box".into(),
            unit_m: 1.0,
            up: UpAxis::Z,
        }
    }

    fn import_model_stores_metadata_tags_and_samples(db: &Db) {
        let dir = scratch("meta");
        let file = dir.join("crate.stl");
        std::fs::write(&file, b"box one").unwrap();
        let mut lib = db.open(LibraryParams::default());
        let settings = ImportSettings {
            tags: vec!["pallet ".into(), "box".into()],
            ..Default::default()
        };
        let done = lib
            .import_model(&file, box_file([1.2, 0.8, 0.5]), &settings)
            .unwrap();
        assert_eq!(done.status, ImportStatus::Imported);
        let m = &done.model;
        assert_eq!(m.name, "crate");
        assert!(m.path.is_absolute());
        assert_eq!(m.tags, ["box", "pallet"]);
        assert_eq!(m.unit, "m");
        assert!(
            (m.length_m - 1.2).abs() < 1e-6
                && (m.width_m - 0.8).abs() < 1e-6
                && (m.height_m - 0.5).abs() < 1e-6
        );
        assert!((m.mesh_volume_m3.unwrap() - 0.48).abs() < 1e-6);
        assert_eq!(m.sha256, sha256_file(&file).unwrap());
        // A 1.5 m box gets size-relative spacings: registration's finest and middle levels.
        assert_eq!(lib.sample_spacings_m("crate").unwrap(), [0.005, 0.0125]);
        let s = lib.samples("crate", 0.0125).unwrap();
        assert_eq!(s.normals.as_ref().map(Vec::len), Some(s.points.len()));
        assert!(s.points.len() > 500, "{}", s.points.len());
        assert_eq!(lib.samples(m.id, 0.0125).unwrap(), s);
        let err = lib.samples("crate", 0.03).unwrap_err().to_string();
        assert!(
            err.contains("crate") && err.contains("0.005 m, 0.0125 m"),
            "{err}"
        );
        // The JSON record has the documented keys.
        let json = serde_json::to_value(&done).unwrap();
        for key in [
            "status",
            "name",
            "path",
            "sha256",
            "format",
            "unit",
            "up",
            "tags",
            "triangles",
            "points",
            "length",
            "width",
            "height",
            "volume",
            "mesh_volume",
            "surface_area",
            "footprint_yaw_deg",
            "bounds",
        ] {
            assert!(json.get(key).is_some(), "missing {key} in {json}");
        }
        assert_eq!(json["status"], "imported");
    }

    fn same_bytes_twice_is_already_present_and_names_are_deduplicated(db: &Db) {
        let dir = scratch("dedupe");
        let (a, b) = (dir.join("a/shelf.stl"), dir.join("b/shelf.stl"));
        std::fs::create_dir_all(a.parent().unwrap()).unwrap();
        std::fs::create_dir_all(b.parent().unwrap()).unwrap();
        std::fs::write(&a, b"first").unwrap();
        std::fs::write(&b, b"second").unwrap();
        let mut lib = db.open(LibraryParams::default());
        let s = ImportSettings::default();
        assert_eq!(
            lib.import_model(&a, box_file([1.0; 3]), &s)
                .unwrap()
                .model
                .name,
            "shelf"
        );
        let again = lib
            .import_model(
                &a,
                box_file([1.0; 3]),
                &ImportSettings {
                    tags: vec!["rack".into()],
                    ..Default::default()
                },
            )
            .unwrap();
        assert_eq!(again.status, ImportStatus::AlreadyPresent);
        assert_eq!(again.model.tags, ["rack"]);
        assert_eq!(
            lib.import_model(&b, box_file([2.0; 3]), &s)
                .unwrap()
                .model
                .name,
            "shelf-2"
        );
        let c = dir.join("shelf.stl");
        std::fs::write(&c, b"third").unwrap();
        assert_eq!(
            lib.import_model(&c, box_file([3.0; 3]), &s)
                .unwrap()
                .model
                .name,
            "shelf-3"
        );
        assert_eq!(lib.list().unwrap().len(), 3);
    }

    #[test]
    fn walk_is_sorted_skips_non_models_and_reports_missing_paths() {
        let dir = scratch("walk");
        std::fs::create_dir_all(dir.join("sub/deeper")).unwrap();
        for f in [
            "b.stl",
            "a.DAE",
            "readme.txt",
            "robot.urdf",
            "sub/c.step",
            "sub/deeper/d.ply",
            ".hidden.stl",
        ] {
            std::fs::write(dir.join(f), b"x").unwrap();
        }
        let explicit = dir.join("readme.txt");
        let missing = dir.join("nope.stl");
        let found = collect_files(&[dir.clone(), explicit.clone(), missing.clone()]);
        let ok: Vec<PathBuf> = found
            .iter()
            .filter_map(|r| r.as_ref().ok().cloned())
            .collect();
        assert_eq!(
            ok,
            [
                dir.join("a.DAE"),
                dir.join("b.stl"),
                dir.join("sub/c.step"),
                dir.join("sub/deeper/d.ply"),
                explicit
            ]
        );
        let err = found
            .iter()
            .find_map(|r| r.as_ref().err())
            .unwrap()
            .to_string();
        assert!(err.contains("nope.stl"), "{err}");
    }

    fn failing_files_are_reported_and_do_not_stop_the_rest(db: &Db) {
        let dir = scratch("fail");
        std::fs::write(dir.join("empty.stl"), b"").unwrap();
        std::fs::write(dir.join("notes.docx"), b"x").unwrap();
        let mut lib = db.open(LibraryParams::default());
        let mut seen = Vec::new();
        let outcomes = lib.import(
            &[dir.clone(), dir.join("notes.docx"), dir.join("missing.obj")],
            &ImportSettings::default(),
            |p| seen.push((p.index, p.total)),
        );
        assert_eq!(outcomes.len(), 3);
        assert_eq!(seen, [(0, 3), (1, 3)]);
        for (o, needle) in outcomes
            .iter()
            .zip(["empty.stl", "notes.docx", "missing.obj"])
        {
            let err = o.result.as_ref().unwrap_err().to_string();
            assert!(err.contains(needle), "{err}");
        }
        let err = outcomes[1].result.as_ref().unwrap_err().to_string();
        assert!(err.contains("unknown model extension"), "{err}");
        assert!(lib.list().unwrap().is_empty());
    }

    fn a_model_too_large_for_every_spacing_is_sampled_coarser(db: &Db) {
        let dir = scratch("huge");
        let file = dir.join("hall.stl");
        std::fs::write(&file, b"hall").unwrap();
        let samples = crate::SampleParams {
            spacings_m: vec![0.01],
            max_candidates: 1000,
            ..Default::default()
        };
        let mut lib = db.open(LibraryParams { samples });
        lib.import_model(&file, box_file([1.0; 3]), &ImportSettings::default())
            .unwrap();
        assert_eq!(lib.sample_spacings_m("hall").unwrap(), [0.2]);
    }

    fn empty_tags_are_refused(db: &Db) {
        let dir = scratch("tags");
        let file = dir.join("m.stl");
        std::fs::write(&file, b"m").unwrap();
        let mut lib = db.open(LibraryParams::default());
        let bad = ImportSettings {
            tags: vec!["  ".into()],
            ..Default::default()
        };
        assert!(matches!(
            lib.import_model(&file, box_file([1.0; 3]), &bad),
            Err(Error::BadTag(_))
        ));
    }

    #[test]
    fn unit_labels() {
        assert_eq!(unit_label(0.01), "cm");
        assert_eq!(unit_label(0.0254), "in");
        assert_eq!(unit_label(0.5), "0.5 m");
    }
}
