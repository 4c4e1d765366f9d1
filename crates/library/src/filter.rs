//! The paper's library filter (its REST filter), exactly as DESIGN.md gives it:
//!
//! ```json
//! {"filters": [{"criterion": "length", "value": 4.0, "tolerance": 0.1}], "tags": ["conveyor"], "limit": 5}
//! ```
//!
//! A model matches when, for every criterion, `|model − value| ≤ tolerance · value`
//! (relative and inclusive: 0.1 = ±10 %) and it carries every listed tag.
//! Matches are ordered by closeness — the sum of relative deviations
//! `|model − value| / value` over the criteria — then by name; `limit` keeps the
//! first ones. A `mesh_volume` criterion never matches a model whose mesh is not
//! closed (it has no mesh volume). `"attributes": {"type": "conveyor"}` keeps
//! the models whose attributes hold exactly these values (`color` is read as
//! `colour`, colours compare case-insensitively). All fields are optional; `{}`
//! lists every model in service (retired versions are never matched).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::catalogue::Library;
use super::error::{Error, Result};
use super::record::ModelRecord;

/// A parsed, validated filter. Build it with [`Filter::from_json`] (or deserialise
/// and call [`Filter::validate`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Filter {
    #[serde(default)]
    pub filters: Vec<Criterion>,
    #[serde(default)]
    pub tags: Vec<String>,
    /// Attributes the model must hold with exactly these values.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub attributes: BTreeMap<String, String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit: Option<usize>,
}

/// One size criterion: the model's `criterion` within `tolerance · value` of `value`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Criterion {
    pub criterion: Measure,
    /// Metres for lengths, m³ for volumes.
    pub value: f64,
    /// Relative: 0.1 = ±10 %.
    pub tolerance: f64,
}

/// What a criterion measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Measure {
    /// Longer side of the upright minimum-area footprint rectangle, m.
    Length,
    /// Shorter side of that rectangle, m.
    Width,
    /// z extent, m.
    Height,
    /// Box volume `length · width · height`, m³.
    Volume,
    /// Enclosed volume of a closed mesh, m³.
    MeshVolume,
}

impl Measure {
    /// The model's value of this measure, if it has one.
    pub fn of(self, m: &ModelRecord) -> Option<f64> {
        match self {
            Measure::Length => Some(m.length_m),
            Measure::Width => Some(m.width_m),
            Measure::Height => Some(m.height_m),
            Measure::Volume => Some(m.box_volume_m3),
            Measure::MeshVolume => m.mesh_volume_m3,
        }
    }
}

/// A model that passed the filter, with its closeness (sum of relative deviations).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FilterMatch {
    #[serde(flatten)]
    pub model: ModelRecord,
    pub deviation: f64,
}

/// Slack on the relative bound so a value exactly at the tolerance matches
/// despite floating-point rounding (the bound is inclusive).
const INCLUSIVE_SLACK: f64 = 1e-9;

impl Filter {
    /// Parses and validates filter JSON.
    pub fn from_json(text: &str) -> Result<Filter> {
        let filter: Filter =
            serde_json::from_str(text).map_err(|e| Error::Filter(e.to_string()))?;
        filter.validate()?;
        Ok(filter)
    }

    /// Checks values serde cannot: positive finite values, non-negative tolerances, tags.
    pub fn validate(&self) -> Result<()> {
        for (i, c) in self.filters.iter().enumerate() {
            let name = serde_json::to_value(c.criterion)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default();
            if !(c.value.is_finite() && c.value > 0.0) {
                return Err(Error::Filter(format!(
                    "filters[{i}] ({name}): value must be a positive number, got {}",
                    c.value
                )));
            }
            if !(c.tolerance.is_finite() && c.tolerance >= 0.0) {
                return Err(Error::Filter(format!(
                    "filters[{i}] ({name}): tolerance must be a non-negative relative number (0.1 = ±10 %), got {}",
                    c.tolerance
                )));
            }
        }
        if let Some(i) = self.tags.iter().position(|t| t.trim().is_empty()) {
            return Err(Error::Filter(format!("tags[{i}]: tags must not be empty")));
        }
        for key in self.attributes.keys() {
            super::attributes::normalise_key(key)
                .map_err(|e| Error::Filter(format!("attributes: {e}")))?;
        }
        Ok(())
    }

    /// The relative deviation of a model from every criterion summed, or `None`
    /// when it misses one (or lacks a tag).
    pub fn deviation(&self, model: &ModelRecord) -> Option<f64> {
        if !self
            .tags
            .iter()
            .all(|t| model.tags.iter().any(|m| m == t.trim()))
        {
            return None;
        }
        for (key, want) in &self.attributes {
            let key = super::attributes::normalise_key(key).ok()?;
            let have = model.attributes.get(&key)?;
            let same = if key == "colour" {
                have.eq_ignore_ascii_case(want.trim())
            } else {
                have == want.trim()
            };
            if !same {
                return None;
            }
        }
        let mut sum = 0.0;
        for c in &self.filters {
            let x = c.criterion.of(model)?;
            let d = (x - c.value).abs() / c.value;
            // NaN deviations (a NaN in the catalogue) never match.
            if d.is_nan() || d > c.tolerance + INCLUSIVE_SLACK {
                return None;
            }
            sum += d;
        }
        Some(sum)
    }

    /// Applies the filter to records: matches, closest first, then by name, at most `limit`.
    pub fn apply(&self, models: Vec<ModelRecord>) -> Vec<FilterMatch> {
        let mut out: Vec<FilterMatch> = models
            .into_iter()
            .filter_map(|m| {
                self.deviation(&m).map(|deviation| FilterMatch {
                    model: m,
                    deviation,
                })
            })
            .collect();
        // Deviations equal to 1e-9 count as ties, so float noise never outranks the name.
        let rank = |m: &FilterMatch| (m.deviation * 1e9).round() as i64;
        out.sort_by(|a, b| {
            rank(a)
                .cmp(&rank(b))
                .then_with(|| a.model.name.cmp(&b.model.name))
        });
        if let Some(limit) = self.limit {
            out.truncate(limit);
        }
        out
    }
}

impl Library {
    /// The catalogued models that pass `filter`, closest first.
    pub fn filter(&self, filter: &Filter) -> Result<Vec<FilterMatch>> {
        filter.validate()?;
        Ok(filter.apply(self.list()?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scan2twin_geom::cloud::Aabb;
    use scan2twin_geom::units::UpAxis;

    fn model(
        name: &str,
        l: f64,
        w: f64,
        h: f64,
        mesh_volume: Option<f64>,
        tags: &[&str],
    ) -> ModelRecord {
        ModelRecord {
            id: 0,
            name: name.into(),
            path: format!("/models/{name}.stl").into(),
            sha256: String::new(),
            format: "STL binary".into(),
            unit: "m".into(),
            unit_m: 1.0,
            up: UpAxis::Z,
            tags: tags.iter().map(|t| t.to_string()).collect(),
            attributes: BTreeMap::new(),
            version: 1,
            retired: false,
            superseded_by: None,
            triangles: 12,
            points: 8,
            length_m: l,
            width_m: w,
            height_m: h,
            box_volume_m3: l * w * h,
            mesh_volume_m3: mesh_volume,
            surface_area_m2: None,
            footprint_yaw_deg: 0.0,
            bounds: Aabb {
                min: [0.0; 3],
                max: [l, w, h],
            },
            created: String::new(),
        }
    }

    fn names(m: &[FilterMatch]) -> Vec<&str> {
        m.iter().map(|m| m.model.name.as_str()).collect()
    }

    fn library() -> Vec<ModelRecord> {
        vec![
            model("conveyor_a", 4.0, 1.0, 1.0, Some(2.0), &["conveyor"]),
            model("conveyor_b", 4.3, 1.0, 1.0, None, &["conveyor", "belt"]),
            model("conveyor_c", 3.7, 1.0, 1.0, None, &["conveyor"]),
            model("shelf", 4.05, 0.9, 2.6, None, &["rack"]),
            model("edge", 4.4, 1.0, 1.0, None, &["conveyor"]),
        ]
    }

    #[test]
    fn the_design_example_parses_and_filters() {
        let f = Filter::from_json(r#"{"filters": [{"criterion": "length", "value": 4.0, "tolerance": 0.1}], "tags": ["conveyor"], "limit": 5}"#).unwrap();
        let got = f.apply(library());
        // Inclusive: 4.4 is exactly +10 %. Ordered by deviation (0, 0.075, 0.075, 0.1), ties by name.
        assert_eq!(
            names(&got),
            ["conveyor_a", "conveyor_b", "conveyor_c", "edge"]
        );
        assert!((got[1].deviation - 0.075).abs() < 1e-12);
    }

    #[test]
    fn limit_tags_and_several_criteria() {
        let f = Filter::from_json(r#"{"filters": [{"criterion": "length", "value": 4.0, "tolerance": 0.1}, {"criterion": "height", "value": 2.5, "tolerance": 0.1}]}"#).unwrap();
        assert_eq!(names(&f.apply(library())), ["shelf"]);
        let f = Filter::from_json(r#"{"tags": ["conveyor", "belt"]}"#).unwrap();
        assert_eq!(names(&f.apply(library())), ["conveyor_b"]);
        let f = Filter::from_json(r#"{"limit": 2}"#).unwrap();
        assert_eq!(names(&f.apply(library())), ["conveyor_a", "conveyor_b"]);
        let f = Filter::from_json("{}").unwrap();
        assert_eq!(f.apply(library()).len(), 5);
    }

    #[test]
    fn attributes_match_exactly() {
        let mut models = library();
        models[1]
            .attributes
            .insert("type".into(), "conveyor".into());
        models[1]
            .attributes
            .insert("colour".into(), "#F58518".into());
        models[3].attributes.insert("type".into(), "rack".into());
        let f = Filter::from_json(r#"{"attributes": {"type": "conveyor"}}"#).unwrap();
        assert_eq!(names(&f.apply(models.clone())), ["conveyor_b"]);
        let f = Filter::from_json(r##"{"attributes": {"type": "conveyor", "color": "#f58518"}}"##)
            .unwrap();
        assert_eq!(names(&f.apply(models.clone())), ["conveyor_b"]);
        let f = Filter::from_json(r#"{"attributes": {"type": "conveyor", "layer": "x"}}"#).unwrap();
        assert!(f.apply(models.clone()).is_empty());
        let err = Filter::from_json(r#"{"attributes": {"a b": "x"}}"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("attributes"), "{err}");
    }

    #[test]
    fn mesh_volume_needs_a_closed_mesh() {
        let f = Filter::from_json(
            r#"{"filters": [{"criterion": "mesh_volume", "value": 2.0, "tolerance": 1.0}]}"#,
        )
        .unwrap();
        assert_eq!(names(&f.apply(library())), ["conveyor_a"]);
        let f = Filter::from_json(
            r#"{"filters": [{"criterion": "volume", "value": 4.0, "tolerance": 0.0}]}"#,
        )
        .unwrap();
        assert_eq!(names(&f.apply(library())), ["conveyor_a"]);
    }

    #[test]
    fn bad_filters_are_clear_errors() {
        let cases = [
            (
                r#"{"filters": [{"criterion": "depth", "value": 1, "tolerance": 0.1}]}"#,
                "unknown variant `depth`",
            ),
            (
                r#"{"filters": [{"criterion": "length", "value": 1, "tolerance": -0.1}]}"#,
                "tolerance must be a non-negative",
            ),
            (
                r#"{"filters": [{"criterion": "length", "value": 0, "tolerance": 0.1}]}"#,
                "value must be a positive",
            ),
            (
                r#"{"filters": [{"criterion": "length", "value": 1}]}"#,
                "missing field `tolerance`",
            ),
            (r#"{"filter": []}"#, "unknown field `filter`"),
            (r#"{"tags": [""]}"#, "tags[0]"),
            (r#"{"limit": -1}"#, "invalid value"),
        ];
        for (json, needle) in cases {
            let err = Filter::from_json(json).unwrap_err().to_string();
            assert!(
                err.starts_with("library filter: ") && err.contains(needle),
                "{json}: {err}"
            );
        }
    }

    #[test]
    fn matches_serialise_as_records_with_deviation() {
        let f = Filter::default();
        let json = serde_json::to_value(f.apply(library())).unwrap();
        assert_eq!(json[0]["name"], "conveyor_a");
        assert_eq!(json[0]["length"], 4.0);
        assert_eq!(json[0]["deviation"], 0.0);
        assert_eq!(json[0]["path"], "/models/conveyor_a.stl");
    }
}
