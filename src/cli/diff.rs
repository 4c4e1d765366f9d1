//! `scan2twin diff OLD.json NEW.json [--out DIFF.json]`: facility-level changes.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use scan2twin::layout::{diff, DiffParams, Layout};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The earlier layout.json.
    pub old: PathBuf,
    /// The later layout.json.
    pub new: PathBuf,
    /// Write diff.json here instead of printing it.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Translations up to this are noise, metres (default: the config's `[diff]`, else 0.02).
    #[arg(long)]
    pub translation_m: Option<f64>,
    /// Rotations up to this are noise, degrees (default: the config's `[diff]`, else 1).
    #[arg(long)]
    pub rotation_deg: Option<f64>,
}

/// Reads a layout.json, naming the file in every error.
pub fn read_layout(path: &Path) -> Result<Layout> {
    let text = std::fs::read_to_string(path).map_err(|e| scan2twin::io::Error::io(path, e))?;
    serde_json::from_str(&text)
        .map_err(|e| scan2twin::io::Error::format(path, format!("not a layout.json: {e}")))
        .map_err(anyhow::Error::from)
}

pub fn run(args: &Args, settings: &scan2twin::config::Settings) -> Result<()> {
    let old = read_layout(&args.old)?;
    let new = read_layout(&args.new)?;
    // Flags override the config, the config overrides the defaults.
    let params = DiffParams {
        translation_m: args.translation_m.unwrap_or(settings.diff.translation_m),
        rotation_deg: args.rotation_deg.unwrap_or(settings.diff.rotation_deg),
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
        None => print!("{text}"),
    }
    Ok(())
}
