//! The document's schemas of the answers whose real types live in the crates
//! below (`scan2twin-geom`, `-library`, `-store`, `-twin`): those crates know
//! no OpenAPI (geometry is layer 0), so the service describes their JSON here,
//! one mirror type per real type under the real type's name, field by field
//! as serde writes it. Types the service owns (health, whoami, errors, the
//! export's file list) derive their schema where they are defined.
//!
//! A mirror can only drift when a lower crate changes a type's fields; the
//! schemathesis test (`tests/api_schemathesis.rs`) validates real answers of
//! a daemon with a processed scan against these schemas, and
//! [`tests::no_answer_is_untyped`] keeps every body typed.

pub mod layout;
pub mod records;

#[cfg(test)]
mod tests {
    /// Every JSON request and response body of the document has a schema
    /// that says something: a `$ref`, a type or a composition — never the
    /// empty schema a `serde_json::Value` gives.
    #[test]
    fn no_answer_is_untyped() {
        let doc: serde_json::Value = serde_json::to_value(crate::api::openapi()).unwrap();
        let mut untyped = Vec::new();
        for (path, item) in doc["paths"].as_object().unwrap() {
            for (method, op) in item.as_object().unwrap() {
                let mut bodies: Vec<(String, &serde_json::Value)> = Vec::new();
                if let Some(content) = op["requestBody"]["content"].as_object() {
                    bodies.extend(content.iter().map(|(m, c)| (format!("request {m}"), c)));
                }
                for (status, r) in op["responses"].as_object().unwrap() {
                    if let Some(content) = r["content"].as_object() {
                        bodies.extend(content.iter().map(|(m, c)| (format!("{status} {m}"), c)));
                    }
                }
                for (what, content) in bodies {
                    let schema = &content["schema"];
                    let said = ["$ref", "type", "allOf", "oneOf", "anyOf", "items"]
                        .iter()
                        .any(|k| !schema[k].is_null());
                    if !said {
                        untyped.push(format!("{method} {path} {what}: {schema}"));
                    }
                }
            }
        }
        assert!(
            untyped.is_empty(),
            "untyped bodies:\n{}",
            untyped.join("\n")
        );
    }

    /// Every `$ref` of the document names a schema it has (a parameter's
    /// type is not added by itself, unlike a body's).
    #[test]
    fn every_reference_resolves() {
        let doc: serde_json::Value = serde_json::to_value(crate::api::openapi()).unwrap();
        let text = doc.to_string();
        let schemas = &doc["components"]["schemas"];
        for part in text.split("\"#/components/schemas/").skip(1) {
            let name = part.split('"').next().unwrap();
            assert!(
                schemas[name].is_object(),
                "#/components/schemas/{name} is missing"
            );
        }
    }
}
