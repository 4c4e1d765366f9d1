//! A model's tags: read (one model's, or every model's at once for listing),
//! added and removed, and normalised (trimmed, sorted, deduplicated).

use std::collections::BTreeMap;

use super::{Library, ModelKey};
use crate::error::{Error, Result};
use crate::sql::{args, Conn};
use scan2twin_geom::model::record::ModelRecord;

impl Library {
    /// Adds tags (trimmed; duplicates ignored) and returns the updated record.
    pub fn tag<'a>(
        &mut self,
        key: impl Into<ModelKey<'a>>,
        tags: &[String],
    ) -> Result<ModelRecord> {
        self.change_tags(key.into(), tags, insert_tags)
    }

    /// Removes tags (those it does not carry are ignored) and returns the updated record.
    pub fn untag<'a>(
        &mut self,
        key: impl Into<ModelKey<'a>>,
        tags: &[String],
    ) -> Result<ModelRecord> {
        self.change_tags(key.into(), tags, |c, id, tags| {
            for t in tags {
                c.execute(
                    "DELETE FROM tags WHERE model_id = ?1 AND tag = ?2",
                    args![id, t],
                )?;
            }
            Ok(())
        })
    }

    /// Normalises `tags`, applies `change(conn, id, tags)` to the model in one
    /// transaction and returns its updated record.
    fn change_tags(
        &mut self,
        key: ModelKey<'_>,
        tags: &[String],
        change: impl FnOnce(&mut dyn Conn, i64, &[String]) -> Result<()>,
    ) -> Result<ModelRecord> {
        let tags = normalise_tags(tags)?;
        let id = self.get(key)?.id;
        self.change(|c| change(c, id, &tags))?;
        self.get(ModelKey::Id(id))
    }

    pub(super) fn tags_of(&self, id: i64) -> Result<Vec<String>> {
        self.read(|c| {
            Ok(c.query_texts(
                "SELECT tag FROM tags WHERE model_id = ?1 ORDER BY tag",
                args![id],
            )?)
        })
    }

    pub(super) fn all_tags(&self) -> Result<BTreeMap<i64, Vec<String>>> {
        let rows = self
            .read(|c| Ok(c.query("SELECT model_id, tag FROM tags ORDER BY model_id, tag", &[])?))?;
        let mut out: BTreeMap<i64, Vec<String>> = BTreeMap::new();
        for row in rows {
            out.entry(row.int(0)?).or_default().push(row.text(1)?);
        }
        Ok(out)
    }
}

/// Tags trimmed, sorted, deduplicated; an empty one is an error.
pub(crate) fn normalise_tags(tags: &[String]) -> Result<Vec<String>> {
    let mut out = Vec::with_capacity(tags.len());
    for t in tags {
        let t = t.trim();
        if t.is_empty() {
            return Err(Error::BadTag(t.to_string()));
        }
        out.push(t.to_string());
    }
    out.sort();
    out.dedup();
    Ok(out)
}

pub(super) fn insert_tags(c: &mut dyn Conn, id: i64, tags: &[String]) -> Result<()> {
    for t in tags {
        c.execute(
            "INSERT INTO tags (model_id, tag) VALUES (?1, ?2) ON CONFLICT DO NOTHING",
            args![id, t],
        )?;
    }
    Ok(())
}
