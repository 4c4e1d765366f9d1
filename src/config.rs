//! Settings: defaults in code, a TOML file (`--config`) overrides them, and
//! `SCAN2TWIN_…` environment variables override the file.
//!
//! With no config file everything lives under `./var`: the model library
//! `var/library.sqlite`, the twin `var/twin.sqlite`, the inbox `var/inbox/`,
//! quarantined scans `var/quarantine/`, Rerun recordings `var/rerun/`.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::layout::DiffParams;

/// Every setting, with its default.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Settings {
    /// Root of everything scan2twin stores. Default `var`.
    pub data_dir: PathBuf,
    /// The model library. Default `<data_dir>/library.sqlite`.
    pub library: Option<PathBuf>,
    /// Thresholds below which a pose change is noise.
    pub diff: DiffParams,
    /// Planner exports: visTABLE defaults, Plant Simulation classes, aisle width.
    #[serde(default)]
    pub export: crate::export::ExportSettings,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            data_dir: PathBuf::from("var"),
            library: None,
            diff: DiffParams::default(),
            export: crate::export::ExportSettings::default(),
        }
    }
}

/// Why settings could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{}: {source}", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {detail}", path.display())]
    Parse { path: PathBuf, detail: String },
}

impl Settings {
    /// Defaults, then the file (if given), then the environment.
    pub fn load(file: Option<&Path>) -> Result<Settings, Error> {
        let mut s = match file {
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|source| Error::Read {
                    path: path.to_path_buf(),
                    source,
                })?;
                toml::from_str(&text).map_err(|e| Error::Parse {
                    path: path.to_path_buf(),
                    detail: e.to_string(),
                })?
            }
            None => Settings::default(),
        };
        if let Some(dir) = std::env::var_os("SCAN2TWIN_DATA_DIR") {
            s.data_dir = PathBuf::from(dir);
        }
        if let Some(lib) = std::env::var_os("SCAN2TWIN_LIBRARY") {
            s.library = Some(PathBuf::from(lib));
        }
        Ok(s)
    }

    /// The model library database.
    pub fn library_db(&self) -> PathBuf {
        self.library
            .clone()
            .unwrap_or_else(|| self.data_dir.join("library.sqlite"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_example_config_loads_and_says_the_defaults() {
        let example =
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config/scan2twin.example.toml");
        let s = Settings::load(Some(&example)).unwrap();
        assert_eq!(s, Settings::default());
    }

    #[test]
    fn a_file_overrides_defaults_and_unknown_keys_are_refused() {
        let dir = std::env::temp_dir().join(format!("s2t-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("c.toml");
        std::fs::write(
            &f,
            "data_dir = \"/srv/twin\"\n[diff]\ntranslation_m = 0.05\n",
        )
        .unwrap();
        let s = Settings::load(Some(&f)).unwrap();
        assert_eq!(s.data_dir, PathBuf::from("/srv/twin"));
        assert_eq!(s.library_db(), PathBuf::from("/srv/twin/library.sqlite"));
        assert_eq!(s.diff.translation_m, 0.05);
        assert_eq!(s.diff.rotation_deg, 1.0);
        std::fs::write(&f, "data_dri = \"x\"\n").unwrap();
        let err = Settings::load(Some(&f)).unwrap_err().to_string();
        assert!(err.contains("c.toml") && err.contains("data_dri"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
