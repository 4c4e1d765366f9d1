//! Command-line front end: raw arguments become validated settings here, each
//! command lives in a file of its own, and every failure becomes one message on
//! stderr and an exit code (0 done, 1 failed at run time, 2 bad usage, 3 bad input file).

mod compare;
mod demo;
mod diff;
mod exit;
mod export;
mod files;
mod from_scan;
mod import;
mod info;
mod library;
mod logging;
mod progress;
mod register;
mod segment;
mod serve;
mod simulate;
mod table;

use std::path::PathBuf;

use clap::{Parser, Subcommand};

pub use exit::exit_code;
#[allow(unused_imports)]
pub use exit::UsageError;

/// Where the files a person writes are described; every `--help` that reads one says so.
pub const FORMATS_HELP: &str = "File formats (filter, regions, scene, layout, diff): docs/formats.md in the scan2twin sources.";

/// scan2twin keeps a factory's as-is layout current from laser scans.
#[derive(Debug, Parser)]
#[command(name = "scan2twin", version, about, long_about = None, after_help = FORMATS_HELP)]
pub struct Cli {
    /// Configuration file (TOML). Without one, everything lives under ./var.
    #[arg(long, global = true, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// More log output (repeat for more).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
    /// Only errors.
    #[arg(short, long, global = true)]
    pub quiet: bool,
    /// Log lines as human-readable text or as one JSON object each (for log collectors).
    #[arg(long, global = true, value_enum, default_value = "text")]
    pub log_format: LogFormat,
    #[command(subcommand)]
    pub command: Command,
}

/// How log lines are written to stderr.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LogFormat {
    Text,
    Json,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// What a scan or model file holds: format, exact point/triangle count, extents, fields.
    Info(info::Args),
    /// Facility-level changes between two layouts.
    Diff(diff::Args),
    /// Planner and viewer exports (visTABLE, Plant Simulation, glTF, SVG/PNG, IFC, DXF) and KPIs.
    Export(export::Args),
    /// A planned layout (layout.json, visTABLE XLSX, Plant Simulation CSV, DXF) against the as-is one.
    Compare(compare::Args),
    /// Automatic regions: the building out, one region per facility.
    Segment(segment::Args),
    /// The model library: import, list, filter, tag, untag, remove.
    Library(library::Args),
    /// A simulated terrestrial laser scan (of a scene, a random hall, or a rescan).
    Simulate(simulate::Args),
    /// Place the right library model in every region of a scan.
    Register(register::Args),
    /// The whole job end to end on generated sample data.
    Demo(demo::Args),
    /// Run the daemon: watch the inbox, process every scan, serve the HTTP API.
    Serve(serve::Args),
}

/// Parses the arguments, runs the command and returns the process exit code.
pub fn run() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    let serving = matches!(cli.command, Command::Serve(_));
    if !serving {
        quiet_broken_pipe();
    }
    logging::init(&logging::Choice {
        verbose: cli.verbose,
        quiet: cli.quiet,
        format: cli.log_format,
        serving,
    });
    let settings = match scan2twin::config::Settings::load(cli.config.as_deref()) {
        Ok(s) => s,
        Err(err) => {
            eprintln!("error: {err}");
            return 3;
        }
    };
    let bars = logging::bars_wanted(cli.log_format, cli.quiet);
    let result = match cli.command {
        Command::Info(args) => info::run(&args),
        Command::Diff(args) => diff::run(&args, &settings),
        Command::Export(args) => export::run(&args, &settings),
        Command::Compare(args) => compare::run(&args, &settings),
        Command::Segment(args) => segment::run(&args, &settings),
        Command::Library(args) => library::run(&args, &settings),
        Command::Simulate(args) => simulate::run(&args, &settings),
        Command::Register(args) => register::run(&args, &settings),
        Command::Demo(args) => demo::run(&args, &settings),
        Command::Serve(args) => serve::run(&args, &settings, bars),
    };
    match result {
        Ok(()) => 0,
        Err(err) => {
            eprintln!("error: {}", report(&err));
            exit_code(&err)
        }
    }
}

/// A one-shot command whose output is piped into `head` ends when the reader
/// goes away, as `cat` does, instead of panicking in `println!`: the Rust
/// runtime ignores SIGPIPE, and this restores the default. The daemon keeps
/// ignoring it (a client that hangs up must not stop the service).
fn quiet_broken_pipe() {
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to its default before any thread
    // that could be writing to a pipe is started; no handler is installed.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// The error and its causes on one line, each said once: a cause whose text
/// the message before it already holds (`file: No such file…` then `No such
/// file…`) is not repeated.
fn report(err: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
        if out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}
