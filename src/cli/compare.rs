//! `scan2twin compare PLANNED AS_IS [--out REPORT.json] [--svg PLAN.svg] [--png PLAN.png]`:
//! a planned layout against the as-is one, the report on stdout.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Context, Result};

use scan2twin::config::Settings;
use scan2twin::export::compare::{self, overlay, CompareInput, PlanError, PlanOptions};
use scan2twin::layout::Pose;
use scan2twin::units::LengthUnit;

use super::exit::{BadInput, UsageError};
use super::export::{open_library, scan_floor};
use super::files::{check_out_dir, read_layout};

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Plans are read by extension:
  .json  scan2twin's layout.json, or the Plant Simulation JSON of `export --format plantsim`
  .xlsx  the visTABLE sheet of `export --format vistable` (sheet Layout, columns by name)
  .csv   the Plant Simulation CSV of `export --format plantsim`
  .dxf   a DXF whose block inserts name library models (block name = model name,
         or --block-map); the facility id from the export's SCAN2TWIN XDATA or a
         FACILITY attribute; $INSUNITS gives the unit

Each planned facility is matched to the as-is one with its id, else to the nearest
of its model ([compare] match_radius_m); it is matched (within [compare] tolerance_mm
and tolerance_deg), deviates, is missing or stands as another model; as-is
facilities the plan lacks are unplanned. The report (docs/compare.md) also holds
the KPIs of both on the same floor and their difference.")]
pub struct Args {
    /// The planned layout (.json, .xlsx, .csv or .dxf).
    pub planned: PathBuf,
    /// The as-is layout.json.
    pub as_is: PathBuf,
    /// Also write the report (JSON) here.
    #[arg(long, value_name = "REPORT.json")]
    pub out: Option<PathBuf>,
    /// Write the overlay (plan dashed, as-is filled, deviation arrows) as SVG.
    #[arg(long, value_name = "PLAN.svg")]
    pub svg: Option<PathBuf>,
    /// Write the overlay as PNG.
    #[arg(long, value_name = "PLAN.png")]
    pub png: Option<PathBuf>,
    /// The model library (footprints). Default: the configured library if it exists.
    #[arg(long, value_name = "F")]
    pub library: Option<PathBuf>,
    /// The unit of the plan's coordinates, overriding what the file states.
    #[arg(long, value_name = "mm|cm|m|in|ft")]
    pub unit: Option<LengthUnit>,
    /// Where the site origin is in the plan's coordinates (mm) and the heading
    /// of the site's x axis there (degrees, counter-clockwise). Default 0,0,0:
    /// the files scan2twin writes are in the site frame.
    #[arg(long, value_name = "X,Y[,DEG]")]
    pub site_origin_mm: Option<String>,
    /// DXF block name → model name, a TOML or JSON table; with one, only the
    /// blocks it names are facilities.
    #[arg(long, value_name = "MAP.toml")]
    pub block_map: Option<PathBuf>,
}

pub fn run(args: &Args, settings: &Settings) -> Result<()> {
    for out in [&args.out, &args.svg, &args.png].into_iter().flatten() {
        check_out_dir(out)?;
    }
    let options = plan_options(args)?;
    let plan = compare::read_plan(&args.planned, &options).map_err(bad_plan)?;
    let layout = read_layout(&args.as_is)?;
    let library = open_library(args.library.as_deref(), settings)?;
    let floor = scan_floor(&layout, &args.as_is);
    let as_is_file = args.as_is.display().to_string();
    let input = CompareInput {
        library: library.as_ref(),
        floor: floor.as_ref(),
        as_is_file: &as_is_file,
    };
    let comparison = compare::compare(&plan, &layout, &input, &settings.compare, &settings.export)
        .map_err(|e| match e {
            scan2twin::export::Error::BadLayout(d) => {
                BadInput(format!("{}: {d}", args.planned.display())).into()
            }
            other => anyhow::Error::from(other),
        })?;
    let mut text = serde_json::to_string_pretty(&comparison.report)?;
    text.push('\n');
    if let Some(out) = &args.out {
        std::fs::write(out, &text).with_context(|| format!("writing {}", out.display()))?;
    }
    if let Some(svg) = &args.svg {
        std::fs::write(svg, overlay::svg(&comparison))
            .with_context(|| format!("writing {}", svg.display()))?;
    }
    if let Some(png) = &args.png {
        std::fs::write(png, overlay::png(&comparison)?)
            .with_context(|| format!("writing {}", png.display()))?;
    }
    print!("{text}");
    Ok(())
}

/// A plan that cannot be read is bad input (exit 3), naming the file.
fn bad_plan(e: PlanError) -> anyhow::Error {
    BadInput(e.to_string()).into()
}

fn plan_options(args: &Args) -> Result<PlanOptions> {
    let site_from_plan = match &args.site_origin_mm {
        None => Pose::identity(),
        Some(text) => {
            let v: Vec<f64> = text
                .split(',')
                .map(|s| s.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .ok()
                .filter(|v: &Vec<f64>| {
                    (2..=3).contains(&v.len()) && v.iter().all(|x| x.is_finite())
                })
                .ok_or_else(|| {
                    UsageError(format!(
                        "--site-origin-mm {text:?}: expected X,Y or X,Y,DEG (numbers)"
                    ))
                })?;
            let plan_from_site = Pose::from_xyz_yaw(
                [v[0] / 1000.0, v[1] / 1000.0, 0.0],
                v.get(2).copied().unwrap_or(0.0),
            );
            plan_from_site.inverse()
        }
    };
    Ok(PlanOptions {
        unit: args.unit,
        site_from_plan,
        block_models: match &args.block_map {
            Some(p) => compare::read_block_map(p).map_err(bad_plan)?,
            None => BTreeMap::new(),
        },
    })
}
