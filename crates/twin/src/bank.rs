//! The twin's model bank: opened from the library (which must exist and hold
//! models; only `library import` creates one), warmed up, and rebuilt when
//! the library's models change while the daemon runs — seen by the library's
//! version counter, so a fleet's workers on one PostgreSQL library each
//! refresh their own warm bank after another worker's import.

use std::path::PathBuf;

use super::{Error, Twin};
use scan2twin_engine::register::bank::ModelBank;
use scan2twin_geom::layout::{Layout, Placement};
use scan2twin_library::{Library, LibraryLocation, LibraryParams};

impl Twin {
    /// Fills every placement's box centre and turn symmetry from its model
    /// (what the diff measures moves and turns by).
    pub fn describe_shapes(&self, layout: &mut Layout) {
        for p in &mut layout.placements {
            self.describe_shape(p);
        }
    }

    /// [`Twin::describe_shapes`] for one placement; a dummy (no model in the
    /// bank) has its box centred on its pose and no symmetry.
    pub fn describe_shape(&self, p: &mut Placement) {
        let entries = self.bank.entries();
        match entries.iter().position(|e| e.name == p.model) {
            Some(i) => {
                p.box_centre_m = Some(entries[i].box_centre_m());
                p.symmetry_deg = self.bank.turn_symmetry_deg(i);
            }
            None => {
                p.box_centre_m = None;
                p.symmetry_deg = None;
            }
        }
    }

    /// The footprint centre (x, y) of a placement: its model's box centre at its
    /// pose (a dummy's box is centred on its pose). Unlike
    /// [`Placement::centre_m`] it needs no described shape, so it serves layouts
    /// from elsewhere too (the simulator's truth).
    pub fn footprint_centre(&self, p: &Placement) -> [f64; 2] {
        let centre = self
            .bank
            .entries()
            .iter()
            .find(|e| e.name == p.model)
            .map_or([0.0; 3], |e| e.box_centre_m());
        let w = p.pose().apply(centre);
        [w[0], w[1]]
    }

    /// Prepares every model's pyramids and features at the levels its own size
    /// gives (those tracking and machine-sized regions use), so the first scan
    /// does not pay for them: read from the library where `library import`
    /// stored them, else built and stored. Returns how many models were prepared.
    pub fn warm_up(&self) -> usize {
        self.bank.prepare_all()
    }

    /// Rebuilds the bank when the library's models changed since it was
    /// built — through this process or any other on the same catalogue (a
    /// fleet's PostgreSQL library); returns whether it did. It reads the
    /// library's version (one row) first, so an unchanged library costs one
    /// query before a scan, however many models it holds.
    pub fn refresh_library(&mut self) -> Result<bool, Error> {
        let library = open_library(&self.library)?;
        let version = library.version()?;
        if version == self.library_version {
            return Ok(false);
        }
        let fingerprint = fingerprint(&library)?;
        if fingerprint == self.fingerprint {
            // Tags or attributes only: the bank's samples and shapes stand.
            self.library_version = version;
            return Ok(false);
        }
        drop(library);
        let loaded = load_bank(&self.library)?;
        tracing::info!(library = %self.library, models = loaded.fingerprint.len(), version = loaded.version, "library changed; model bank rebuilt");
        self.bank = loaded.bank;
        self.fingerprint = loaded.fingerprint;
        self.library_version = loaded.version;
        Ok(true)
    }
}

/// The library `location` names; refuses to create a SQLite one (only
/// `library import` does). A PostgreSQL catalogue is made at its first
/// connection, and an empty one is refused by [`load_bank`].
pub(super) fn open_library(location: &LibraryLocation) -> Result<Library, Error> {
    if !location.exists() {
        return Err(Error::NoLibrary(PathBuf::from(location.to_string())));
    }
    Ok(Library::open_location(location, LibraryParams::default())?)
}

pub(super) fn fingerprint(library: &Library) -> Result<Vec<(String, String)>, Error> {
    let mut f: Vec<(String, String)> = library
        .list()?
        .into_iter()
        .map(|r| (r.name, r.sha256))
        .collect();
    f.sort();
    Ok(f)
}

/// A bank as loaded, with what tells it is stale.
pub(super) struct Loaded {
    pub bank: ModelBank,
    pub fingerprint: Vec<(String, String)>,
    pub version: i64,
}

pub(super) fn load_bank(location: &LibraryLocation) -> Result<Loaded, Error> {
    let library = open_library(location)?;
    // Read before the models: a change between the two shows as a newer
    // version at the next refresh, never as a missed one.
    let version = library.version()?;
    let fingerprint = fingerprint(&library)?;
    if fingerprint.is_empty() {
        return Err(Error::EmptyLibrary(PathBuf::from(location.to_string())));
    }
    Ok(Loaded {
        bank: crate::bank_from_library(library)?,
        fingerprint,
        version,
    })
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use scan2twin_library::testing::TestDatabase;
    use scan2twin_library::{ImportSettings, Library, LibraryLocation};

    use crate::{Twin, TwinParams};

    fn import(
        location: &LibraryLocation,
        dir: &Path,
        name: &str,
        mesh: scan2twin_geom::mesh::Mesh,
    ) {
        let file = dir.join(format!("{name}.stl"));
        scan2twin_geom::mesh::stl_write::write_stl(&file, &mesh).unwrap();
        let mut lib = Library::open_location(location, Default::default()).unwrap();
        for o in lib.import(&[file], &ImportSettings::default(), |_| {}) {
            o.result.unwrap();
        }
    }

    /// A worker's warm bank and another handle on the same library (on
    /// PostgreSQL: another worker of the fleet): an import through the other
    /// is in the bank after the next refresh; a tag only is no rebuild.
    fn another_handles_import_reaches_the_bank(location: &LibraryLocation, dir: &Path) {
        import(
            location,
            dir,
            "rack",
            scan2twin_geom::mesh::parametric::rack(),
        );
        let mut twin = Twin::open(location, TwinParams::default()).unwrap();
        assert_eq!(twin.bank().entries().len(), 1);
        assert!(!twin.refresh_library().unwrap(), "nothing changed");
        import(
            location,
            dir,
            "bench",
            scan2twin_geom::mesh::parametric::workbench(),
        );
        assert!(twin.refresh_library().unwrap(), "the other handle's import");
        let mut names: Vec<_> = twin
            .bank()
            .entries()
            .iter()
            .map(|e| e.name.clone())
            .collect();
        names.sort();
        assert_eq!(names, ["bench", "rack"]);
        let mut other = Library::open_location(location, Default::default()).unwrap();
        other.tag("bench", &["table".into()]).unwrap();
        assert!(!twin.refresh_library().unwrap(), "a tag changes no samples");
        assert!(!twin.refresh_library().unwrap());
    }

    #[test]
    fn another_handles_import_reaches_the_bank_sqlite() {
        let dir = tempfile::tempdir().unwrap();
        let location = LibraryLocation::Sqlite(dir.path().join("library.sqlite"));
        another_handles_import_reaches_the_bank(&location, dir.path());
    }

    #[test]
    fn another_handles_import_reaches_the_bank_postgres() {
        let dir = tempfile::tempdir().unwrap();
        let test = "another_handles_import_reaches_the_bank_postgres";
        let Some(db) = TestDatabase::create(test, dir.path().join("files")).unwrap() else {
            return;
        };
        another_handles_import_reaches_the_bank(db.location(), dir.path());
    }
}
