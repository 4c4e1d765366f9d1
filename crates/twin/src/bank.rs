//! The twin's model bank: opened from the library (which must exist and hold
//! models; only `library import` creates one), warmed up, and rebuilt when
//! the library's models change while the daemon runs.

use std::path::Path;

use super::{Error, Twin};
use scan2twin_engine::register::bank::ModelBank;
use scan2twin_geom::layout::{Layout, Placement};
use scan2twin_library::Library;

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

    /// Rebuilds the bank when the library's models changed since it was built;
    /// returns whether it did.
    pub fn refresh_library(&mut self) -> Result<bool, Error> {
        let library = open_library(&self.library_path)?;
        if fingerprint(&library)? == self.fingerprint {
            return Ok(false);
        }
        let (bank, fingerprint) = load_bank(&self.library_path)?;
        tracing::info!(library = %self.library_path.display(), models = fingerprint.len(), "library changed; model bank rebuilt");
        self.bank = bank;
        self.fingerprint = fingerprint;
        Ok(true)
    }
}

/// The library at `path`; refuses to create one (only `library import` does).
pub(super) fn open_library(path: &Path) -> Result<Library, Error> {
    if !path.is_file() {
        return Err(Error::NoLibrary(path.to_path_buf()));
    }
    Ok(Library::open(path)?)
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

pub(super) fn load_bank(path: &Path) -> Result<(ModelBank, Vec<(String, String)>), Error> {
    let library = open_library(path)?;
    let fingerprint = fingerprint(&library)?;
    if fingerprint.is_empty() {
        return Err(Error::EmptyLibrary(path.to_path_buf()));
    }
    Ok((crate::bank_from_library(library)?, fingerprint))
}
