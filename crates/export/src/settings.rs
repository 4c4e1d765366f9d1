//! Export settings, the `[export]` section of the config file.
//!
//! Defaults live here in code; a config file only overrides them. The visTABLE
//! columns `layer`, `colour` and `surface type` come from a model's library tags
//! (`layer=…`, `colour=…`, `surface_type=…`) when it has them, else from these
//! defaults; the Plant Simulation class of a facility comes from its type string
//! through [`ExportSettings::plantsim_classes`].

use std::collections::BTreeMap;

use serde::Deserialize;

/// Every export setting, with its default.
#[derive(Debug, Clone, PartialEq, serde::Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExportSettings {
    /// visTABLE layer of a facility whose model has no `layer=…` tag. Default `"Facilities"`.
    pub layer: String,
    /// visTABLE colour (`#RRGGBB`) of a facility whose model has no `colour=…` tag.
    /// Default `"#4C78A8"` (a mid blue).
    pub colour: String,
    /// visTABLE surface type of a facility whose model has no `surface_type=…` tag.
    /// Default `"Machine"`.
    pub surface: String,
    /// Plant Simulation class path per type string. A facility's type is its
    /// model's `type=…` tag, else a plain tag that names a type of this map, else
    /// the model name. A map in the config file replaces this one whole.
    /// Default: `agv → .MUs.Transporter`, `assembly → .MaterialFlow.AssemblyStation`,
    /// `buffer → .MaterialFlow.Buffer`, `conveyor → .MaterialFlow.Conveyor`,
    /// `dummy → .MaterialFlow.SingleProc`, `shelf → .MaterialFlow.Store`,
    /// `store → .MaterialFlow.Store`, `workstation → .MaterialFlow.Workplace`.
    pub plantsim_classes: BTreeMap<String, String>,
    /// Class of a type the map does not name. Default `".MaterialFlow.SingleProc"`.
    pub plantsim_default_class: String,
    /// Aisle width check: neighbouring facilities closer than this are flagged.
    /// Default 0.8 m (a common minimum for a walkway between machines).
    pub min_clearance_m: f64,
    /// IFC export: a model mesh with more triangles than this is decimated (vertex
    /// clustering) to at most this many before it becomes the type's
    /// `IfcTriangulatedFaceSet`. Default 20 000 (a machine's look, not its
    /// manufacturing detail; BIM viewers slow down on millions).
    pub ifc_max_triangles: usize,
    /// IFC export: the project's length unit, `"mm"` (default, as planners draw)
    /// or `"m"`. Every coordinate of the file is in it.
    pub ifc_unit: IfcUnit,
}

/// The length unit of an IFC export.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IfcUnit {
    Mm,
    M,
}

impl IfcUnit {
    /// File units per metre.
    pub fn per_m(self) -> f64 {
        match self {
            IfcUnit::Mm => 1000.0,
            IfcUnit::M => 1.0,
        }
    }
}

impl Default for ExportSettings {
    fn default() -> Self {
        let classes = [
            ("agv", ".MUs.Transporter"),
            ("assembly", ".MaterialFlow.AssemblyStation"),
            ("buffer", ".MaterialFlow.Buffer"),
            ("conveyor", ".MaterialFlow.Conveyor"),
            ("dummy", ".MaterialFlow.SingleProc"),
            ("shelf", ".MaterialFlow.Store"),
            ("store", ".MaterialFlow.Store"),
            ("workstation", ".MaterialFlow.Workplace"),
        ];
        ExportSettings {
            layer: "Facilities".into(),
            colour: "#4C78A8".into(),
            surface: "Machine".into(),
            plantsim_classes: classes
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
            plantsim_default_class: ".MaterialFlow.SingleProc".into(),
            min_clearance_m: 0.8,
            ifc_max_triangles: 20_000,
            ifc_unit: IfcUnit::Mm,
        }
    }
}

impl ExportSettings {
    /// The Plant Simulation class path of a type string.
    pub fn plantsim_class(&self, kind: &str) -> &str {
        self.plantsim_classes
            .get(kind)
            .map(String::as_str)
            .unwrap_or(&self.plantsim_default_class)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_config_map_replaces_the_defaults_and_unknown_types_fall_back() {
        let s: ExportSettings =
            toml::from_str("plantsim_classes = { press = \".UserObjects.Press\" }\n").unwrap();
        assert_eq!(s.plantsim_class("press"), ".UserObjects.Press");
        assert_eq!(s.plantsim_class("conveyor"), ".MaterialFlow.SingleProc");
        assert_eq!(s.min_clearance_m, 0.8);
        let d = ExportSettings::default();
        assert_eq!(d.plantsim_class("conveyor"), ".MaterialFlow.Conveyor");
    }
}
