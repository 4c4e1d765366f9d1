//! Planner attributes per model: what the planners' tools need beside the
//! computed metadata (the paper's "name, surface type, layer and colour …
//! defined by the user or loaded from the model library", and the object type
//! Plant Simulation spawns).
//!
//! Known keys: `type` (conveyor, machine_tool, rack, … — mapped to a Plant
//! Simulation class by `[export] plantsim_classes`), `display_name`, `layer`,
//! `colour` (`#RRGGBB`; `color` is accepted and stored as `colour`),
//! `surface_type`, `plantsim_class` (a class path that overrides the map). Any
//! other key made of letters, digits, `_`, `-` and `.` is a free key–value.
//! Values are trimmed and non-empty; setting a key to the empty value removes it.

use std::collections::BTreeMap;

use super::catalogue::{Library, ModelKey};
use super::error::{Error, Result};
use super::record::ModelRecord;
use super::sql::args;

/// The attribute keys the exports read.
pub const KNOWN_KEYS: [&str; 6] = [
    "type",
    "display_name",
    "layer",
    "colour",
    "surface_type",
    "plantsim_class",
];

/// The stored key of `key` (`color` → `colour`), or why it is not a key.
pub fn normalise_key(key: &str) -> Result<String> {
    let key = key.trim();
    if key.is_empty()
        || !key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
    {
        return Err(Error::BadAttribute(format!(
            "key {key:?}: keys are letters, digits, '_', '-' and '.' (known keys: {})",
            KNOWN_KEYS.join(", ")
        )));
    }
    Ok(if key == "color" {
        "colour".into()
    } else {
        key.into()
    })
}

/// Checks one value; `colour` must be `#RRGGBB`.
pub fn check_value(key: &str, value: &str) -> Result<String> {
    let value = value.trim();
    if key == "colour" {
        let hex = value.strip_prefix('#').unwrap_or("");
        if hex.len() != 6 || !hex.chars().all(|c| c.is_ascii_hexdigit()) {
            return Err(Error::BadAttribute(format!(
                "colour {value:?}: expected #RRGGBB, e.g. #4C78A8"
            )));
        }
        return Ok(format!("#{}", hex.to_ascii_uppercase()));
    }
    if value.chars().any(char::is_control) {
        return Err(Error::BadAttribute(format!(
            "{key} {value:?}: control characters are not allowed"
        )));
    }
    Ok(value.to_string())
}

/// Parses `key=value` arguments (the CLI's `library set`); `key=` removes `key`.
pub fn parse_assignments(args: &[String]) -> Result<BTreeMap<String, Option<String>>> {
    let mut out = BTreeMap::new();
    for arg in args {
        let (k, v) = arg.split_once('=').ok_or_else(|| {
            Error::BadAttribute(format!("{arg:?}: expected key=value (key= removes it)"))
        })?;
        let (k, v) = changes_entry(k, v)?;
        out.insert(k, v);
    }
    Ok(out)
}

/// One change: the stored key and `Some(value)`, or `None` (an empty value) to remove.
pub fn changes_entry(key: &str, value: &str) -> Result<(String, Option<String>)> {
    let key = normalise_key(key)?;
    if value.trim().is_empty() {
        return Ok((key, None));
    }
    let value = check_value(&key, value)?;
    Ok((key, Some(value)))
}

/// Validated attributes to store at import: keys normalised, empty values dropped.
pub fn normalise(attributes: &BTreeMap<String, String>) -> Result<BTreeMap<String, String>> {
    let mut out = BTreeMap::new();
    for (k, v) in attributes {
        if let (key, Some(value)) = changes_entry(k, v)? {
            out.insert(key, value);
        }
    }
    Ok(out)
}

impl Library {
    /// Sets (`Some`) and removes (`None`) attributes of a model in one
    /// transaction; returns the updated record.
    pub fn set_attributes<'a>(
        &mut self,
        key: impl Into<ModelKey<'a>>,
        changes: &BTreeMap<String, Option<String>>,
    ) -> Result<ModelRecord> {
        let id = self.get(key)?.id;
        let mut checked = Vec::with_capacity(changes.len());
        for (k, v) in changes {
            let k = normalise_key(k)?;
            let v = match v {
                Some(v) if !v.trim().is_empty() => Some(check_value(&k, v)?),
                _ => None,
            };
            checked.push((k, v));
        }
        self.change(|c| {
            for (k, v) in &checked {
                match v {
                    Some(v) => c.execute(
                        "INSERT INTO attributes (model_id, key, value) VALUES (?1, ?2, ?3)
                         ON CONFLICT (model_id, key) DO UPDATE SET value = excluded.value",
                        args![id, k, v],
                    ),
                    None => c.execute(
                        "DELETE FROM attributes WHERE model_id = ?1 AND key = ?2",
                        args![id, k],
                    ),
                }?;
            }
            Ok(())
        })?;
        self.get(ModelKey::Id(id))
    }

    pub(crate) fn attributes_of(&self, id: i64) -> Result<BTreeMap<String, String>> {
        let rows = self.read(|c| {
            Ok(c.query(
                "SELECT key, value FROM attributes WHERE model_id = ?1",
                args![id],
            )?)
        })?;
        rows.iter().map(|r| Ok((r.text(0)?, r.text(1)?))).collect()
    }

    pub(crate) fn all_attributes(&self) -> Result<BTreeMap<i64, BTreeMap<String, String>>> {
        let rows =
            self.read(|c| Ok(c.query("SELECT model_id, key, value FROM attributes", &[])?))?;
        let mut out: BTreeMap<i64, BTreeMap<String, String>> = BTreeMap::new();
        for row in rows {
            out.entry(row.int(0)?)
                .or_default()
                .insert(row.text(1)?, row.text(2)?);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assignments_parse_normalise_and_refuse_clearly() {
        let got = parse_assignments(&[
            "type=conveyor".into(),
            "color=#4c78a8".into(),
            "layer=".into(),
            "vendor.part_no = A-17 ".into(),
        ])
        .unwrap();
        assert_eq!(got["type"].as_deref(), Some("conveyor"));
        assert_eq!(got["colour"].as_deref(), Some("#4C78A8"));
        assert_eq!(got["layer"], None);
        assert_eq!(got["vendor.part_no"].as_deref(), Some("A-17"));
        for (arg, needle) in [
            ("type", "expected key=value"),
            ("colour=blue", "expected #RRGGBB"),
            ("a b=c", "keys are letters"),
        ] {
            let err = parse_assignments(&[arg.into()]).unwrap_err().to_string();
            assert!(err.contains(needle), "{arg}: {err}");
        }
    }
}
