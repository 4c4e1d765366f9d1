//! `scan2twin library …`: import, import from a scan ([`super::from_scan`]), list, filter, tag, untag, set attributes,
//! export, thumbnail and remove models. `list` and `filter` print a table on a
//! terminal and JSON with `--json` or when stdout is piped; the others print
//! JSON (except `export`/`thumbnail`, which write a file). Progress, warnings and
//! per-file errors go to stderr. A model is named by its name or by its id.

use std::io::Read;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Subcommand;

use scan2twin::config::Settings;
use scan2twin::library::attributes::parse_assignments;
use scan2twin::library::convert::{convert, OutFormat};
use scan2twin::library::{Filter, Library, ModelKey};
use scan2twin::store::{ModelUse, Store, StoreUrl};
use scan2twin::units::{LengthUnit, UpAxis};

use super::exit::BadInput;
use super::files::open_library;
use super::table;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub command: LibraryCommand,
}

#[derive(Debug, Subcommand)]
pub enum LibraryCommand {
    /// Import model files or folders (recursive); prints one JSON object per model.
    Import {
        /// The model library to import into; created when it does not exist
        /// (default: var/library.sqlite, or the config's `library`).
        #[arg(long, value_name = "FILE")]
        db: Option<PathBuf>,
        /// The files' length unit (default: what the file declares, else m).
        #[arg(long)]
        unit: Option<LengthUnit>,
        /// The files' up axis (default: what the file declares, else z).
        #[arg(long)]
        up: Option<UpAxis>,
        /// A tag for every imported model (repeatable).
        #[arg(long = "tag", value_name = "TAG")]
        tags: Vec<String>,
        /// An attribute for every imported model, `key=value` (repeatable).
        #[arg(long = "attr", value_name = "KEY=VALUE")]
        attributes: Vec<String>,
        /// Read files again that are already in the library (e.g. with another
        /// --unit); each keeps its name, tags and attributes.
        #[arg(long)]
        force: bool,
        /// Model files (STL, OBJ, PLY, glTF/GLB, STEP, DAE, or a scan format) or folders, walked recursively.
        #[arg(required = true, value_name = "PATH")]
        paths: Vec<PathBuf>,
    },
    /// A machine without CAD becomes a model from its own points in a scan
    /// (a region's or a dummy facility's box); with --facility the layout's
    /// placement switches to it. Prints one JSON object.
    ImportFromScan(super::from_scan::Args),
    /// Every model in service: a table on a terminal, else a JSON array.
    List {
        /// The model library (default: var/library.sqlite, or the config's `library`).
        #[arg(long, value_name = "FILE")]
        db: Option<PathBuf>,
        /// Retired versions too (kept for the layouts that name them).
        #[arg(long)]
        all: bool,
        /// Print the JSON array even on a terminal.
        #[arg(long)]
        json: bool,
    },
    /// Set planner attributes of a model: `key=value…` (`key=` removes one).
    Set {
        /// The model library (default: var/library.sqlite, or the config's `library`).
        #[arg(long, value_name = "FILE")]
        db: Option<PathBuf>,
        /// The model: its name or its id (as `library import` and `list` print them).
        #[arg(value_name = "MODEL")]
        model: String,
        /// `key=value` sets an attribute, `key=` removes it.
        #[arg(required = true, value_name = "KEY=VALUE")]
        assignments: Vec<String>,
    },
    /// Write a model as STL or GLB (metres; z up for STL, y up for GLB unless --up).
    Export {
        /// The model library (default: var/library.sqlite, or the config's `library`).
        #[arg(long, value_name = "FILE")]
        db: Option<PathBuf>,
        /// The model: its name or its id (as `library import` and `list` print them).
        #[arg(value_name = "MODEL")]
        model: String,
        /// `stl` or `glb`.
        #[arg(long)]
        format: OutFormat,
        /// The written file's up axis, z or y (default: z for STL, y for GLB).
        #[arg(long)]
        up: Option<UpAxis>,
        /// The file to write.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
    /// Write a model's thumbnail (PNG, rendered at import).
    Thumbnail {
        /// The model library (default: var/library.sqlite, or the config's `library`).
        #[arg(long, value_name = "FILE")]
        db: Option<PathBuf>,
        /// The model: its name or its id (as `library import` and `list` print them).
        #[arg(value_name = "MODEL")]
        model: String,
        /// The PNG file to write.
        #[arg(long, value_name = "FILE.png")]
        out: PathBuf,
    },
    /// Models within the filter's tolerances: a table on a terminal, else a JSON array.
    #[command(after_help = super::FORMATS_HELP)]
    Filter {
        /// The model library (default: var/library.sqlite, or the config's `library`).
        #[arg(long, value_name = "FILE")]
        db: Option<PathBuf>,
        /// The filter, a JSON file (docs/formats.md); `-` reads it from stdin.
        #[arg(value_name = "FILTER.json")]
        filter: PathBuf,
        /// Print the JSON array even on a terminal.
        #[arg(long)]
        json: bool,
    },
    /// Add tags to a model.
    Tag(TagArgs),
    /// Remove tags from a model.
    Untag(TagArgs),
    /// Remove a model (its samples and tags too). Refused while the current
    /// layout (the twin store: `[store] url`, default `<data_dir>/twin.sqlite`)
    /// places it; retired, kept for history,
    /// when only past layouts do.
    Remove {
        /// The model library (default: var/library.sqlite, or the config's `library`).
        #[arg(long, value_name = "FILE")]
        db: Option<PathBuf>,
        /// The model: its name or its id (as `library import` and `list` print them).
        #[arg(value_name = "MODEL")]
        model: String,
    },
}

// The arguments of `tag` and `untag` (no doc comment: the variants' docs are their help).
#[derive(Debug, clap::Args)]
pub struct TagArgs {
    /// The model library (default: var/library.sqlite, or the config's `library`).
    #[arg(long, value_name = "FILE")]
    db: Option<PathBuf>,
    /// The model: its name or its id (as `library import` and `list` print them).
    #[arg(value_name = "MODEL")]
    model: String,
    /// One or more tags.
    #[arg(required = true, value_name = "TAG")]
    tags: Vec<String>,
}

/// Where the twin store (if any: a SQLite file not made yet places nothing) places `model`.
fn model_use(settings: &Settings, model: &str) -> Result<ModelUse> {
    let url = settings.store_url()?;
    if let StoreUrl::Sqlite(path) = &url {
        if !path.is_file() {
            return Ok(ModelUse::default());
        }
    }
    Ok(Store::open_url(&url)?.model_use(model)?)
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// The name of the model `key` names: a name, else an id as import and list
/// print it (a model literally named `12` wins over id 12).
fn model_name(lib: &Library, key: &str) -> Result<String> {
    if let Some(m) = lib.find(ModelKey::Name(key))? {
        return Ok(m.name);
    }
    match key.parse::<i64>() {
        Ok(id) => Ok(lib.get(ModelKey::Id(id))?.name),
        Err(_) => Ok(lib.get(key)?.name),
    }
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
            force,
            paths,
        } => {
            let db = super::files::library_location(db, settings)?;
            let request = super::import::Request {
                unit: *unit,
                up: *up,
                tags,
                attributes,
                force: *force,
                paths,
            };
            super::import::run(&db, &request)
        }
        LibraryCommand::ImportFromScan(args) => super::from_scan::run(args, settings),
        LibraryCommand::List { db, all, json } => {
            let lib = open_library(db, settings)?;
            let models = if *all { lib.list_all()? } else { lib.list()? };
            print_table_or_json(&models, *json, table::models)
        }
        LibraryCommand::Set {
            db,
            model,
            assignments,
        } => {
            let changes = parse_assignments(assignments).map_err(|e| BadInput(e.to_string()))?;
            let mut lib = open_library(db, settings)?;
            let name = model_name(&lib, model)?;
            print_json(&lib.set_attributes(name.as_str(), &changes)?)
        }
        LibraryCommand::Export {
            db,
            model,
            format,
            up,
            out,
        } => {
            let lib = open_library(db, settings)?;
            let record = lib.get(model_name(&lib, model)?.as_str())?;
            write_file(out, &convert(&record, *format, *up)?)
        }
        LibraryCommand::Thumbnail { db, model, out } => thumbnail(settings, db, model, out),
        LibraryCommand::Filter { db, filter, json } => {
            let parsed = read_filter(filter)?;
            let found = open_library(db, settings)?.filter(&parsed)?;
            print_table_or_json(&found, *json, table::matches)
        }
        LibraryCommand::Tag(t) => {
            let mut lib = open_library(&t.db, settings)?;
            let name = model_name(&lib, &t.model)?;
            print_json(&lib.tag(name.as_str(), &t.tags)?)
        }
        LibraryCommand::Untag(t) => {
            let mut lib = open_library(&t.db, settings)?;
            let name = model_name(&lib, &t.model)?;
            print_json(&lib.untag(name.as_str(), &t.tags)?)
        }
        LibraryCommand::Remove { db, model } => remove(settings, db, model),
    }
}

/// A table on a terminal, else the JSON (see [`table::wants_json`]).
fn print_table_or_json<T: serde::Serialize>(
    rows: &[T],
    json: bool,
    as_table: impl Fn(&[T]) -> String,
) -> Result<()> {
    if table::wants_json(json) {
        print_json(&rows)
    } else {
        print!("{}", as_table(rows));
        Ok(())
    }
}

/// `library thumbnail`: the PNG rendered at import, written to `out`.
fn thumbnail(settings: &Settings, db: &Option<PathBuf>, model: &str, out: &Path) -> Result<()> {
    let lib = open_library(db, settings)?;
    let png = lib
        .thumbnail(model_name(&lib, model)?.as_str())?
        .ok_or_else(|| {
            BadInput(format!(
                "model {model:?} has no thumbnail (it could not be rendered at import)"
            ))
        })?;
    write_file(out, &png)
}

/// The filter file of `library filter` (`-`: stdin).
fn read_filter(filter: &Path) -> Result<Filter> {
    let text = if filter.as_os_str() == "-" {
        let mut s = String::new();
        std::io::stdin()
            .read_to_string(&mut s)
            .context("reading the filter from stdin")?;
        s
    } else {
        std::fs::read_to_string(filter).map_err(|e| scan2twin::io::Error::io(filter, e))?
    };
    Filter::from_json(&text).with_context(|| format!("filter {}", filter.display()))
}

/// `library remove`: refused while the current layout places the model.
fn remove(settings: &Settings, db: &Option<PathBuf>, model: &str) -> Result<()> {
    let mut lib = open_library(db, settings)?;
    let name = model_name(&lib, model)?;
    let used = model_use(settings, &name)?;
    let done = lib
        .remove_unless_used(name.as_str(), &used.current_facilities, used.in_history())
        .map_err(|e| match e {
            scan2twin::library::Error::InUse { .. } => BadInput(e.to_string()).into(),
            other => anyhow::Error::from(other),
        })?;
    print_json(&done)
}
