//! `scan2twin diff OLD.json NEW.json [--out DIFF.json] [--json]`: facility-level
//! changes, as a table on a terminal and as diff.json otherwise (piped, `--json`, `--out`).

use std::path::PathBuf;

use anyhow::{Context, Result};

use scan2twin::layout::{diff, DiffParams};

use super::files::{check_out_dir, read_layout};

#[derive(Debug, clap::Args)]
#[command(after_help = super::FORMATS_HELP)]
pub struct Args {
    /// The earlier layout.json.
    #[arg(value_name = "OLD.json")]
    pub old: PathBuf,
    /// The later layout.json.
    #[arg(value_name = "NEW.json")]
    pub new: PathBuf,
    /// Write diff.json here instead of printing it.
    #[arg(long, value_name = "DIFF.json")]
    pub out: Option<PathBuf>,
    /// Print diff.json even on a terminal (it is printed whenever stdout is piped).
    #[arg(long)]
    pub json: bool,
    /// Translations up to this are noise, metres (default: the config's `[diff]`, else 0.02).
    #[arg(long, value_name = "M")]
    pub translation_m: Option<f64>,
    /// Rotations up to this are noise, degrees (default: the config's `[diff]`, else 1).
    #[arg(long, value_name = "DEG")]
    pub rotation_deg: Option<f64>,
    /// A move must exceed this many fit residuals (`rmse_m`) as well, so a rough
    /// fit's noise is not a move (default: the config's `[diff]`, else 2; 0 = off).
    #[arg(long, value_name = "K")]
    pub noise_factor: Option<f64>,
}

pub fn run(args: &Args, settings: &scan2twin::config::Settings) -> Result<()> {
    if let Some(out) = &args.out {
        check_out_dir(out)?;
    }
    let old = read_layout(&args.old)?;
    let new = read_layout(&args.new)?;
    // Flags override the config, the config overrides the defaults.
    let params = DiffParams {
        translation_m: args.translation_m.unwrap_or(settings.diff.translation_m),
        rotation_deg: args.rotation_deg.unwrap_or(settings.diff.rotation_deg),
        noise_factor: args.noise_factor.unwrap_or(settings.diff.noise_factor),
        ..settings.diff
    };
    let mut d = diff(&old, &new, &params);
    if d.from.is_empty() {
        d.from = args.old.display().to_string();
    }
    if d.to.is_empty() {
        d.to = args.new.display().to_string();
    }
    let text = serde_json::to_string_pretty(&d)? + "\n";
    match &args.out {
        Some(out) => {
            std::fs::write(out, text).with_context(|| format!("writing {}", out.display()))?
        }
        None if super::table::wants_json(args.json) => print!("{text}"),
        None => print!("{}", super::table::diff(&d)),
    }
    Ok(())
}
