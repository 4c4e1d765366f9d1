//! `scan2twin register SCAN --library F [--regions R.json] [--initial LAYOUT.json] [--dof 4|6] [--seed N] --out LAYOUT.json`:
//! place the right library model in every region (automatic regions without `--regions`);
//! with `--initial`, carry that layout onto the scan first (tracking: facility ids kept).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};

use scan2twin::cloud::Aabb;
use scan2twin::config::Settings;
use scan2twin::io::read_cloud;
use scan2twin::layout::{Layout, ScanRef};
use scan2twin::library::{import::sha256_file, Library};
use scan2twin::register::bank::ModelBank;
use scan2twin::register::icp::Dof;
use scan2twin::register::layout::to_layout;
use scan2twin::register::pipeline::{
    register_regions, register_segmented, RegionInput, RegisterParams,
};
use scan2twin::segment::{segment, RegionsFile, SegmentParams};
use scan2twin::track::{track, TrackParams};

use super::exit::UsageError;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scan.
    pub scan: PathBuf,
    /// The model library (default: var/library.sqlite).
    #[arg(long)]
    pub library: Option<PathBuf>,
    /// Regions around machines (regions.json); without it the scan is segmented automatically.
    #[arg(long)]
    pub regions: Option<PathBuf>,
    /// A previous layout.json: its facilities are re-registered from their poses
    /// first and keep their ids; only what they do not explain is registered afresh.
    #[arg(long, conflicts_with = "regions")]
    pub initial: Option<PathBuf>,
    /// 4: upright machines (x, y, z, yaw); 6: any orientation.
    #[arg(long, default_value_t = 4)]
    pub dof: u8,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Where to write layout.json.
    #[arg(long)]
    pub out: PathBuf,
}

fn read_regions(path: &PathBuf) -> Result<Vec<RegionInput>> {
    let text = std::fs::read_to_string(path).map_err(|e| scan2twin::io::Error::io(path, e))?;
    let file: RegionsFile = serde_json::from_str(&text)
        .map_err(|e| scan2twin::io::Error::format(path, format!("not a regions.json: {e}")))?;
    Ok(file
        .regions
        .into_iter()
        .map(|r| RegionInput {
            bounds: Aabb::from_corners(r.min, r.max),
            id: r.id,
        })
        .collect())
}

pub fn run(args: &Args, settings: &Settings) -> Result<()> {
    let dof = match args.dof {
        4 => Dof::Four,
        6 => Dof::Six,
        other => return Err(UsageError(format!("--dof must be 4 or 6, not {other}")).into()),
    };
    let started = Instant::now();
    let scan = read_cloud(&args.scan)?;
    if scan.cloud.is_empty() {
        return Err(scan2twin::io::Error::format(&args.scan, "scan holds no points").into());
    }
    let read_secs = started.elapsed().as_secs_f64();
    if let Some(initial) = &args.initial {
        return run_tracking(args, settings, dof, initial, &scan.cloud, read_secs);
    }
    // Automatic regions are registered each on its own points, so a wall, a column
    // or a turned neighbour inside a region's box does not join the machine.
    let (regions, seg) = match &args.regions {
        Some(path) => (read_regions(path)?, None),
        None => {
            let seg = segment(&scan.cloud, &SegmentParams::default());
            let regions = seg
                .regions
                .iter()
                .map(|r| RegionInput {
                    bounds: r.aabb(),
                    id: r.id.clone(),
                })
                .collect();
            (regions, Some(seg))
        }
    };
    let segment_secs = started.elapsed().as_secs_f64() - read_secs;
    let lib_path = args
        .library
        .clone()
        .unwrap_or_else(|| settings.library_db());
    let lib = Library::open(&lib_path)?;
    let records = lib.list()?;
    let bank = ModelBank::from_library(lib)?;
    let params = RegisterParams {
        dof,
        seed: args.seed,
        ..Default::default()
    };
    let t = Instant::now();
    let outcomes = match &seg {
        Some(seg) => register_segmented(&scan.cloud, seg, &bank, &params),
        None => register_regions(&scan.cloud, &regions, &bank, &params),
    };
    let register_secs = t.elapsed().as_secs_f64();
    let sha256 = sha256_file(&args.scan)?;
    let scan_ref = ScanRef {
        file: args.scan.display().to_string(),
        points: scan.cloud.len() as u64,
        sha256,
    };
    let layout = to_layout(
        &outcomes,
        |i| [records[i].length_m, records[i].width_m, records[i].height_m],
        scan_ref,
    );
    let text = serde_json::to_string_pretty(&layout)? + "\n";
    std::fs::write(&args.out, text).with_context(|| format!("writing {}", args.out.display()))?;
    for (p, o) in layout.placements.iter().zip(&outcomes) {
        eprintln!(
            "{} {}: {} ({:?}) fitness {:.3} coverage {:.3} rmse {:.4} m, {:.2} s",
            p.facility, p.region, p.model, p.status, p.fitness, p.coverage, p.rmse_m, o.seconds
        );
    }
    eprintln!(
        "{} regions; read {:.2} s, regions {:.2} s, registration {:.2} s",
        regions.len(),
        read_secs,
        segment_secs,
        register_secs
    );
    Ok(())
}

fn read_layout(path: &PathBuf) -> Result<Layout> {
    let text = std::fs::read_to_string(path).map_err(|e| scan2twin::io::Error::io(path, e))?;
    Ok(serde_json::from_str(&text)
        .map_err(|e| scan2twin::io::Error::format(path, format!("not a layout.json: {e}")))?)
}

/// `--initial`: tracking instead of registration from scratch.
fn run_tracking(
    args: &Args,
    settings: &Settings,
    dof: Dof,
    initial: &PathBuf,
    cloud: &scan2twin::cloud::PointCloud,
    read_secs: f64,
) -> Result<()> {
    let previous = read_layout(initial)?;
    let lib_path = args
        .library
        .clone()
        .unwrap_or_else(|| settings.library_db());
    let bank = ModelBank::from_library(Library::open(&lib_path)?)?;
    let params = TrackParams {
        register: RegisterParams {
            dof,
            seed: args.seed,
            ..Default::default()
        },
        ..Default::default()
    };
    let mut out = track(cloud, &previous, &bank, &params);
    out.layout.scan = ScanRef {
        file: args.scan.display().to_string(),
        points: cloud.len() as u64,
        sha256: sha256_file(&args.scan)?,
    };
    let text = serde_json::to_string_pretty(&out.layout)? + "\n";
    std::fs::write(&args.out, text).with_context(|| format!("writing {}", args.out.display()))?;
    for f in &out.facilities {
        let how = serde_json::to_string(&f.resolution).unwrap_or_default();
        eprintln!(
            "{} {}: {how} (step 1 fitness {:.3} coverage {:.3}, {:.2} s)",
            f.facility, f.model, f.step1_fitness, f.step1_coverage, f.step1_secs
        );
    }
    let t = out.timings;
    eprintln!(
        "{} known facilities; read {:.2} s, tracking {:.2} s, segmentation {:.2} s, search {:.2} s, visibility {:.2} s",
        previous.placements.len(),
        read_secs,
        t.refine_secs,
        t.segment_secs,
        t.search_secs,
        t.visibility_secs
    );
    Ok(())
}
