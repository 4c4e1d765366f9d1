//! `scan2twin library …`: import, list, filter, tag, untag and remove models.
//! Every command prints JSON on stdout; progress and per-file errors go to stderr.

use std::io::Read;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Subcommand;

use scan2twin::config::Settings;
use scan2twin::library::{Filter, ImportSettings, Library};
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
        #[arg(required = true)]
        paths: Vec<PathBuf>,
    },
    /// Every model, as a JSON array.
    List {
        #[arg(long)]
        db: Option<PathBuf>,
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
    /// Remove a model (its samples and tags too).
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
            paths,
        } => {
            let mut lib = open_or_create(db, settings)?;
            let import = ImportSettings {
                unit: *unit,
                up: *up,
                tags: tags.clone(),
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
        LibraryCommand::List { db } => print_json(&open(db, settings)?.list()?),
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
            print_json(&open(db, settings)?.remove(model.as_str())?)
        }
    }
}
