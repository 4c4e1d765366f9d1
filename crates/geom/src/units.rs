//! Length units and up axes as users name them on the command line and in files.
//!
//! Inside scan2twin everything is metres, right-handed, z up; these types convert
//! model files on import.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// A length unit a CAD file may be drawn in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum LengthUnit {
    Mm,
    Cm,
    #[default]
    M,
    In,
    Ft,
}

impl LengthUnit {
    /// Metres per one unit.
    pub fn metres(self) -> f64 {
        match self {
            LengthUnit::Mm => 0.001,
            LengthUnit::Cm => 0.01,
            LengthUnit::M => 1.0,
            LengthUnit::In => 0.0254,
            LengthUnit::Ft => 0.3048,
        }
    }

    /// How a unit of `unit_m` metres is written: `mm`, `cm`, `m`, `in`, `ft`,
    /// or `"<x> m"` for any other.
    pub fn label(unit_m: f64) -> String {
        [Self::Mm, Self::Cm, Self::M, Self::In, Self::Ft]
            .into_iter()
            .find(|u| (u.metres() - unit_m).abs() <= 1e-12 * unit_m.abs())
            .map(|u| u.as_str().to_string())
            .unwrap_or_else(|| format!("{unit_m} m"))
    }

    pub fn as_str(self) -> &'static str {
        match self {
            LengthUnit::Mm => "mm",
            LengthUnit::Cm => "cm",
            LengthUnit::M => "m",
            LengthUnit::In => "in",
            LengthUnit::Ft => "ft",
        }
    }
}

impl fmt::Display for LengthUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for LengthUnit {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "mm" => Ok(LengthUnit::Mm),
            "cm" => Ok(LengthUnit::Cm),
            "m" => Ok(LengthUnit::M),
            "in" | "inch" => Ok(LengthUnit::In),
            "ft" | "foot" | "feet" => Ok(LengthUnit::Ft),
            other => Err(format!(
                "unknown length unit {other:?} (expected mm, cm, m, in or ft)"
            )),
        }
    }
}

/// Which axis of a model file points up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum UpAxis {
    #[default]
    Z,
    Y,
}

impl UpAxis {
    pub fn as_str(self) -> &'static str {
        match self {
            UpAxis::Z => "z",
            UpAxis::Y => "y",
        }
    }

    /// Maps a point of a file with this up axis into scan2twin's z-up frame.
    /// Y-up files are turned +90° about x: (x, y, z) → (x, −z, y).
    pub fn to_z_up(self, p: [f64; 3]) -> [f64; 3] {
        match self {
            UpAxis::Z => p,
            UpAxis::Y => [p[0], -p[2], p[1]],
        }
    }
}

impl fmt::Display for UpAxis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for UpAxis {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "z" => Ok(UpAxis::Z),
            "y" => Ok(UpAxis::Y),
            other => Err(format!("unknown up axis {other:?} (expected z or y)")),
        }
    }
}
