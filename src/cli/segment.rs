//! `scan2twin segment SCAN [--out REGIONS.json]`: automatic regions.

use std::path::PathBuf;

use anyhow::{Context, Result};

use scan2twin::config::Settings;
use scan2twin::ingest::ingest;
use scan2twin::segment::{segment, RegionsFile};

#[derive(Debug, clap::Args)]
#[command(after_help = super::FORMATS_HELP)]
pub struct Args {
    /// The scan to segment (PLY, PCD, XYZ/PTS/TXT/CSV, LAS/LAZ, E57).
    #[arg(value_name = "SCAN")]
    pub scan: PathBuf,
    /// Write regions.json here instead of printing it (docs/formats.md).
    #[arg(long, value_name = "REGIONS.json")]
    pub out: Option<PathBuf>,
}

/// Segments with the config's `[ingest]` and `[segment]` settings, as `register` does.
pub fn run(args: &Args, settings: &Settings) -> Result<()> {
    if let Some(out) = &args.out {
        super::files::check_out_dir(out)?;
    }
    let started = std::time::Instant::now();
    // The same downsampled cloud `register` segments (the file is never held whole).
    let observer = super::progress::read_observer("reading");
    let scan = ingest(&args.scan, &settings.ingest, Some(&observer))?;
    let read_secs = started.elapsed().as_secs_f64();
    let seg = segment(&scan.cloud, &settings.segment);
    tracing::info!(
        scan = %args.scan.display(),
        points = scan.points_read,
        voxels = scan.cloud.len(),
        regions = seg.regions.len(),
        read_secs,
        segment_secs = started.elapsed().as_secs_f64() - read_secs,
        "segmented"
    );
    let text = serde_json::to_string_pretty(&RegionsFile {
        regions: seg.regions,
    })? + "\n";
    match &args.out {
        Some(out) => {
            std::fs::write(out, text).with_context(|| format!("writing {}", out.display()))?
        }
        None => print!("{text}"),
    }
    Ok(())
}
