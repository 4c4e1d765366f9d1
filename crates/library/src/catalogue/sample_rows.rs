//! Reading a model's stored registration samples back, checked against the
//! point count stored beside them.

use super::{Library, ModelKey};
use crate::error::{Error, Result};
use crate::sql::{args, Value};
use scan2twin_geom::model::samples::{self, Samples};

impl Library {
    /// The stored registration samples of a model at one spacing (metres).
    pub fn samples<'a>(&self, key: impl Into<ModelKey<'a>>, spacing_m: f64) -> Result<Samples> {
        let model = self.get(key)?;
        let row: Option<(i64, Vec<u8>, Option<Vec<u8>>)> = self.read(|c| {
            let Some(r) = c.query_opt(
                "SELECT count, points, normals FROM samples WHERE model_id = ?1 AND spacing_um = ?2",
                args![model.id, samples::spacing_key_um(spacing_m)],
            )?
            else {
                return Ok(None);
            };
            let normals = match r.value(2)? {
                Value::Null => None,
                stored => Some(c.get_blob(stored)?),
            };
            Ok(Some((r.int(0)?, c.get_blob(r.value(1)?)?, normals)))
        })?;
        let Some((count, points, normals)) = row else {
            let stored = self.sample_spacings_m(ModelKey::Id(model.id))?;
            let stored = if stored.is_empty() {
                "none".to_string()
            } else {
                stored
                    .iter()
                    .map(|s| format!("{s} m"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            return Err(Error::NoSamples {
                db: self.db.clone(),
                model: model.name,
                spacing_m,
                stored,
            });
        };
        let corrupt = |detail: String| Error::CorruptSamples {
            db: self.db.clone(),
            model: model.name.clone(),
            spacing_m,
            detail,
        };
        let points = samples::decode(&points)
            .ok_or_else(|| corrupt("points blob is not a whole number of xyz triples".into()))?;
        let normals = match normals {
            Some(n) => Some(samples::decode(&n).ok_or_else(|| {
                corrupt("normals blob is not a whole number of xyz triples".into())
            })?),
            None => None,
        };
        if points.len() as i64 != count || normals.as_ref().is_some_and(|n| n.len() != points.len())
        {
            return Err(corrupt(format!(
                "expected {count} points, blobs hold {} points and {:?} normals",
                points.len(),
                normals.as_ref().map(Vec::len)
            )));
        }
        Ok(Samples {
            spacing_m,
            points,
            normals,
        })
    }

    /// The spacings (metres, ascending) stored for a model.
    pub fn sample_spacings_m<'a>(&self, key: impl Into<ModelKey<'a>>) -> Result<Vec<f64>> {
        let id = self.get(key)?.id;
        let rows = self.read(|c| {
            Ok(c.query(
                "SELECT spacing_um FROM samples WHERE model_id = ?1 ORDER BY spacing_um",
                args![id],
            )?)
        })?;
        rows.iter().map(|r| Ok(r.int(0)? as f64 / 1e6)).collect()
    }
}
