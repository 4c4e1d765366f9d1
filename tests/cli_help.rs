//! Help a person can use (issue 15): every argument and flag of every command
//! has a description, `--help` points to the formats page that exists, and
//! README.md's command list names exactly the commands `--help` lists.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeSet;
use std::process::Command;

fn help(command: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_scan2twin"))
        .args(command)
        .arg("-h")
        .output()
        .expect("run");
    assert!(o.status.success(), "{command:?} -h");
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The entries of a help section (`Commands:`, `Arguments:`, `Options:`) of `-h`:
/// (name, description), the description empty when there is none.
fn entries(help: &str, section: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut inside = false;
    for line in help.lines() {
        if !line.starts_with(' ') {
            inside = line == section;
            continue;
        }
        // `-h` does not wrap: inside a section every line is one entry
        // (long-only flags are indented further to line up with `-x, --xx`).
        let entry = line.trim_start();
        if !inside || entry.is_empty() {
            continue;
        }
        match entry.split_once("  ") {
            // What clap adds by itself (`[default: 1]`, `[possible values: …]`) is no description.
            Some((name, text)) => {
                let said = text.split(" [default:").next().unwrap_or("");
                let said = said.split(" [possible values:").next().unwrap_or("");
                let said = if said.trim_start().starts_with("[default:")
                    || said.trim_start().starts_with("[possible values:")
                {
                    ""
                } else {
                    said
                };
                out.push((name.trim().to_string(), said.trim().to_string()))
            }
            None => out.push((entry.trim().to_string(), String::new())),
        }
    }
    out
}

fn subcommands(command: &[&str]) -> Vec<String> {
    entries(&help(command), "Commands:")
        .into_iter()
        .map(|(name, _)| name)
        .filter(|name| name != "help")
        .collect()
}

#[test]
fn the_help_parser_sees_an_entry_without_description() {
    let text = "Options:\n      --db <FILE>\n      --seed <N>  [default: 1]\n      --n <N>  Machines [default: 8]\n  -h, --help  Print help\n";
    let found = entries(text, "Options:");
    assert_eq!(found.len(), 4);
    assert_eq!(found[0], ("--db <FILE>".to_string(), String::new()));
    // clap's own default note is not a description.
    assert_eq!(found[1], ("--seed <N>".to_string(), String::new()));
    assert_eq!(found[2].1, "Machines");
}

#[test]
fn every_argument_and_flag_of_every_command_has_a_description() {
    let mut commands: Vec<Vec<String>> = vec![vec![]];
    for top in subcommands(&[]) {
        commands.push(vec![top.clone()]);
        for sub in subcommands(&[top.as_str()]) {
            commands.push(vec![top.clone(), sub]);
        }
    }
    assert!(commands.len() > 15, "{commands:?}");
    let mut missing = Vec::new();
    for command in &commands {
        let args: Vec<&str> = command.iter().map(String::as_str).collect();
        let text = help(&args);
        for section in ["Commands:", "Arguments:", "Options:"] {
            for (name, description) in entries(&text, section) {
                if description.is_empty() {
                    missing.push(format!("{command:?} {name}"));
                }
            }
        }
    }
    assert!(missing.is_empty(), "without a description: {missing:#?}");
}

#[test]
fn help_points_to_the_formats_page_which_describes_them() {
    for command in [
        &[][..],
        &["register"],
        &["simulate"],
        &["library", "filter"],
    ] {
        assert!(
            help(command).contains("docs/formats.md"),
            "{command:?} -h names docs/formats.md"
        );
    }
    let page = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/formats.md"))
        .expect("docs/formats.md");
    for heading in ["## Filter", "## Regions", "## Scene"] {
        assert!(page.contains(heading), "{heading}");
    }
    for key in [
        "\"criterion\"",
        "\"tolerance\"",
        "\"min\"",
        "\"max\"",
        "\"hall_m\"",
        "\"stations\"",
    ] {
        assert!(page.contains(key), "{key}");
    }
}

/// The commands README.md's `## Commands` block lists: `library import`, `diff`, …
fn readme_commands() -> BTreeSet<String> {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md"))
        .expect("README.md");
    let section = readme
        .split("\n## Commands\n")
        .nth(1)
        .expect("a ## Commands section");
    let block = section
        .split("```")
        .nth(1)
        .expect("a code block in ## Commands");
    let mut out = BTreeSet::new();
    for line in block.lines() {
        let Some(entry) = line.strip_prefix("  ") else {
            continue;
        };
        if entry.starts_with(' ') {
            continue;
        }
        for part in entry.split(" · ") {
            let mut words = part.split_whitespace();
            let Some(first) = words.next() else { continue };
            if first == "library" {
                for sub in words.next().unwrap_or_default().split('|') {
                    out.insert(format!("library {sub}"));
                }
            } else {
                out.insert(first.to_string());
            }
        }
    }
    out
}

#[test]
fn readme_lists_exactly_the_commands_of_help() {
    let mut from_help = BTreeSet::new();
    for top in subcommands(&[]) {
        let subs = subcommands(&[top.as_str()]);
        if subs.is_empty() {
            from_help.insert(top);
        } else {
            for sub in subs {
                from_help.insert(format!("{top} {sub}"));
            }
        }
    }
    assert_eq!(
        readme_commands(),
        from_help,
        "README.md ## Commands vs --help"
    );
}
