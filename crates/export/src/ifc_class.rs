//! The IFC element classes a model's `ifc_class` attribute may name, each with
//! its type class and the attributes IFC4 gives them beyond the common ones
//! (checked against IfcOpenShell's IFC4 schema: which have a `PredefinedType`,
//! which type classes are concrete). Occurrence classes whose type class is
//! abstract in IFC4 (`IfcFlowTerminal`, …) are not offered: their elements
//! could not share a type. Also what the property set `Pset_Scan2twin` says.

use super::ifc_step::{real, string};
use super::plan::{Facility, ModelGeometry};
use super::vistable::status_name;
use super::Prepared;

/// An IFC element class a model's `ifc_class` attribute may name, and its type.
#[derive(Debug, PartialEq, Eq)]
pub struct IfcClass {
    pub occurrence: &'static str,
    /// The occurrence has a (last, optional) `PredefinedType` attribute.
    pub(crate) predefined: bool,
    pub type_entity: &'static str,
    /// The type's attributes after `Tag`, encoded.
    pub(crate) type_tail: &'static str,
}

/// The classes offered; the first is the default.
pub const CLASSES: [IfcClass; 6] = [
    IfcClass {
        occurrence: "IfcBuildingElementProxy",
        predefined: true,
        type_entity: "IfcBuildingElementProxyType",
        type_tail: "$,.NOTDEFINED.",
    },
    IfcClass {
        occurrence: "IfcFurnishingElement",
        predefined: false,
        type_entity: "IfcFurnishingElementType",
        type_tail: "$",
    },
    IfcClass {
        occurrence: "IfcFurniture",
        predefined: true,
        type_entity: "IfcFurnitureType",
        type_tail: "$,.NOTDEFINED.,.NOTDEFINED.",
    },
    IfcClass {
        occurrence: "IfcTransportElement",
        predefined: true,
        type_entity: "IfcTransportElementType",
        type_tail: "$,.NOTDEFINED.",
    },
    IfcClass {
        occurrence: "IfcDistributionElement",
        predefined: false,
        type_entity: "IfcDistributionElementType",
        type_tail: "$",
    },
    IfcClass {
        occurrence: "IfcDiscreteAccessory",
        predefined: true,
        type_entity: "IfcDiscreteAccessoryType",
        type_tail: "$,.NOTDEFINED.",
    },
];

/// The class a model's `ifc_class` attribute (or `ifc_class=…` tag) names; the
/// proxy when it names none or one not offered (with a warning).
pub fn class_of(model: Option<&ModelGeometry>) -> &'static IfcClass {
    let named = model.and_then(|m| {
        m.record.attributes.get("ifc_class").cloned().or_else(|| {
            m.record
                .tags
                .iter()
                .find_map(|t| t.strip_prefix("ifc_class=").map(str::to_string))
        })
    });
    let Some(name) = named.filter(|n| !n.trim().is_empty()) else {
        return &CLASSES[0];
    };
    match CLASSES
        .iter()
        .find(|c| c.occurrence.eq_ignore_ascii_case(name.trim()))
    {
        Some(c) => c,
        None => {
            tracing::warn!(
                "model {}: ifc_class {name:?} is not one of {}; written as IfcBuildingElementProxy",
                model.map(|m| m.record.name.as_str()).unwrap_or("?"),
                CLASSES.map(|c| c.occurrence).join(", ")
            );
            &CLASSES[0]
        }
    }
}

/// The properties of `Pset_Scan2twin` of a facility: name and encoded value
/// (lengths in file units, `scale` per metre).
pub(crate) fn pset_values(
    prepared: &Prepared<'_>,
    f: &Facility,
    scale: f64,
) -> Vec<(&'static str, String)> {
    let p = &f.placement;
    let scan = &prepared.layout.scan;
    let mut values: Vec<(&str, String)> = vec![
        (
            "FacilityId",
            format!("IFCIDENTIFIER({})", string(&p.facility)),
        ),
        ("Model", format!("IFCLABEL({})", string(&p.model))),
        (
            "Status",
            format!("IFCLABEL({})", string(status_name(p.status))),
        ),
        ("Fitness", format!("IFCREAL({})", real(p.fitness))),
        ("Coverage", format!("IFCREAL({})", real(p.coverage))),
        (
            "Rmse",
            format!("IFCLENGTHMEASURE({})", real(p.rmse_m * scale)),
        ),
    ];
    if let Some(id) = &scan.id {
        values.push(("ScanId", format!("IFCIDENTIFIER({})", string(id))));
    }
    if let Some(time) = &scan.time {
        values.push(("ScanTime", format!("IFCDATETIME({})", string(time))));
    }
    let confirmed = if p.confirmed { ".T." } else { ".F." };
    values.push(("Confirmed", format!("IFCBOOLEAN({confirmed})")));
    values
}
