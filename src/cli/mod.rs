//! Command-line front end: raw arguments become validated settings here, each
//! command lives in a file of its own, and every failure becomes one message on
//! stderr and an exit code (0 done, 1 failed at run time, 2 bad usage, 3 bad input file).

mod demo;
mod diff;
mod exit;
mod export;
mod info;
mod library;
mod progress;
mod register;
mod segment;
mod simulate;

use std::path::PathBuf;

use clap::{Parser, Subcommand};

pub use exit::exit_code;
#[allow(unused_imports)]
pub use exit::UsageError;

/// scan2twin keeps a factory's as-is layout current from laser scans.
#[derive(Debug, Parser)]
#[command(name = "scan2twin", version, about, long_about = None)]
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
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// What a scan or model file holds: format, exact point/triangle count, extents, fields.
    Info(info::Args),
    /// Facility-level changes between two layouts.
    Diff(diff::Args),
    /// Planner and viewer exports (visTABLE, Plant Simulation, glTF, SVG/PNG floor plan) and KPIs.
    Export(export::Args),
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
    init_logging(cli.verbose, cli.quiet);
    let settings = match scan2twin::config::Settings::load(cli.config.as_deref()) {
        Ok(s) => s,
        Err(err) => {
            eprintln!("error: {err}");
            return 3;
        }
    };
    let result = match cli.command {
        Command::Info(args) => info::run(&args),
        Command::Diff(args) => diff::run(&args),
        Command::Export(args) => export::run(&args, &settings),
        Command::Segment(args) => segment::run(&args),
        Command::Library(args) => library::run(&args, &settings),
        Command::Simulate(args) => simulate::run(&args, &settings),
        Command::Register(args) => register::run(&args, &settings),
        Command::Demo(args) => demo::run(&args, &settings),
    };
    match result {
        Ok(()) => 0,
        Err(err) => {
            eprintln!("error: {err:#}");
            exit_code(&err)
        }
    }
}

fn init_logging(verbose: u8, quiet: bool) {
    let level = match (quiet, verbose) {
        (true, _) => "error",
        (false, 0) => "warn",
        (false, 1) => "info",
        (false, 2) => "debug",
        _ => "trace",
    };
    let filter = tracing_subscriber::EnvFilter::try_from_env("SCAN2TWIN_LOG")
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(level));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}
