//! What a later step derived from a model and keeps beside it in the
//! catalogue: registration's prepared pyramids and features (made and checked
//! by `register::stored`). The library stores them as opaque bytes with the
//! format number and the parameters that made them, and removes them with
//! the model; it never looks inside.

use rusqlite::{params, OptionalExtension};

use super::Library;
use crate::error::Result;

use scan2twin_geom::model::PreparedRow;

impl Library {
    /// The stored preparation of model `name` at `levels_key`, if any.
    pub fn prepared_data(&self, name: &str, levels_key: u8) -> Result<Option<PreparedRow>> {
        self.conn
            .query_row(
                "SELECT p.format, p.params, p.data FROM prepared p JOIN models m ON m.id = p.model_id
                 WHERE m.name = ?1 AND p.levels_key = ?2",
                params![name, levels_key],
                |r| {
                    Ok(PreparedRow {
                        format: r.get(0)?,
                        params: r.get(1)?,
                        data: r.get(2)?,
                    })
                },
            )
            .optional()
            .map_err(|e| self.sql_err(e))
    }

    /// The format and parameters of the stored preparation of model `name`
    /// at `levels_key`, without its data: enough to tell whether it is current.
    pub fn prepared_stamp(&self, name: &str, levels_key: u8) -> Result<Option<(u32, String)>> {
        self.conn
            .query_row(
                "SELECT p.format, p.params FROM prepared p JOIN models m ON m.id = p.model_id
                 WHERE m.name = ?1 AND p.levels_key = ?2",
                params![name, levels_key],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .optional()
            .map_err(|e| self.sql_err(e))
    }

    /// Stores (or replaces) the preparation of model `name` at `levels_key`.
    pub fn store_prepared_data(&self, name: &str, levels_key: u8, row: &PreparedRow) -> Result<()> {
        let written = self
            .conn
            .execute(
                "INSERT OR REPLACE INTO prepared (model_id, levels_key, format, params, data)
                 SELECT id, ?2, ?3, ?4, ?5 FROM models WHERE name = ?1",
                params![name, levels_key, row.format, row.params, row.data],
            )
            .map_err(|e| self.sql_err(e))?;
        self.wrote_for(written, name)
    }
}

#[cfg(test)]
mod tests {
    use crate::catalogue::LibraryParams;
    use crate::import::ImportSettings;
    use crate::{Library, ModelKey};
    use scan2twin_geom::mesh::primitives::corner_box as box_mesh;
    use scan2twin_geom::mesh::{ModelFile, ModelShape};
    use scan2twin_geom::model::samples::SampleParams;
    use scan2twin_geom::units::UpAxis;

    use super::PreparedRow;

    #[test]
    fn prepared_rows_are_stored_replaced_and_removed_with_their_model() {
        let dir = tempfile::tempdir().unwrap();
        let mut lib = Library::open_with(
            &dir.path().join("lib.sqlite"),
            LibraryParams {
                samples: SampleParams {
                    spacings_m: vec![0.1],
                    ..Default::default()
                },
            },
        )
        .unwrap();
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
