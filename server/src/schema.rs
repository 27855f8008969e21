//! `slosh schema KIND`: the JSON Schema of each document, and the example with its fields'
//! descriptions as comments (`slosh example KIND --commented`).
//!
//! The schema is the OpenAPI component the service publishes (utoipa, from the `eom-core` types
//! and their doc comments), rewritten as a stand-alone JSON Schema (2020-12) with its references
//! under `$defs`; the commented example is JSON with `//` comments, each field preceded by its
//! description from that schema, for reading.

use crate::documents::Kind;
use serde_json::{Map, Value};

/// The JSON Schema (2020-12) of a kind of document, every component it refers to under `$defs`.
pub fn of(kind: Kind) -> Value {
    let openapi = crate::service::openapi::document();
    let components = openapi["components"]["schemas"].clone();
    let mut root = components[kind.component()].clone();
    let mut defs = Map::new();
    let mut pending = vec![];
    collect_refs(&root, &mut pending);
    while let Some(name) = pending.pop() {
        if defs.contains_key(&name) {
            continue;
        }
        let def = components[&name].clone();
        collect_refs(&def, &mut pending);
        defs.insert(name, def);
    }
    let mut defs = Value::Object(defs);
    rewrite_refs(&mut root);
    rewrite_refs(&mut defs);
    let mut out = Map::new();
    out.insert(
        "$schema".into(),
        "https://json-schema.org/draft/2020-12/schema".into(),
    );
    out.insert("title".into(), kind.component().into());
    if let Value::Object(fields) = root {
        out.extend(fields);
    }
    out.insert("$defs".into(), defs);
    Value::Object(out)
}

/// The names of the components `value` refers to (`#/components/schemas/NAME`).
fn collect_refs(value: &Value, out: &mut Vec<String>) {
    match value {
        Value::Object(map) => {
            for (k, v) in map {
                if k == "$ref"
                    && let Some(name) = v
                        .as_str()
                        .and_then(|r| r.strip_prefix("#/components/schemas/"))
                {
                    out.push(name.to_string());
                }
                collect_refs(v, out);
            }
        }
        Value::Array(items) => items.iter().for_each(|v| collect_refs(v, out)),
        _ => {}
    }
}

/// Points every component reference at `$defs`.
fn rewrite_refs(value: &mut Value) {
    match value {
        Value::Object(map) => {
            for (k, v) in map.iter_mut() {
                if k == "$ref"
                    && let Some(name) = v
                        .as_str()
                        .and_then(|r| r.strip_prefix("#/components/schemas/"))
                {
                    *v = Value::String(format!("#/$defs/{name}"));
                } else {
                    rewrite_refs(v);
                }
            }
        }
        Value::Array(items) => items.iter_mut().for_each(rewrite_refs),
        _ => {}
    }
}

/// The schema that describes `value` at `schema`: `$ref`s followed, and of the alternatives
/// (`allOf`, `oneOf`, `anyOf`) the first object schema that has every field of `value` (a slosh
/// entry's kind is told by its fields).
fn resolve<'a>(schema: &'a Value, defs: &'a Value, value: &Value) -> &'a Value {
    if let Some(name) = schema["$ref"]
        .as_str()
        .and_then(|r| r.strip_prefix("#/$defs/"))
    {
        return resolve(&defs[name], defs, value);
    }
    let fits = |s: &Value| {
        s.get("properties").is_some_and(|p| {
            value
                .as_object()
                .is_none_or(|m| m.keys().all(|k| p.get(k).is_some()))
        })
    };
    for key in ["allOf", "oneOf", "anyOf"] {
        if let Some(items) = schema[key].as_array() {
            for item in items {
                let r = resolve(item, defs, value);
                if fits(r) {
                    return r;
                }
            }
        }
    }
    schema
}

/// The example with a `// description` line above each field that the schema describes.
pub fn commented(kind: Kind) -> String {
    let schema = of(kind);
    let defs = schema["$defs"].clone();
    let mut out = String::new();
    write_commented(&kind.example(), &schema, &defs, 0, &mut out);
    out.push('\n');
    out
}

fn write_commented(value: &Value, schema: &Value, defs: &Value, depth: usize, out: &mut String) {
    let pad = "  ".repeat(depth + 1);
    match value {
        Value::Object(map) if !map.is_empty() => {
            let schema = resolve(schema, defs, value);
            out.push_str("{\n");
            let n = map.len();
            for (i, (k, v)) in map.iter().enumerate() {
                let field = &schema["properties"][k];
                let described = resolve(field, defs, v);
                let text = field["description"]
                    .as_str()
                    .or_else(|| described["description"].as_str());
                // The first paragraph: what the field is (the rest is in the schema).
                if let Some(text) = text.and_then(|t| t.split("\n\n").next()) {
                    for line in text.lines() {
                        out.push_str(&format!("{pad}// {line}\n"));
                    }
                }
                out.push_str(&format!("{pad}{}: ", Value::String(k.clone())));
                write_commented(v, field, defs, depth + 1, out);
                out.push_str(if i + 1 < n { ",\n" } else { "\n" });
            }
            out.push_str(&"  ".repeat(depth));
            out.push('}');
        }
        Value::Array(items) if items.iter().any(|v| v.is_object()) => {
            let item_schema = &resolve(schema, defs, value)["items"];
            out.push_str("[\n");
            for (i, v) in items.iter().enumerate() {
                out.push_str(&pad);
                write_commented(v, item_schema, defs, depth + 1, out);
                out.push_str(if i + 1 < items.len() { ",\n" } else { "\n" });
            }
            out.push_str(&"  ".repeat(depth));
            out.push(']');
        }
        other => out.push_str(&other.to_string()),
    }
}
