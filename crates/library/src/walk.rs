//! Which files an import covers: folders walked recursively in sorted order,
//! hidden entries and non-model files skipped (see [`super::import`]).

use std::path::{Path, PathBuf};

use super::error::{Error, Result};

/// Extensions a folder walk picks up: every model format plus the scan formats
/// that make sense as reference objects.
const WALK_EXTENSIONS: &[&str] = &[
    "stl", "obj", "gltf", "glb", "step", "stp", "dae", "ply", "pcd", "xyz", "pts", "las", "laz",
    "e57",
];
/// Extensions accepted when a file is named explicitly.
const EXPLICIT_EXTENSIONS: &[&str] = &["txt", "csv", "asc"];
/// Deeper folders than this are not walked (guards against symlink loops).
const MAX_DEPTH: usize = 64;

fn extension(path: &Path) -> Option<String> {
    Some(path.extension()?.to_str()?.to_ascii_lowercase())
}

fn is_walk_model(path: &Path) -> bool {
    extension(path).is_some_and(|e| WALK_EXTENSIONS.contains(&e.as_str()))
}

pub fn is_model(path: &Path) -> bool {
    is_walk_model(path)
        || extension(path).is_some_and(|e| EXPLICIT_EXTENSIONS.contains(&e.as_str()))
}

/// The files an import of `paths` covers, in order; a path that cannot be
/// walked is an `Err` in its place.
pub fn collect_files(paths: &[PathBuf]) -> Vec<Result<PathBuf>> {
    let mut out = Vec::new();
    for path in paths {
        match std::fs::metadata(path) {
            Ok(meta) if meta.is_dir() => walk(path, 0, &mut out),
            Ok(_) => out.push(Ok(path.clone())),
            Err(source) => out.push(Err(Error::Io {
                path: path.clone(),
                source,
            })),
        }
    }
    out
}

fn walk(dir: &Path, depth: usize, out: &mut Vec<Result<PathBuf>>) {
    if depth > MAX_DEPTH {
        tracing::warn!(dir = %dir.display(), "folder nested too deep, not walked");
        return;
    }
    let entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(source) => {
            return out.push(Err(Error::Io {
                path: dir.to_path_buf(),
                source,
            }))
        }
    };
    let mut children = Vec::new();
    for entry in entries {
        match entry {
            Ok(e) => children.push(e.path()),
            Err(source) => out.push(Err(Error::Io {
                path: dir.to_path_buf(),
                source,
            })),
        }
    }
    children.sort();
    for child in children {
        if child
            .file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.starts_with('.'))
        {
            continue;
        }
        match std::fs::metadata(&child) {
            Ok(meta) if meta.is_dir() => walk(&child, depth + 1, out),
            Ok(_) if is_walk_model(&child) => out.push(Ok(child)),
            Ok(_) => tracing::debug!(file = %child.display(), "not a model file, skipped"),
            Err(source) => out.push(Err(Error::Io {
                path: child,
                source,
            })),
        }
    }
}
