//! A model's tags: read (one model's, or every model's at once for listing),
//! added and removed, and normalised (trimmed, sorted, deduplicated).

use std::collections::BTreeMap;

use rusqlite::params;

use super::{Library, ModelKey};
use crate::error::{Error, Result};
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
        self.change_tags(key.into(), tags, |tx, id, tags| {
            for t in tags {
                tx.execute(
                    "DELETE FROM tags WHERE model_id = ?1 AND tag = ?2",
                    params![id, t],
                )?;
            }
            Ok(())
        })
    }

    /// Normalises `tags`, applies `change(tx, id, tags)` to the model in one
    /// transaction and returns its updated record.
    fn change_tags(
        &mut self,
        key: ModelKey<'_>,
        tags: &[String],
        change: impl FnOnce(&rusqlite::Transaction<'_>, i64, &[String]) -> rusqlite::Result<()>,
    ) -> Result<ModelRecord> {
        let tags = normalise_tags(tags)?;
        let id = self.get(key)?.id;
        self.in_transaction(|tx| change(tx, id, &tags))?;
        self.get(ModelKey::Id(id))
    }

    pub(super) fn tags_of(&self, id: i64) -> Result<Vec<String>> {
        let mut stmt = self
            .conn
            .prepare("SELECT tag FROM tags WHERE model_id = ?1 ORDER BY tag")
            .map_err(|e| self.sql_err(e))?;
        let rows = stmt
            .query_map([id], |r| r.get(0))
            .map_err(|e| self.sql_err(e))?;
        rows.map(|r| r.map_err(|e| self.sql_err(e))).collect()
    }

    pub(super) fn all_tags(&self) -> Result<BTreeMap<i64, Vec<String>>> {
        let mut stmt = self
            .conn
            .prepare("SELECT model_id, tag FROM tags ORDER BY model_id, tag")
            .map_err(|e| self.sql_err(e))?;
        let rows = stmt
            .query_map([], |r| Ok((r.get::<_, i64>(0)?, r.get::<_, String>(1)?)))
            .map_err(|e| self.sql_err(e))?;
        let mut out: BTreeMap<i64, Vec<String>> = BTreeMap::new();
        for row in rows {
            let (id, tag) = row.map_err(|e| self.sql_err(e))?;
            out.entry(id).or_default().push(tag);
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

pub(super) fn insert_tags(
    tx: &rusqlite::Transaction<'_>,
    id: i64,
    tags: &[String],
) -> rusqlite::Result<()> {
    for t in tags {
        tx.execute(
            "INSERT OR IGNORE INTO tags (model_id, tag) VALUES (?1, ?2)",
            params![id, t],
        )?;
    }
    Ok(())
}
