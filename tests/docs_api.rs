//! Issue 37: the API's documentation is the OpenAPI document's. README.md's
//! route table names exactly the operations the document has (the router
//! serves exactly those: `tests/daemon_alerts.rs`), and `docs/api.md` is the
//! document rendered as a page. `SCAN2TWIN_BLESS=1 cargo test --test docs_api`
//! rewrites `docs/api.md` after a route changed.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::Path;

use serde_json::Value;

const PREFIX: &str = "/api/v1";

fn document() -> Value {
    serde_json::to_value(scan2twin::api::openapi()).expect("the OpenAPI document serialises")
}

/// `GET /layout` for every operation of the document.
fn operations(doc: &Value) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for (path, item) in doc["paths"].as_object().expect("paths") {
        for method in item.as_object().expect("path item").keys() {
            let short = path.strip_prefix(PREFIX).unwrap_or(path);
            out.insert(format!("{} {short}", method.to_uppercase()));
        }
    }
    out
}

/// The routes README.md's HTTP API table names in its first column: each cell
/// holds one or more `` `METHOD /path[?query]` `` joined by ` · `.
fn readme_routes() -> BTreeSet<String> {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md"))
        .expect("README.md");
    let table = readme
        .split("\n| route | what |\n")
        .nth(1)
        .expect("README.md has a `| route | what |` table");
    let mut out = BTreeSet::new();
    for row in table.lines().take_while(|l| l.starts_with('|')).skip(1) {
        let first = row
            .trim_start_matches('|')
            .split(" | ")
            .next()
            .unwrap_or("");
        for code in first.split('`').skip(1).step_by(2) {
            let Some((method, rest)) = code.split_once(' ') else {
                continue;
            };
            let path = rest.split(['?', '[']).next().unwrap_or(rest).trim();
            out.insert(format!("{method} {path}"));
        }
    }
    out
}

#[test]
fn readme_route_table_names_exactly_the_documented_operations() {
    let doc = document();
    assert_eq!(
        readme_routes(),
        operations(&doc),
        "README.md's route table vs the OpenAPI document"
    );
}

/// The page: the document's description, then per path and method its summary,
/// description, parameters and responses.
fn render(doc: &Value) -> String {
    let mut page = String::new();
    let info = &doc["info"];
    let _ = writeln!(page, "# HTTP API\n");
    let _ = writeln!(
        page,
        "Generated from the daemon's OpenAPI document (`GET /api/v1/openapi.json`, built from the\n\
         routes themselves) by `SCAN2TWIN_BLESS=1 cargo test --test docs_api`; the test fails when\n\
         this page and the document differ. Do not edit by hand.\n"
    );
    let _ = writeln!(page, "{}\n", text(&info["description"]));
    for (path, item) in doc["paths"].as_object().expect("paths") {
        for (method, op) in item.as_object().expect("path item") {
            render_operation(&mut page, path, method, op);
        }
    }
    page
}

fn render_operation(page: &mut String, path: &str, method: &str, op: &Value) {
    let _ = writeln!(page, "## `{} {path}`\n", method.to_uppercase());
    for key in ["summary", "description"] {
        let t = text(&op[key]);
        if !t.is_empty() {
            let _ = writeln!(page, "{t}\n");
        }
    }
    if let Some(params) = op["parameters"].as_array().filter(|p| !p.is_empty()) {
        let _ = writeln!(
            page,
            "| parameter | in | required | what |\n|---|---|---|---|"
        );
        for p in params {
            let _ = writeln!(
                page,
                "| `{}` | {} | {} | {} |",
                text(&p["name"]),
                text(&p["in"]),
                if p["required"].as_bool() == Some(true) {
                    "yes"
                } else {
                    "no"
                },
                cell(&text(&p["description"]))
            );
        }
        let _ = writeln!(page);
    }
    if let Some(responses) = op["responses"].as_object() {
        let _ = writeln!(page, "| status | what |\n|---|---|");
        for (status, r) in responses {
            let _ = writeln!(page, "| {status} | {} |", cell(&text(&r["description"])));
        }
        let _ = writeln!(page);
    }
}

fn text(v: &Value) -> String {
    v.as_str().unwrap_or_default().trim().to_string()
}

fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

#[test]
fn docs_api_md_is_the_openapi_document_rendered() {
    let page = render(&document());
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/api.md");
    if std::env::var_os("SCAN2TWIN_BLESS").is_some() {
        std::fs::write(&file, &page).expect("write docs/api.md");
        return;
    }
    let on_disk = std::fs::read_to_string(&file).unwrap_or_default();
    assert!(
        on_disk == page,
        "docs/api.md differs from the OpenAPI document: run SCAN2TWIN_BLESS=1 cargo test --test docs_api"
    );
}
