//! The PostgreSQL catalogue's large blobs (samples, stored preparations) as
//! files of the shared folder every worker mounts: `<files>/blobs/AB/<sha256>`,
//! named by the SHA-256 of their bytes, so the same bytes are one file however
//! many rows name them, and a file is never changed once written (written to
//! a temporary name and renamed into place).
//!
//! A row holds the file's name (`TEXT`). A file no row names any more is
//! removed by [`Blobs::remove_unnamed`], which the backend calls under the
//! library's write lock once the transaction that deleted the rows committed.
//! A transaction that wrote a file and then rolled back leaves it behind
//! unnamed: harmless (its bytes are a whole blob), and taken again by the next
//! row with the same bytes.

use std::io::Write;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::error::{Error, Result};
use crate::sql::{args, Conn, Value};

/// SHA-256 of `data`, lower-case hex (a blob's key).
fn hex_sha256(data: &[u8]) -> String {
    Sha256::digest(data)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The shared folder's blob store.
#[derive(Debug, Clone)]
pub(crate) struct Blobs {
    dir: PathBuf,
}

/// The columns that name blob files.
const NAMING: [&str; 2] = [
    "SELECT 1 FROM samples WHERE points = ?1 OR normals = ?1 LIMIT 1",
    "SELECT 1 FROM prepared WHERE data = ?1 LIMIT 1",
];

impl Blobs {
    /// Blobs under `<files>/blobs`.
    pub(crate) fn new(files: PathBuf) -> Blobs {
        Blobs {
            dir: files.join("blobs"),
        }
    }

    fn io(&self, path: &Path, source: std::io::Error) -> Error {
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    /// The file of `key`; a key that is not a SHA-256 in hex is refused (it
    /// would name a file outside the folder).
    fn path_of(&self, key: &str) -> Result<PathBuf> {
        if key.len() != 64 || !key.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(Error::Damaged {
                db: self.dir.clone(),
                detail: format!("{key:?} is not the name of a blob file"),
            });
        }
        Ok(self.dir.join(&key[..2]).join(key))
    }

    /// Writes `data` (unless a file of the same bytes is there) and returns its key.
    pub(crate) fn put(&self, data: &[u8]) -> Result<String> {
        let key = hex_sha256(data);
        let path = self.path_of(&key)?;
        if std::fs::metadata(&path).is_ok_and(|m| m.len() == data.len() as u64) {
            return Ok(key);
        }
        let folder = path.parent().unwrap_or(&self.dir);
        std::fs::create_dir_all(folder).map_err(|e| self.io(folder, e))?;
        let part = folder.join(format!(".{key}.{}.part", std::process::id()));
        let written = std::fs::File::create(&part).and_then(|mut f| {
            f.write_all(data)?;
            f.sync_all()
        });
        written.map_err(|e| self.io(&part, e))?;
        std::fs::rename(&part, &path).map_err(|e| self.io(&path, e))?;
        Ok(key)
    }

    /// The bytes of `key`; a missing file, or one whose bytes are not the
    /// key's, is damage.
    pub(crate) fn get(&self, key: &str) -> Result<Vec<u8>> {
        let path = self.path_of(key)?;
        let data = std::fs::read(&path).map_err(|e| Error::Damaged {
            db: path.clone(),
            detail: format!("a blob of the shared folder cannot be read: {e} (is `[library] files` the folder every worker mounts?)"),
        })?;
        if hex_sha256(&data) != key {
            return Err(Error::Damaged {
                db: path,
                detail: "the blob file's bytes do not match its name".into(),
            });
        }
        Ok(data)
    }

    /// Removes the files among `released` that no row of `conn` names.
    pub(crate) fn remove_unnamed(&self, conn: &mut dyn Conn, released: &[Value]) -> Result<()> {
        let mut keys: Vec<&str> = released
            .iter()
            .filter_map(|v| match v {
                Value::Text(k) => Some(k.as_str()),
                _ => None,
            })
            .collect();
        keys.sort_unstable();
        keys.dedup();
        for key in keys {
            let mut named = false;
            for sql in NAMING {
                named |= !conn.query(sql, args![key])?.is_empty();
            }
            if named {
                continue;
            }
            let path = self.path_of(key)?;
            match std::fs::remove_file(&path) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => {
                    tracing::warn!(file = %path.display(), error = %e, "an unused blob file could not be removed")
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blobs_are_named_by_their_bytes_and_checked_when_read() {
        let dir = tempfile::tempdir().unwrap();
        let blobs = Blobs::new(dir.path().to_path_buf());
        let key = blobs.put(b"points").unwrap();
        assert_eq!(blobs.put(b"points").unwrap(), key);
        assert_eq!(blobs.get(&key).unwrap(), b"points");
        let path = blobs.path_of(&key).unwrap();
        std::fs::write(&path, b"other").unwrap();
        let err = blobs.get(&key).unwrap_err().to_string();
        assert!(err.contains("do not match"), "{err}");
        assert!(blobs.get("../../etc/passwd").is_err());
    }
}
