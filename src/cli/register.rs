//! `scan2twin register SCAN --library F [--regions R.json] [--initial LAYOUT.json] [--dof 4|6] [--seed N] --out LAYOUT.json`:
//! place the right library model in every region (automatic regions without `--regions`);
//! with `--initial`, carry that layout onto the scan first (tracking: facility ids kept).
//! Parses the arguments, calls [`scan2twin::twin::Twin::process`] and prints.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use scan2twin::config::Settings;
use scan2twin::library::LibraryLocation;
use scan2twin::register::icp::Dof;
use scan2twin::register::pipeline::RegisterParams;
use scan2twin::twin::{ScanInput, ScanReport, Twin};
use scan2twin::viz::{Viz, VizOptions};

use super::exit::UsageError;
use super::files::{check_out_dir, read_layout, read_regions};

/// Degrees of freedom of the search.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DofArg {
    /// Upright machines: x, y, z and yaw.
    #[value(name = "4")]
    Four,
    /// Any orientation.
    #[value(name = "6")]
    Six,
}

#[derive(Debug, clap::Args)]
#[command(after_help = super::FORMATS_HELP)]
pub struct Args {
    /// The scan (PLY, PCD, XYZ/PTS/TXT/CSV, LAS/LAZ, E57).
    #[arg(value_name = "SCAN")]
    pub scan: PathBuf,
    /// The model library (default: var/library.sqlite); it must exist and hold models.
    #[arg(long, value_name = "FILE")]
    pub library: Option<PathBuf>,
    /// Regions around machines (regions.json, docs/formats.md); without it the scan is segmented automatically.
    #[arg(long, value_name = "REGIONS.json")]
    pub regions: Option<PathBuf>,
    /// A previous layout.json: its facilities are re-registered from their poses
    /// first and keep their ids; only what they do not explain is registered afresh.
    #[arg(long, conflicts_with = "regions", value_name = "LAYOUT.json")]
    pub initial: Option<PathBuf>,
    /// 4: upright machines (x, y, z, yaw); 6: any orientation (default: the
    /// config's `[register] dof`, else 4).
    #[arg(long, value_enum)]
    pub dof: Option<DofArg>,
    /// Seed of the random hypotheses, same seed same layout (default: the
    /// config's `[register] seed`, else 1).
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// Register every region with this library model only (skips the size preselection).
    #[arg(long, value_name = "NAME")]
    pub model: Option<String>,
    /// Relative size tolerance of the preselection (0.1 = ±10 %; default 0.15).
    #[arg(long, value_name = "T")]
    pub tolerance: Option<f64>,
    /// Where to write layout.json; its folder must exist.
    #[arg(long, value_name = "LAYOUT.json")]
    pub out: PathBuf,
    /// Also log the scan, regions, placed models and changes to this Rerun file.
    #[arg(long, value_name = "FILE.rrd")]
    pub rerun: Option<PathBuf>,
}

/// The `--rerun FILE.rrd` recording of a CLI run; refused (bad usage) by a
/// build without Rerun support, a WARN for anything else.
pub fn open_viz(
    file: Option<PathBuf>,
    settings: &Settings,
    library: impl Into<LibraryLocation>,
) -> Result<Viz> {
    let options = VizOptions::for_file(file, settings.rerun.max_points, library);
    Viz::open_best_effort(&options).map_err(|e| UsageError(format!("--rerun: {e}")).into())
}

pub fn run(args: &Args, settings: &Settings) -> Result<()> {
    check_out_dir(&args.out)?;
    let previous = args.initial.as_deref().map(read_layout).transpose()?;
    let regions = args.regions.as_deref().map(read_regions).transpose()?;
    // Flags override the config, the config the defaults.
    let configured = settings.twin_params().register;
    let mut register = RegisterParams {
        dof: match args.dof {
            Some(DofArg::Four) => Dof::Four,
            Some(DofArg::Six) => Dof::Six,
            None => configured.dof,
        },
        seed: args.seed.unwrap_or(configured.seed),
        ..configured
    };
    if let Some(t) = args.tolerance {
        if !(t.is_finite() && (0.0..10.0).contains(&t)) {
            return Err(UsageError(format!(
                "--tolerance {t}: a relative tolerance from 0 to 10 (0.1 = ±10 %)"
            ))
            .into());
        }
        register.candidates.tolerance = t;
    }
    // `--library FILE`, else the library `[library]` names (SQLite or PostgreSQL).
    let library = match &args.library {
        Some(file) => LibraryLocation::Sqlite(file.clone()),
        None => settings.library_location()?,
    };
    let mut viz = open_viz(args.rerun.clone(), settings, &library)?;
    let mut twin = Twin::open(&library, settings.twin_params().with_register(register))?;
    if let Some(model) = &args.model {
        twin.force_model(model)?;
    }
    let input = ScanInput {
        regions,
        progress: Some(super::progress::read_observer("reading")),
        ..scan_input(&args.scan, previous.as_ref())
    };
    let report = twin.process(&input, previous.as_ref())?;
    let text = serde_json::to_string_pretty(&report.layout)? + "\n";
    std::fs::write(&args.out, text).with_context(|| format!("writing {}", args.out.display()))?;
    print_report(&report);
    viz.log_scan(&report, previous.as_ref());
    viz.flush(std::time::Duration::from_secs(30));
    Ok(())
}

/// A scan as the CLI hands it over: its id follows the previous layout's
/// (`S-000001` for a first scan, so ids rise along a chain of rescans as the
/// daemon's do) and its time is the file's modification time (RFC 3339).
pub fn scan_input(path: &Path, previous: Option<&scan2twin::layout::Layout>) -> ScanInput {
    // A previous layout without a numbered id (an older file) was a first scan.
    let number = previous.map_or(1, |l| {
        l.scan
            .id
            .as_deref()
            .and_then(|id| id.strip_prefix("S-"))
            .and_then(|n| n.parse::<u64>().ok())
            .map_or(2, |n| n + 1)
    });
    let time = std::fs::metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .map(|t| scan2twin::store::format_time(t.into()));
    ScanInput {
        path: path.to_path_buf(),
        id: Some(format!("S-{number:06}")),
        time,
        ..Default::default()
    }
}

fn print_report(report: &ScanReport) {
    for p in &report.layout.placements {
        eprintln!(
            "{} {}: {} ({:?}) fitness {:.3} coverage {:.3} rmse {:.4} m",
            p.facility, p.region, p.model, p.status, p.fitness, p.coverage, p.rmse_m
        );
    }
    for f in &report.facilities {
        let how = serde_json::to_string(&f.resolution).unwrap_or_default();
        eprintln!(
            "{} {}: {how} (step 1 fitness {:.3} coverage {:.3}, {:.2} s)",
            f.facility, f.model, f.step1_fitness, f.step1_coverage, f.step1_secs
        );
    }
    let t = report.timings;
    eprintln!(
        "{} facilities; read {:.2} s ({} points as {} voxels), alignment {:.2} s, segmentation {:.2} s, registration {:.2} s, total {:.2} s",
        report.layout.placements.len(),
        t.read_secs,
        report.layout.scan.points,
        report.points.cloud.len(),
        t.align_secs,
        t.segment_secs,
        t.register_secs,
        t.total_secs
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use scan2twin::layout::Layout;

    fn layout_with_id(id: Option<&str>) -> Layout {
        let mut l = Layout::default();
        l.scan.id = id.map(str::to_string);
        l
    }

    #[test]
    fn scan_ids_rise_along_a_chain_of_rescans_and_times_are_the_files() {
        let file = std::env::current_exe().unwrap_or_default();
        let first = scan_input(&file, None);
        assert_eq!(first.id.as_deref(), Some("S-000001"));
        let time = first.time.unwrap_or_default();
        assert!(time.len() == 24 && time.ends_with('Z'), "{time}");
        let next = scan_input(&file, Some(&layout_with_id(Some("S-000041"))));
        assert_eq!(next.id.as_deref(), Some("S-000042"));
        let after_old = scan_input(&file, Some(&layout_with_id(None)));
        assert_eq!(after_old.id.as_deref(), Some("S-000002"));
        assert_eq!(scan_input(Path::new("/no/such/scan.ply"), None).time, None);
    }
}
