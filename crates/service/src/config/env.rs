//! Environment overrides: `SCAN2TWIN_<SECTION>_<KEY>` sets any key of the
//! settings, with no list of keys kept by hand.
//!
//! The loaded settings are serialised to a JSON tree; a variable's name (after
//! `SCAN2TWIN_`) is matched against the tree's keys upper-cased, a nested table
//! adding its own name (`SCAN2TWIN_REGISTER_CANDIDATES_TOP_K`), top-level keys
//! standing alone (`SCAN2TWIN_DATA_DIR`, `SCAN2TWIN_LIBRARY`). The value is read
//! as the type the key has now — a number, `true`/`false`, text, or for a list
//! or table JSON/TOML syntax (`[1000, 2000]`) — written in, and the tree is
//! deserialised back, so every check of a config file applies. An empty value
//! clears an optional key (`SCAN2TWIN_SERVER_TOKEN=` means no token).
//!
//! A variable whose first word names a section but that names no key of it is
//! an error naming the variable; other `SCAN2TWIN_…` variables (`SCAN2TWIN_LOG`,
//! `SCAN2TWIN_TABLE`, or `SCAN2TWIN_INBOX` that scheduled commands get) are not
//! settings and are left alone. Variables apply in name order.

use std::collections::BTreeMap;

use serde::Deserialize;
use serde_json::{Number, Value};

use super::{Error, Settings};

/// The prefix of every override.
const PREFIX: &str = "SCAN2TWIN_";

/// This process's `SCAN2TWIN_…` variables (one that is not UTF-8 is an error).
pub(super) fn process_vars() -> Result<BTreeMap<String, String>, Error> {
    let mut vars = BTreeMap::new();
    for (name, value) in std::env::vars_os() {
        let Some(name) = name.to_str().filter(|n| n.starts_with(PREFIX)) else {
            continue;
        };
        let value = value.into_string().map_err(|_| Error::Env {
            var: name.to_string(),
            detail: "the value is not UTF-8".into(),
        })?;
        vars.insert(name.to_string(), value);
    }
    Ok(vars)
}

/// `settings` with every override in `vars` applied (names without the prefix are ignored).
pub(super) fn overlay(
    settings: &Settings,
    vars: impl IntoIterator<Item = (String, String)>,
) -> Result<Settings, Error> {
    let vars: BTreeMap<String, String> = vars
        .into_iter()
        .filter(|(name, _)| name.starts_with(PREFIX))
        .collect();
    if vars.is_empty() {
        return Ok(settings.clone());
    }
    let mut tree = serde_json::to_value(settings).map_err(|e| Error::Overlay(e.to_string()))?;
    let mut result = settings.clone();
    for (var, raw) in &vars {
        let Some(path) = key_path(&tree, &var[PREFIX.len()..], var)? else {
            continue;
        };
        let path = match shorthand(&path) {
            Some(path) => path,
            None if path.len() == 1 && tree[&path[0]].is_object() => {
                continue; // a whole section's name (`SCAN2TWIN_INBOX`), not a key
            }
            None => path,
        };
        result = set(&mut tree, &path, raw).map_err(|detail| Error::Env {
            var: var.clone(),
            detail,
        })?;
    }
    Ok(result)
}

/// Sections a config file may also give as one value, and the key that value
/// is: `library = "PATH"` is `[library] path`, so `SCAN2TWIN_LIBRARY=PATH`
/// still sets the SQLite library's file.
const SHORTHANDS: [(&str, &str); 1] = [("library", "path")];

/// The key a section's own variable sets, for the sections in [`SHORTHANDS`].
fn shorthand(path: &[String]) -> Option<Vec<String>> {
    let [section] = path else {
        return None;
    };
    SHORTHANDS
        .iter()
        .find(|(name, _)| name == section)
        .map(|(name, key)| vec![name.to_string(), key.to_string()])
}

/// The keys `name` (upper case, `_`-joined) leads to, `None` for a variable that is
/// not a setting, an error for one that names a section but no key of it.
fn key_path(tree: &Value, name: &str, var: &str) -> Result<Option<Vec<String>>, Error> {
    if let Some(path) = find(tree, name) {
        return Ok(Some(path));
    }
    let Value::Object(top) = tree else {
        return Ok(None);
    };
    let section = top.iter().find(|(key, value)| {
        let key = key.to_uppercase();
        (value.is_object() || value.is_array()) && name.starts_with(&format!("{key}_"))
    });
    match section {
        Some((key, _)) => Err(Error::Env {
            var: var.to_string(),
            detail: format!("[{key}] has no such key (see config/scan2twin.example.toml)"),
        }),
        // Not a setting, or a whole section's name (`SCAN2TWIN_INBOX`).
        None => Ok(None),
    }
}

/// The key path under `tree` whose upper-cased, `_`-joined names are `name`.
fn find(tree: &Value, name: &str) -> Option<Vec<String>> {
    let Value::Object(map) = tree else {
        return None;
    };
    // Longer keys first, so `cell_m` wins over a table `cell` with a key `m`.
    let mut keys: Vec<&String> = map.keys().collect();
    keys.sort_by_key(|k| std::cmp::Reverse(k.len()));
    for key in keys {
        let upper = key.to_uppercase();
        if name == upper {
            return Some(vec![key.clone()]);
        }
        if let Some(rest) = name.strip_prefix(&upper).and_then(|r| r.strip_prefix('_')) {
            if let Some(mut path) = find(&map[key], rest) {
                path.insert(0, key.clone());
                return Some(path);
            }
        }
    }
    None
}

/// Writes `raw` at `path`, read as the type the value there has, and returns the
/// settings the tree then gives; the tree is only changed when they are valid.
fn set(tree: &mut Value, path: &[String], raw: &str) -> Result<Settings, String> {
    let current = slot(tree, path).map(|v| v.clone()).unwrap_or(Value::Null);
    let mut last = String::new();
    for candidate in candidates(&current, raw)? {
        let mut next = tree.clone();
        if let Some(v) = slot(&mut next, path) {
            *v = candidate;
        }
        match Settings::deserialize(&next) {
            Ok(settings) => {
                *tree = next;
                return Ok(settings);
            }
            Err(e) => last = e.to_string(),
        }
    }
    Err(format!("cannot use {raw:?} here: {last}"))
}

/// The value at `path`.
fn slot<'a>(tree: &'a mut Value, path: &[String]) -> Option<&'a mut Value> {
    path.iter()
        .try_fold(tree, |node, key| node.as_object_mut()?.get_mut(key))
}

/// What `raw` may mean where `current` is, most likely first.
fn candidates(current: &Value, raw: &str) -> Result<Vec<Value>, String> {
    // An empty value clears an optional key; elsewhere it is empty text.
    let mut out = if raw.is_empty() {
        vec![Value::Null]
    } else {
        Vec::new()
    };
    match current {
        Value::Bool(_) => match raw.to_ascii_lowercase().as_str() {
            "true" => out.push(Value::Bool(true)),
            "false" => out.push(Value::Bool(false)),
            _ if raw.is_empty() => {}
            _ => return Err(format!("cannot parse {raw:?} as true or false")),
        },
        Value::Number(n) => match number(n, raw) {
            Some(v) => out.push(v),
            None if raw.is_empty() => {}
            None => {
                let what = if n.is_f64() { "a number" } else { "an integer" };
                return Err(format!("cannot parse {raw:?} as {what}"));
            }
        },
        Value::String(_) => out.push(Value::String(raw.to_string())),
        Value::Array(_) | Value::Object(_) => out.push(structured(raw)?),
        // An unset optional key: text, else a number or `true`/`false`.
        Value::Null if !raw.is_empty() => {
            out.push(Value::String(raw.to_string()));
            out.extend(serde_json::from_str::<Value>(raw).ok());
        }
        Value::Null => {}
    }
    Ok(out)
}

/// `raw` as a number of the kind `like` is (an integer stays an integer).
fn number(like: &Number, raw: &str) -> Option<Value> {
    let raw = raw.trim();
    if like.is_f64() {
        let v: f64 = raw.parse().ok()?;
        Number::from_f64(v).map(Value::Number)
    } else if like.is_u64() {
        raw.parse::<u64>().ok().map(Value::from)
    } else {
        raw.parse::<i64>().ok().map(Value::from)
    }
}

/// A list or table given as JSON, or as a TOML value (`{ agv = ".MUs.Transporter" }`).
fn structured(raw: &str) -> Result<Value, String> {
    if let Ok(v) = serde_json::from_str::<Value>(raw) {
        return Ok(v);
    }
    #[derive(Deserialize)]
    struct Wrapper {
        v: Value,
    }
    toml::from_str::<Wrapper>(&format!("v = {raw}"))
        .map(|w| w.v)
        .map_err(|e| format!("cannot parse {raw:?} as a list or table: {e}"))
}

/// Every key path of `tree` whose value is not a table, with that value.
#[cfg(test)]
pub(super) fn leaves(tree: &Value) -> Vec<(Vec<String>, Value)> {
    fn walk(node: &Value, path: &mut Vec<String>, out: &mut Vec<(Vec<String>, Value)>) {
        match node {
            Value::Object(map) => {
                for (key, value) in map {
                    path.push(key.clone());
                    walk(value, path, out);
                    path.pop();
                }
            }
            other => out.push((path.clone(), other.clone())),
        }
    }
    let mut out = Vec::new();
    walk(tree, &mut Vec::new(), &mut out);
    out
}
