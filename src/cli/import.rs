//! `scan2twin library import`: model files and folders into the library, one
//! JSON object per model on stdout; progress (a bar on a terminal, a line per
//! model otherwise), warnings and each failing file's error, said once, on stderr.
//! Afterwards every model's registration preparation is stored beside the
//! catalogue (`register::stored`), built only where none is current.

use std::cell::OnceCell;
use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::Result;

use scan2twin::library::attributes::parse_assignments;
use scan2twin::library::{ImportProgress, ImportSettings, ImportStatus, Library, LibraryLocation};
use scan2twin::units::{LengthUnit, UpAxis};

use super::exit::BadInput;
use super::progress;

/// What `library import` was asked to do.
pub struct Request<'a> {
    pub unit: Option<LengthUnit>,
    pub up: Option<UpAxis>,
    pub tags: &'a [String],
    pub attributes: &'a [String],
    pub force: bool,
    pub paths: &'a [PathBuf],
}

/// Reports each file as it is started: the bar on a terminal (made at the
/// first file, once the count is known), else a line; nothing with `-q`,
/// which leaves only errors on stderr.
struct Progress {
    terminal: bool,
    quiet: bool,
    bar: OnceCell<indicatif::ProgressBar>,
}

impl Progress {
    fn new() -> Self {
        Self {
            terminal: std::io::stderr().is_terminal(),
            quiet: tracing::level_filters::LevelFilter::current() < tracing::Level::WARN,
            bar: OnceCell::new(),
        }
    }

    fn file(&self, p: &ImportProgress<'_>) {
        if self.quiet {
            return;
        }
        if !self.terminal {
            eprintln!(
                "importing {}/{}: {}",
                p.index + 1,
                p.total,
                p.path.display()
            );
            return;
        }
        let bar = self
            .bar
            .get_or_init(|| progress::bar(p.total as u64, "importing"));
        bar.set_position(p.index as u64);
        bar.set_message(p.path.display().to_string());
    }

    fn finish(&self) {
        if let Some(bar) = self.bar.get() {
            bar.finish_and_clear();
        }
    }
}

pub fn run(db: &LibraryLocation, request: &Request<'_>) -> Result<()> {
    let mut attributes = std::collections::BTreeMap::new();
    for (k, v) in parse_assignments(request.attributes).map_err(|e| BadInput(e.to_string()))? {
        if let Some(v) = v {
            attributes.insert(k, v);
        }
    }
    let mut lib = db.open()?;
    let settings = ImportSettings {
        unit: request.unit,
        up: request.up,
        tags: request.tags.to_vec(),
        attributes,
        force: request.force,
    };
    let progress = Progress::new();
    let outcomes = lib.import(request.paths, &settings, |p| progress.file(&p));
    progress.finish();
    let mut failed = 0usize;
    for outcome in &outcomes {
        match &outcome.result {
            Ok(imported) => {
                println!("{}", serde_json::to_string(imported)?);
                if imported.status == ImportStatus::Replaced && request.force && !progress.quiet {
                    eprintln!(
                        "re-imported {} as {} (id {}, unit {})",
                        outcome.path.display(),
                        imported.model.name,
                        imported.model.id,
                        imported.model.unit
                    );
                }
            }
            Err(e) => {
                failed += 1;
                eprintln!("error: {e}");
            }
        }
    }
    prepare(lib)?;
    if failed > 0 {
        return Err(BadInput(format!(
            "{failed} of {} files could not be imported",
            outcomes.len()
        ))
        .into());
    }
    Ok(())
}

/// Stores every model's registration preparation beside the catalogue (built
/// only where none is current), so the first registration after a start costs
/// what a warm one does.
fn prepare(lib: Library) -> Result<()> {
    let started = std::time::Instant::now();
    let bank = scan2twin::twin::bank_from_library(lib)?;
    let ready = bank.store_preparations();
    let counts = bank.preparation_counts();
    tracing::info!(
        models = bank.entries().len(),
        ready,
        built = counts.computed,
        stale = counts.stale,
        secs = started.elapsed().as_secs_f64(),
        "registration preparations stored"
    );
    Ok(())
}
