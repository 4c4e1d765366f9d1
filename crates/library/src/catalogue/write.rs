//! The catalogue's writes: a new model in one transaction (tags, attributes,
//! thumbnail, samples) and a model removed (with what was prepared from it).
//! Tags added and removed are [`super::tags`]'. Both move the library's
//! version on ([`super::Library::change`]).

use super::tags::insert_tags;
use super::{Library, ModelKey, NewModel};
use crate::error::Result;
use crate::sql::{args, Conn, Value};
use scan2twin_geom::model::record::ModelRecord;
use scan2twin_geom::model::samples::{self, Samples};

impl Library {
    /// Removes a model with its tags and samples; returns what was removed.
    /// The model file itself is left alone.
    pub fn remove<'a>(&mut self, key: impl Into<ModelKey<'a>>) -> Result<ModelRecord> {
        let record = self.get(key)?;
        self.change(|c| delete_model(c, &record))?;
        Ok(record)
    }

    /// Stores a new model with its tags, attributes, thumbnail and samples in one
    /// transaction; returns its id. With `m.version` the model is that version of
    /// an existing one: it gets exactly `m.name_stem` as its name and the
    /// version's number and family.
    pub(crate) fn insert(&mut self, m: &NewModel<'_>) -> Result<i64> {
        self.change(|c| {
            let name = match &m.version {
                Some(_) => m.name_stem.to_string(),
                None => free_name(c, m.name_stem)?,
            };
            let id = insert_row(c, &name, m)?;
            if let Some(v) = &m.version {
                c.execute(
                    "UPDATE models SET version = ?2, family = ?3 WHERE id = ?1",
                    args![id, v.number, &v.family],
                )?;
            }
            insert_tags(c, id, m.tags)?;
            for (k, v) in m.attributes {
                c.execute(
                    "INSERT INTO attributes (model_id, key, value) VALUES (?1, ?2, ?3)",
                    args![id, k, v],
                )?;
            }
            if let Some(png) = m.thumbnail_png {
                c.execute(
                    "INSERT INTO thumbnails (model_id, png) VALUES (?1, ?2)",
                    args![id, png.to_vec()],
                )?;
            }
            for s in m.samples {
                insert_samples(c, id, s)?;
            }
            Ok(id)
        })
    }
}

/// Deletes a model's rows (its large blobs released to the backend).
fn delete_model(c: &mut dyn Conn, record: &ModelRecord) -> Result<()> {
    let id = record.id;
    let mut blobs = Vec::new();
    for row in c.query(
        "SELECT points, normals FROM samples WHERE model_id = ?1",
        args![id],
    )? {
        blobs.extend(row.0.into_iter().filter(|v| *v != Value::Null));
    }
    for row in c.query("SELECT data FROM prepared WHERE model_id = ?1", args![id])? {
        blobs.extend(row.0);
    }
    for table in [
        "samples",
        "prepared",
        "tags",
        "attributes",
        "thumbnails",
        "descriptors",
    ] {
        c.execute(
            &format!("DELETE FROM {table} WHERE model_id = ?1"),
            args![id],
        )?;
    }
    c.execute(
        "UPDATE models SET superseded_by = NULL WHERE superseded_by = ?1",
        args![&record.name],
    )?;
    c.execute("DELETE FROM models WHERE id = ?1", args![id])?;
    c.release_blobs(blobs);
    Ok(())
}

/// A name not yet taken: `stem`, else `stem-2`, `stem-3`, …
fn free_name(c: &mut dyn Conn, stem: &str) -> Result<String> {
    let mut taken = |name: &str| -> Result<bool> {
        Ok(
            c.query_opt("SELECT 1 FROM models WHERE name = ?1", args![name])?
                .is_some(),
        )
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

/// The `models` row of a new entry; its id.
fn insert_row(c: &mut dyn Conn, name: &str, m: &NewModel<'_>) -> Result<i64> {
    let x = m.metrics;
    let (lo, hi) = (x.bounds.min, x.bounds.max);
    Ok(c.query_one(
        "INSERT INTO models (name, path, sha256, format, unit, unit_m, up, triangles, points,
             length_m, width_m, height_m, box_volume_m3, mesh_volume_m3, surface_area_m2, footprint_yaw_deg,
             min_x, min_y, min_z, max_x, max_y, max_z)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, ?19, ?20, ?21, ?22)
         RETURNING id",
        args![
            name, m.path, m.sha256, m.format, m.unit, m.unit_m, m.up.as_str(), x.triangles as i64, x.points as i64,
            x.length_m, x.width_m, x.height_m, x.box_volume_m3, x.mesh_volume_m3, x.surface_area_m2, x.footprint_yaw_deg,
            lo[0], lo[1], lo[2], hi[0], hi[1], hi[2],
        ],
    )?
    .int(0)?)
}

/// One spacing's samples; points and normals are large blobs.
fn insert_samples(c: &mut dyn Conn, id: i64, s: &Samples) -> Result<()> {
    let points = c.put_blob(&samples::encode(&s.points))?;
    let normals = match s.normals.as_deref() {
        Some(n) => c.put_blob(&samples::encode(n))?,
        None => Value::Null,
    };
    c.execute(
        "INSERT INTO samples (model_id, spacing_um, count, points, normals) VALUES (?1, ?2, ?3, ?4, ?5)",
        &[
            Value::Int(id),
            Value::Int(samples::spacing_key_um(s.spacing_m)),
            Value::Int(s.points.len() as i64),
            points,
            normals,
        ],
    )?;
    Ok(())
}
