//! `scan2twin segment SCAN [--out REGIONS.json]`: automatic regions.

use std::path::PathBuf;

use anyhow::{Context, Result};

use scan2twin::io::read_cloud;
use scan2twin::segment::{segment, RegionsFile, SegmentParams};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scan to segment.
    pub scan: PathBuf,
    /// Write regions.json here instead of printing it.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(args: &Args) -> Result<()> {
    let started = std::time::Instant::now();
    let scan = read_cloud(&args.scan)?;
    let read_secs = started.elapsed().as_secs_f64();
    let seg = segment(&scan.cloud, &SegmentParams::default());
    tracing::info!(
        scan = %args.scan.display(),
        points = scan.cloud.len(),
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
