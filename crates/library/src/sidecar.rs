//! Import settings written beside model files: `NAME.toml` for the model file
//! `NAME.<ext>`, `_import.toml` for every model in its folder.
//!
//! ```toml
//! unit = "mm"            # mm, cm, m, in, ft (default: what the file declares, else m)
//! up = "y"               # z or y (default: what the file declares, else z)
//! tags = ["conveyor"]
//! [attributes]           # see library::attributes
//! type = "conveyor"
//! display_name = "Belt conveyor 4 m"
//! layer = "Logistics"
//! colour = "#F58518"
//! ```
//!
//! The folder's file applies first, the model's own on top (its unit and up
//! win, tags add up, its attributes win key by key). An unknown key or a bad
//! value is an error naming the sidecar file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::error::{Error, Result};
use super::settings::ImportSettings;
use scan2twin_geom::units::{LengthUnit, UpAxis};

/// The folder-level sidecar's file name.
pub const FOLDER_SIDECAR: &str = "_import.toml";

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct Sidecar {
    unit: Option<String>,
    up: Option<String>,
    #[serde(default)]
    tags: Vec<String>,
    #[serde(default)]
    attributes: BTreeMap<String, toml::Value>,
}

/// Whether a path is a sidecar (never a model itself).
pub fn is_sidecar(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"))
}

/// The sidecars that apply to `model`, folder first: those that exist.
pub fn sidecars_of(model: &Path) -> Vec<PathBuf> {
    let dir = model.parent().unwrap_or(Path::new("."));
    let mut out = vec![dir.join(FOLDER_SIDECAR)];
    if let Some(stem) = model.file_stem().and_then(|s| s.to_str()) {
        out.push(dir.join(format!("{stem}.toml")));
    }
    out.retain(|p| p.is_file());
    out
}

/// `base` with the sidecars of `model` applied.
pub fn settings_for(model: &Path, base: &ImportSettings) -> Result<ImportSettings> {
    let mut settings = base.clone();
    for path in sidecars_of(model) {
        apply(&path, &mut settings)?;
    }
    Ok(settings)
}

fn apply(path: &Path, settings: &mut ImportSettings) -> Result<()> {
    let bad = |detail: String| Error::BadSidecar {
        path: path.to_path_buf(),
        detail,
    };
    let text = std::fs::read_to_string(path).map_err(|e| bad(format!("cannot read: {e}")))?;
    let sidecar: Sidecar =
        toml::from_str(&text).map_err(|e| bad(e.to_string().trim().to_string()))?;
    if let Some(unit) = &sidecar.unit {
        settings.unit = Some(
            unit.parse::<LengthUnit>()
                .map_err(|e| bad(format!("unit: {e}")))?,
        );
    }
    if let Some(up) = &sidecar.up {
        settings.up = Some(up.parse::<UpAxis>().map_err(|e| bad(format!("up: {e}")))?);
    }
    settings.tags.extend(sidecar.tags);
    for (key, value) in sidecar.attributes {
        let text = match value {
            toml::Value::String(s) => s,
            toml::Value::Integer(i) => i.to_string(),
            toml::Value::Float(f) => f.to_string(),
            toml::Value::Boolean(b) => b.to_string(),
            other => {
                return Err(bad(format!(
                    "attributes.{key}: expected a string or number, got {}",
                    other.type_str()
                )))
            }
        };
        let (key, value) = super::attributes::changes_entry(&key, &text)
            .map_err(|e| bad(format!("attributes: {e}")))?;
        match value {
            Some(v) => settings.attributes.insert(key, v),
            None => settings.attributes.remove(&key),
        };
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folder_then_model_sidecars_apply_and_bad_ones_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let model = dir.path().join("belt.stl");
        std::fs::write(
            dir.path().join(FOLDER_SIDECAR),
            "unit = \"mm\"\ntags = [\"line-3\"]\n[attributes]\nlayer = \"Logistics\"\ntype = \"machine\"\n",
        )
        .unwrap();
        std::fs::write(
            dir.path().join("belt.toml"),
            "up = \"y\"\ntags = [\"conveyor\"]\n[attributes]\ntype = \"conveyor\"\ncolor = \"#f58518\"\n",
        )
        .unwrap();
        let s = settings_for(&model, &ImportSettings::default()).unwrap();
        assert_eq!(s.unit, Some(LengthUnit::Mm));
        assert_eq!(s.up, Some(UpAxis::Y));
        assert_eq!(s.tags, ["line-3", "conveyor"]);
        assert_eq!(s.attributes["type"], "conveyor");
        assert_eq!(s.attributes["layer"], "Logistics");
        assert_eq!(s.attributes["colour"], "#F58518");
        std::fs::write(dir.path().join("belt.toml"), "units = \"mm\"\n").unwrap();
        let err = settings_for(&model, &ImportSettings::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("belt.toml") && err.contains("unknown field"),
            "{err}"
        );
        std::fs::write(dir.path().join("belt.toml"), "unit = \"furlong\"\n").unwrap();
        let err = settings_for(&model, &ImportSettings::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("belt.toml") && err.contains("unit"), "{err}");
    }
}
