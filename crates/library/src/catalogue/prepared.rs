//! What a later step derived from a model and keeps beside it in the
//! catalogue: registration's prepared pyramids and features (made and checked
//! by `register::stored`). The library stores them as opaque bytes with the
//! format number and the parameters that made them, and removes them with
//! the model; it never looks inside.

use super::Library;
use crate::error::Result;
use crate::sql::{args, Conn, Value};

use scan2twin_geom::model::PreparedRow;

impl Library {
    /// The stored preparation of model `name` at `levels_key`, if any.
    pub fn prepared_data(&self, name: &str, levels_key: u8) -> Result<Option<PreparedRow>> {
        self.read(|c| {
            let Some(row) = c.query_opt(
                "SELECT p.format, p.params, p.data FROM prepared p JOIN models m ON m.id = p.model_id
                 WHERE m.name = ?1 AND p.levels_key = ?2",
                args![name, levels_key],
            )?
            else {
                return Ok(None);
            };
            Ok(Some(PreparedRow {
                format: format_of(c, row.int(0)?)?,
                params: row.text(1)?,
                data: c.get_blob(row.value(2)?)?,
            }))
        })
    }

    /// The format and parameters of the stored preparation of model `name`
    /// at `levels_key`, without its data: enough to tell whether it is current.
    pub fn prepared_stamp(&self, name: &str, levels_key: u8) -> Result<Option<(u32, String)>> {
        self.read(|c| {
            let row = c.query_opt(
                "SELECT p.format, p.params FROM prepared p JOIN models m ON m.id = p.model_id
                 WHERE m.name = ?1 AND p.levels_key = ?2",
                args![name, levels_key],
            )?;
            row.map(|r| Ok((format_of(c, r.int(0)?)?, r.text(1)?)))
                .transpose()
        })
    }

    /// Stores (or replaces) the preparation of model `name` at `levels_key`.
    /// A cache of the model, not a change to it: the library's version stays.
    pub fn store_prepared_data(&self, name: &str, levels_key: u8, row: &PreparedRow) -> Result<()> {
        let written = self.write(|c| {
            let Some(id) = c.query_opt("SELECT id FROM models WHERE name = ?1", args![name])? else {
                return Ok(0);
            };
            let id = id.int(0)?;
            let old = c.query(
                "SELECT data FROM prepared WHERE model_id = ?1 AND levels_key = ?2",
                args![id, levels_key],
            )?;
            let data = c.put_blob(&row.data)?;
            let n = c.execute(
                "INSERT INTO prepared (model_id, levels_key, format, params, data) VALUES (?1, ?2, ?3, ?4, ?5)
                 ON CONFLICT (model_id, levels_key) DO UPDATE
                 SET format = excluded.format, params = excluded.params, data = excluded.data",
                &[
                    Value::Int(id),
                    Value::from(levels_key),
                    Value::from(row.format),
                    Value::from(&row.params),
                    data,
                ],
            )?;
            c.release_blobs(old.into_iter().flat_map(|r| r.0).collect());
            Ok(n)
        })?;
        self.wrote_for(written, name)
    }
}

/// A stored format number as the `u32` it was written from.
fn format_of(c: &mut dyn Conn, n: i64) -> Result<u32> {
    u32::try_from(n).map_err(|_| {
        c.damaged(format!("preparation format {n} is out of range"))
            .into()
    })
}

#[cfg(test)]
mod tests {
    use crate::testing::both::{on_both, Db};

    on_both!(prepared_rows_are_stored_replaced_and_removed_with_their_model);

    use crate::catalogue::LibraryParams;
    use crate::import::ImportSettings;
    use crate::ModelKey;
    use scan2twin_geom::mesh::primitives::corner_box as box_mesh;
    use scan2twin_geom::mesh::{ModelFile, ModelShape};
    use scan2twin_geom::model::samples::SampleParams;
    use scan2twin_geom::units::UpAxis;

    use super::PreparedRow;

    fn prepared_rows_are_stored_replaced_and_removed_with_their_model(db: &Db) {
        let dir = tempfile::tempdir().unwrap();
        let mut lib = db.open(LibraryParams {
            samples: SampleParams {
                spacings_m: vec![0.1],
                ..Default::default()
            },
        });
        let file = dir.path().join("press.stl");
        std::fs::write(&file, b"press").unwrap();
        let model = ModelFile {
            shape: ModelShape::Mesh(box_mesh([2.0, 1.0, 1.5])),
            format: "test".into(),
            unit_m: 1.0,
            up: UpAxis::Z,
        };
        let id = lib
            .import_model(&file, model, &ImportSettings::default())
            .unwrap()
            .model
            .id;
        assert_eq!(lib.prepared_data("press", 0).unwrap(), None);
        let row = |format, data: &[u8]| PreparedRow {
            format,
            params: "p".into(),
            data: data.to_vec(),
        };
        lib.store_prepared_data("press", 0, &row(1, b"one"))
            .unwrap();
        lib.store_prepared_data("press", 0, &row(2, b"two"))
            .unwrap();
        lib.store_prepared_data("press", 1, &row(2, b"finer"))
            .unwrap();
        assert_eq!(lib.prepared_data("press", 0).unwrap(), Some(row(2, b"two")));
        assert_eq!(
            lib.prepared_stamp("press", 0).unwrap(),
            Some((2, "p".to_string()))
        );
        assert_eq!(
            lib.prepared_data("press", 1).unwrap(),
            Some(row(2, b"finer"))
        );
        assert!(lib
            .store_prepared_data("nothing", 0, &row(1, b"x"))
            .is_err());
        lib.remove(ModelKey::Id(id)).unwrap();
        assert_eq!(lib.prepared_data("press", 0).unwrap(), None);
    }
}
