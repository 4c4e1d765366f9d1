use std::collections::BTreeSet;

use serde_json::Value;

use super::env::{leaves, overlay};
use super::*;

/// The shipped example, `config/scan2twin.example.toml` at the workspace root.
fn example_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config/scan2twin.example.toml")
}

fn vars(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

#[test]
fn the_shipped_example_config_loads_and_says_the_defaults() {
    let s = Settings::read(&example_path()).unwrap();
    assert_eq!(s, Settings::default());
}

/// Keys whose default is "unset" (or an empty list of tables) cannot be written
/// as TOML values; the example shows them as a commented line, `# key = …` in
/// their section (or `# [[key]]` for a list of tables).
fn commented_keys(text: &str) -> BTreeSet<Vec<String>> {
    let mut section: Vec<String> = Vec::new();
    let mut out = BTreeSet::new();
    for line in text.lines().map(str::trim) {
        if let Some(header) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            section = header
                .trim_matches(['[', ']'])
                .split('.')
                .map(str::to_string)
                .collect();
            continue;
        }
        let Some(body) = line.strip_prefix('#').map(str::trim) else {
            continue;
        };
        if let Some(table) = body.strip_prefix("[[").and_then(|b| b.strip_suffix("]]")) {
            out.insert(table.split('.').map(str::to_string).collect());
        } else if let Some((key, _)) = body.split_once(" = ") {
            let key = key.trim();
            if !key.is_empty()
                && key
                    .chars()
                    .all(|c| c.is_ascii_lowercase() || c == '_' || c.is_ascii_digit())
            {
                let mut path = section.clone();
                path.push(key.to_string());
                out.insert(path);
            }
        }
    }
    out
}

#[test]
fn the_example_config_lists_every_key() {
    let text = std::fs::read_to_string(example_path()).unwrap();
    let example: Value = toml::from_str(&text).unwrap();
    let shown: BTreeSet<Vec<String>> = leaves(&example).into_iter().map(|(k, _)| k).collect();
    let commented = commented_keys(&text);
    let defaults = serde_json::to_value(Settings::default()).unwrap();
    let mut missing = String::new();
    let mut count = 0;
    let mut last_section: Option<Vec<String>> = None;
    for (path, value) in leaves(&defaults) {
        let unset = value.is_null() || value.as_array().is_some_and(|a| a.is_empty());
        if shown.contains(&path) || (unset && commented.contains(&path)) {
            continue;
        }
        count += 1;
        let (key, section) = path.split_last().unwrap();
        if last_section.as_deref() != Some(section) {
            missing.push_str(&format!("[{}]\n", section.join(".")));
            last_section = Some(section.to_vec());
        }
        let line = match &value {
            Value::Null => format!("# {key} = …  (unset by default)"),
            other => format!("{key} = {other}"),
        };
        missing.push_str(&format!("{line}\n"));
    }
    assert!(
        count == 0,
        "config/scan2twin.example.toml lacks {count} keys (with their defaults, by section):\n{missing}"
    );
}

#[test]
fn the_daemons_settings_take_environment_overrides() {
    let s = overlay(
        &Settings::default(),
        vars(&[
            ("SCAN2TWIN_DELIVERY_MAX_ATTEMPTS", "5"),
            ("SCAN2TWIN_DELIVERY_RETRY_BASE_SECS", "0.5"),
            ("SCAN2TWIN_SCHEDULE_OVERDUE_AFTER", "36h"),
            ("SCAN2TWIN_SERVER_REQUEST_TIMEOUT_SECS", "7"),
            ("SCAN2TWIN_LOG", "debug"),
            // A Kubernetes pod's name, from the downward API.
            ("SCAN2TWIN_WORKER_ID", "scan2twin-5d8f7-0"),
        ]),
    )
    .unwrap();
    assert_eq!(s.worker.id.as_deref(), Some("scan2twin-5d8f7-0"));
    assert_eq!(
        (s.delivery.max_attempts, s.delivery.retry_base_secs),
        (5, 0.5)
    );
    assert_eq!(s.schedule.overdue_after.as_deref(), Some("36h"));
    assert_eq!(s.server.request_timeout_secs, 7.0);
    let err = overlay(&s, vars(&[("SCAN2TWIN_DELIVERY_MAX_ATTEMPTS", "3.7")]));
    assert!(err
        .unwrap_err()
        .to_string()
        .contains("SCAN2TWIN_DELIVERY_MAX_ATTEMPTS"));
}

#[test]
fn any_key_takes_an_override_named_after_its_section_and_key() {
    let s = overlay(
        &Settings::default(),
        vars(&[
            ("SCAN2TWIN_DATA_DIR", "/srv/twin"),
            ("SCAN2TWIN_LIBRARY", "/srv/lib.sqlite"),
            ("SCAN2TWIN_REGISTER_DOF", "6"),
            ("SCAN2TWIN_SEGMENT_PLANE_INLIER_M", "0.02"),
            ("SCAN2TWIN_REGISTER_CANDIDATES_TOP_K", "9"),
            (
                "SCAN2TWIN_REGISTER_SCHEDULE_SOURCE_POINTS",
                "[500, 1000, 1500]",
            ),
            ("SCAN2TWIN_SERVER_TOKEN", "tok"),
            ("SCAN2TWIN_RERUN_SINK", "file"),
            ("SCAN2TWIN_INBOX", "/elsewhere"),
        ]),
    )
    .unwrap();
    assert_eq!(s.data_dir, PathBuf::from("/srv/twin"));
    assert_eq!(s.library.path, Some(PathBuf::from("/srv/lib.sqlite")));
    assert_eq!(serde_json::to_value(s.register.dof).unwrap(), 6);
    assert_eq!(s.segment.plane_inlier_m, 0.02);
    assert_eq!(s.register.candidates.top_k, 9);
    assert_eq!(s.register.schedule.source_points, [500, 1000, 1500]);
    assert_eq!(s.server.token.as_deref(), Some("tok"));
    assert_eq!(s.rerun.sink, RerunSink::File);
    let cleared = overlay(&s, vars(&[("SCAN2TWIN_SERVER_TOKEN", "")])).unwrap();
    assert_eq!(cleared.server.token, None);
    for (var, value) in [
        ("SCAN2TWIN_REGISTER_NO_SUCH_KEY", "1"),
        ("SCAN2TWIN_RERUN_SINK", "sideways"),
        ("SCAN2TWIN_INBOX_STABLE_MS", "soon"),
    ] {
        let err = overlay(&s, vars(&[(var, value)])).unwrap_err().to_string();
        assert!(err.contains(var), "{err}");
    }
}

#[test]
fn every_scalar_key_round_trips_through_its_variable() {
    let defaults = Settings::default();
    let tree = serde_json::to_value(&defaults).unwrap();
    for (path, value) in leaves(&tree) {
        let key = path.join("_").to_uppercase();
        let text = match &value {
            Value::Null => continue,
            Value::String(s) => s.clone(),
            other => other.to_string(),
        };
        let var = format!("SCAN2TWIN_{key}");
        let s = overlay(&defaults, vec![(var.clone(), text)]).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s, defaults, "{var}");
    }
}

#[test]
fn debug_output_never_shows_the_token_or_a_webhook_secret() {
    let mut s = Settings::default();
    s.server.token = Some("tok-123".into());
    s.webhooks.push(WebhookSettings {
        url: "https://h.example/in?key=k-456".into(),
        secret: Some("sec-789".into()),
        kinds: vec![],
        events: vec![],
    });
    let text = format!("{s:?}");
    for secret in ["tok-123", "k-456", "sec-789"] {
        assert!(!text.contains(secret), "{text}");
    }
    assert!(text.contains("redacted"), "{text}");
}

#[test]
fn a_file_overrides_defaults_and_unknown_keys_are_refused() {
    let dir = std::env::temp_dir().join(format!("s2t-config-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("c.toml");
    std::fs::write(
        &f,
        "data_dir = \"/srv/twin\"\n[diff]\ntranslation_m = 0.05\n",
    )
    .unwrap();
    let s = Settings::read(&f).unwrap();
    assert_eq!(s.data_dir, PathBuf::from("/srv/twin"));
    assert_eq!(s.library_db(), PathBuf::from("/srv/twin/library.sqlite"));
    assert_eq!(s.diff.translation_m, 0.05);
    assert_eq!(s.diff.rotation_deg, 1.0);
    std::fs::write(&f, "data_dri = \"x\"\n").unwrap();
    let err = Settings::read(&f).unwrap_err().to_string();
    assert!(err.contains("c.toml") && err.contains("data_dri"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `[store]` from the environment: the URL and the password; the settings'
/// `Debug` (what a log would show) holds neither the password nor a URL's own.
#[test]
fn the_store_url_and_password_come_from_the_environment_and_are_never_shown() {
    let s = overlay(
        &Settings::default(),
        vars(&[
            (
                "SCAN2TWIN_STORE_URL",
                "postgres://twin:in-url@db.plant/twin",
            ),
            ("SCAN2TWIN_STORE_PASSWORD", "from-env"),
        ]),
    )
    .unwrap();
    assert_eq!(
        s.store.url.as_deref(),
        Some("postgres://twin:in-url@db.plant/twin")
    );
    let shown = format!("{s:?}");
    assert!(
        !shown.contains("in-url") && !shown.contains("from-env"),
        "{shown}"
    );
    let url = s.store_url().unwrap();
    assert_eq!(url.to_string(), "postgres://twin:***@db.plant/twin");
    let default = Settings::default().store_url().unwrap();
    assert_eq!(default.to_string(), "sqlite://var/twin.sqlite");
    let bad = overlay(
        &Settings::default(),
        vars(&[("SCAN2TWIN_STORE_URL", "mysql://x/y")]),
    )
    .unwrap()
    .store_url()
    .unwrap_err()
    .to_string();
    assert!(
        bad.contains("mysql://x/y") && bad.contains("postgres://"),
        "{bad}"
    );
}

#[test]
fn the_library_is_a_path_or_a_table_and_takes_its_url_from_the_environment() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("c.toml");
    std::fs::write(&f, "library = \"/srv/lib.sqlite\"\n").unwrap();
    let old = Settings::read(&f).unwrap();
    assert_eq!(old.library_db(), PathBuf::from("/srv/lib.sqlite"));
    assert!(matches!(
        old.library_location().unwrap(),
        scan2twin_library::LibraryLocation::Sqlite(p) if p == Path::new("/srv/lib.sqlite")
    ));
    std::fs::write(
        &f,
        "[library]\nurl = \"postgres://s2t@db/fleet\"\nfiles = \"/srv/scan2twin/models\"\n",
    )
    .unwrap();
    let fleet = Settings::read(&f).unwrap();
    assert_eq!(
        fleet.library_files(),
        PathBuf::from("/srv/scan2twin/models")
    );
    let scan2twin_library::LibraryLocation::Postgres(pg) = fleet.library_location().unwrap() else {
        panic!("not postgres");
    };
    assert_eq!(pg.shown(), "postgres://s2t@db/fleet");
    let s = overlay(
        &Settings::default(),
        vars(&[
            ("SCAN2TWIN_LIBRARY_URL", "postgres://s2t@other/lib"),
            ("SCAN2TWIN_LIBRARY_PASSWORD", "s3cret"),
        ]),
    )
    .unwrap();
    assert_eq!(s.library.url.as_deref(), Some("postgres://s2t@other/lib"));
    assert!(!format!("{s:?}").contains("s3cret"));
    assert_eq!(s.library_files(), PathBuf::from("var/models"));
}
