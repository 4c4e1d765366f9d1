//! `scan2twin library …`: import, list, filter, tag, untag, set attributes,
//! export, thumbnail and remove models. Every command prints JSON on stdout
//! (except `export`/`thumbnail`, which write a file); progress and per-file
//! errors go to stderr.

use std::io::Read;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Subcommand;

use scan2twin::config::Settings;
use scan2twin::library::attributes::parse_assignments;
use scan2twin::library::convert::{convert, OutFormat};
use scan2twin::library::{Filter, ImportSettings, Library};
use scan2twin::store::{ModelUse, Store};
use scan2twin::units::{LengthUnit, UpAxis};

use super::exit::BadInput;
use super::progress;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub command: LibraryCommand,
}

#[derive(Debug, Subcommand)]
pub enum LibraryCommand {
    /// Import model files or folders (recursive); prints one JSON object per model.
    Import {
        /// The catalogue (default: var/library.sqlite).
        #[arg(long)]
        db: Option<PathBuf>,
        /// The files' length unit (default: what the file declares, else m).
        #[arg(long, value_parser = parse_unit)]
        unit: Option<LengthUnit>,
        /// The files' up axis (default: what the file declares, else z).
        #[arg(long, value_parser = parse_up)]
        up: Option<UpAxis>,
        /// A tag for every imported model (repeatable).
        #[arg(long = "tag")]
        tags: Vec<String>,
        /// An attribute for every imported model, `key=value` (repeatable).
        #[arg(long = "attr")]
        attributes: Vec<String>,
        #[arg(required = true)]
        paths: Vec<PathBuf>,
    },
    /// Every model in service, as a JSON array (`--all`: retired versions too).
    List {
        #[arg(long)]
        db: Option<PathBuf>,
        #[arg(long)]
        all: bool,
    },
    /// Set planner attributes of a model: `key=value…` (`key=` removes one).
    Set {
        #[arg(long)]
        db: Option<PathBuf>,
        model: String,
        #[arg(required = true)]
        assignments: Vec<String>,
    },
    /// Write a model as STL or GLB (metres; z up for STL, y up for GLB unless --up).
    Export {
        #[arg(long)]
        db: Option<PathBuf>,
        model: String,
        #[arg(long, value_parser = parse_format)]
        format: OutFormat,
        #[arg(long, value_parser = parse_up)]
        up: Option<UpAxis>,
        #[arg(long)]
        out: PathBuf,
    },
    /// Write a model's thumbnail (PNG, rendered at import).
    Thumbnail {
        #[arg(long)]
        db: Option<PathBuf>,
        model: String,
        #[arg(long)]
        out: PathBuf,
    },
    /// Models within the filter's tolerances (the paper's filter JSON; `-` reads stdin).
    Filter {
        #[arg(long)]
        db: Option<PathBuf>,
        filter: PathBuf,
    },
    /// Add tags to a model.
    Tag {
        #[arg(long)]
        db: Option<PathBuf>,
        model: String,
        #[arg(required = true)]
        tags: Vec<String>,
    },
    /// Remove tags from a model.
    Untag {
        #[arg(long)]
        db: Option<PathBuf>,
        model: String,
        #[arg(required = true)]
        tags: Vec<String>,
    },
    /// Remove a model (its samples and tags too). Refused while the current
    /// layout (`<data_dir>/twin.sqlite`) places it; retired, kept for history,
    /// when only past layouts do.
    Remove {
        #[arg(long)]
        db: Option<PathBuf>,
        model: String,
    },
}

fn parse_unit(s: &str) -> Result<LengthUnit, String> {
    s.parse()
}

fn parse_up(s: &str) -> Result<UpAxis, String> {
    s.parse()
}

fn parse_format(s: &str) -> Result<OutFormat, String> {
    s.parse()
}

/// Where the twin store (if any) places `model`.
fn model_use(settings: &Settings, model: &str) -> Result<ModelUse> {
    let twin_db = settings.data_dir.join("twin.sqlite");
    if !twin_db.is_file() {
        return Ok(ModelUse::default());
    }
    Ok(Store::open(&twin_db)?.model_use(model)?)
}

fn write_file(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// The library for `import`, created when it does not exist yet.
fn open_or_create(db: &Option<PathBuf>, settings: &Settings) -> Result<Library> {
    let path = db.clone().unwrap_or_else(|| settings.library_db());
    Ok(Library::open(&path)?)
}

/// An existing library: reading or editing commands never create one (a typo
/// in `--db` must not look like an empty library).
fn open(db: &Option<PathBuf>, settings: &Settings) -> Result<Library> {
    let path = db.clone().unwrap_or_else(|| settings.library_db());
    if !path.is_file() {
        return Err(BadInput(format!(
            "{}: no model library there (create one with `scan2twin library import --db {} FILES…`)",
            path.display(),
            path.display()
        ))
        .into());
    }
    Ok(Library::open(&path)?)
}

fn print_json<T: serde::Serialize>(value: &T) -> Result<()> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}

pub fn run(args: &Args, settings: &Settings) -> Result<()> {
    match &args.command {
        LibraryCommand::Import {
            db,
            unit,
            up,
            tags,
            attributes,
            paths,
        } => {
            let mut attrs = std::collections::BTreeMap::new();
            for (k, v) in parse_assignments(attributes).map_err(|e| BadInput(e.to_string()))? {
                if let Some(v) = v {
                    attrs.insert(k, v);
                }
            }
            let mut lib = open_or_create(db, settings)?;
            let import = ImportSettings {
                unit: *unit,
                up: *up,
                tags: tags.clone(),
                attributes: attrs,
            };
            let bar = progress::bar(0, "importing");
            let outcomes = lib.import(paths, &import, |p| {
                bar.set_length(p.total as u64);
                bar.set_position(p.index as u64);
                bar.set_message(p.path.display().to_string());
            });
            bar.finish_and_clear();
            let mut failed = 0usize;
            for outcome in &outcomes {
                match &outcome.result {
                    Ok(imported) => println!("{}", serde_json::to_string(imported)?),
                    Err(e) => {
                        failed += 1;
                        eprintln!("error: {e}");
                    }
                }
            }
            if failed > 0 {
                return Err(BadInput(format!(
                    "{failed} of {} files could not be imported",
                    outcomes.len()
                ))
                .into());
            }
            Ok(())
        }
        LibraryCommand::List { db, all } => {
            let lib = open(db, settings)?;
            print_json(&if *all { lib.list_all()? } else { lib.list()? })
        }
        LibraryCommand::Set {
            db,
            model,
            assignments,
        } => {
            let changes = parse_assignments(assignments).map_err(|e| BadInput(e.to_string()))?;
            print_json(&open(db, settings)?.set_attributes(model.as_str(), &changes)?)
        }
        LibraryCommand::Export {
            db,
            model,
            format,
            up,
            out,
        } => {
            let lib = open(db, settings)?;
            let record = lib.get(model.as_str())?;
            write_file(out, &convert(&record, *format, *up)?)
        }
        LibraryCommand::Thumbnail { db, model, out } => {
            let lib = open(db, settings)?;
            let png = lib.thumbnail(model.as_str())?.ok_or_else(|| {
                BadInput(format!(
                    "model {model:?} has no thumbnail (it could not be rendered at import)"
                ))
            })?;
            write_file(out, &png)
        }
        LibraryCommand::Filter { db, filter } => {
            let text = if filter.as_os_str() == "-" {
                let mut s = String::new();
                std::io::stdin()
                    .read_to_string(&mut s)
                    .context("reading the filter from stdin")?;
                s
            } else {
                std::fs::read_to_string(filter).map_err(|e| scan2twin::io::Error::io(filter, e))?
            };
            let parsed =
                Filter::from_json(&text).with_context(|| format!("filter {}", filter.display()))?;
            print_json(&open(db, settings)?.filter(&parsed)?)
        }
        LibraryCommand::Tag { db, model, tags } => {
            print_json(&open(db, settings)?.tag(model.as_str(), tags)?)
        }
        LibraryCommand::Untag { db, model, tags } => {
            print_json(&open(db, settings)?.untag(model.as_str(), tags)?)
        }
        LibraryCommand::Remove { db, model } => {
            let mut lib = open(db, settings)?;
            let name = lib.get(model.as_str())?.name;
            let used = model_use(settings, &name)?;
            let done = lib
                .remove_unless_used(name.as_str(), &used.current_facilities, used.in_history())
                .map_err(|e| match e {
                    scan2twin::library::Error::InUse { .. } => BadInput(e.to_string()).into(),
                    other => anyhow::Error::from(other),
                })?;
            print_json(&done)
        }
    }
}
