//! The catalogue's writes: a new model in one transaction (tags, attributes,
//! thumbnail, samples) and a model removed (with what was prepared from it).
//! Tags added and removed are [`super::tags`]'.

use rusqlite::{params, OptionalExtension};

use super::tags::insert_tags;
use super::{Library, ModelKey, NewModel};
use crate::error::{Error, Result};
use scan2twin_geom::model::record::ModelRecord;
use scan2twin_geom::model::samples;

impl Library {
    /// Removes a model with its tags and samples; returns what was removed.
    /// The model file itself is left alone.
    pub fn remove<'a>(&mut self, key: impl Into<ModelKey<'a>>) -> Result<ModelRecord> {
        let record = self.get(key)?;
        let db = self.db.clone();
        let sql = |source| Error::Database {
            db: db.clone(),
            source,
        };
        let tx = self.conn.transaction().map_err(sql)?;
        tx.execute("DELETE FROM samples WHERE model_id = ?1", [record.id])
            .map_err(sql)?;
        tx.execute("DELETE FROM prepared WHERE model_id = ?1", [record.id])
            .map_err(sql)?;
        tx.execute("DELETE FROM tags WHERE model_id = ?1", [record.id])
            .map_err(sql)?;
        tx.execute("DELETE FROM attributes WHERE model_id = ?1", [record.id])
            .map_err(sql)?;
        tx.execute("DELETE FROM thumbnails WHERE model_id = ?1", [record.id])
            .map_err(sql)?;
        tx.execute(
            "UPDATE models SET superseded_by = NULL WHERE superseded_by = ?1",
            [&record.name],
        )
        .map_err(sql)?;
        tx.execute("DELETE FROM models WHERE id = ?1", [record.id])
            .map_err(sql)?;
        tx.commit().map_err(sql)?;
        Ok(record)
    }

    /// A name not yet taken: `stem`, else `stem-2`, `stem-3`, …
    pub(super) fn free_name(&self, stem: &str) -> Result<String> {
        let taken = |name: &str| -> Result<bool> {
            self.conn
                .query_row("SELECT 1 FROM models WHERE name = ?1", [name], |_| Ok(()))
                .optional()
                .map(|r| r.is_some())
                .map_err(|e| self.sql_err(e))
        };
        if !taken(stem)? {
            return Ok(stem.to_string());
        }
        let mut n = 2u64;
        loop {
            let candidate = format!("{stem}-{n}");
            if !taken(&candidate)? {
                return Ok(candidate);
            }
            n += 1;
        }
    }

    /// Stores a new model with its tags, attributes, thumbnail and samples in one
    /// transaction; returns its id. With `m.version` the model is that version of
    /// an existing one: it gets exactly `m.name_stem` as its name and the
    /// version's number and family.
    pub(crate) fn insert(&mut self, m: &NewModel<'_>) -> Result<i64> {
        let name = match &m.version {
            Some(_) => m.name_stem.to_string(),
            None => self.free_name(m.name_stem)?,
        };
        let db = self.db.clone();
        let sql = |source| Error::Database {
            db: db.clone(),
            source,
        };
        let tx = self.conn.transaction().map_err(sql)?;
        let x = m.metrics;
        tx.execute(
            "INSERT INTO models (name, path, sha256, format, unit, unit_m, up, triangles, points,
                 length_m, width_m, height_m, box_volume_m3, mesh_volume_m3, surface_area_m2, footprint_yaw_deg,
                 min_x, min_y, min_z, max_x, max_y, max_z)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, ?19, ?20, ?21, ?22)",
            params![
                name, m.path, m.sha256, m.format, m.unit, m.unit_m, m.up.as_str(), x.triangles as i64, x.points as i64,
                x.length_m, x.width_m, x.height_m, x.box_volume_m3, x.mesh_volume_m3, x.surface_area_m2, x.footprint_yaw_deg,
                x.bounds.min[0], x.bounds.min[1], x.bounds.min[2], x.bounds.max[0], x.bounds.max[1], x.bounds.max[2],
            ],
        )
        .map_err(sql)?;
        let id = tx.last_insert_rowid();
        if let Some(v) = &m.version {
            tx.execute(
                "UPDATE models SET version = ?2, family = ?3 WHERE id = ?1",
                params![id, v.number, v.family],
            )
            .map_err(sql)?;
        }
        insert_tags(&tx, id, m.tags).map_err(sql)?;
        for (k, v) in m.attributes {
            tx.execute(
                "INSERT INTO attributes (model_id, key, value) VALUES (?1, ?2, ?3)",
                params![id, k, v],
            )
            .map_err(sql)?;
        }
        if let Some(png) = m.thumbnail_png {
            tx.execute(
                "INSERT INTO thumbnails (model_id, png) VALUES (?1, ?2)",
                params![id, png],
            )
            .map_err(sql)?;
        }
        for s in m.samples {
            tx.execute(
                "INSERT INTO samples (model_id, spacing_um, count, points, normals) VALUES (?1, ?2, ?3, ?4, ?5)",
                params![
                    id,
                    samples::spacing_key_um(s.spacing_m),
                    s.points.len() as i64,
                    samples::encode(&s.points),
                    s.normals.as_deref().map(samples::encode)
                ],
            )
            .map_err(sql)?;
        }
        tx.commit().map_err(sql)?;
        Ok(id)
    }
}
