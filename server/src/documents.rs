//! The documents, discoverable from the tool: `slosh example KIND` and `slosh schema KIND`.
//!
//! Both come from what parses the documents. The schema is the OpenAPI component the service
//! publishes (utoipa, from the `eom-core` types and their doc comments), rewritten as a
//! stand-alone JSON Schema (2020-12) with its references under `$defs`. The example is a complete
//! document that the same parser accepts and the tools run; with comments, each field is
//! preceded by its description from that schema (JSON with `//` comments, for reading).

use clap::ValueEnum;
use serde_json::{Map, Value, json};

/// The kinds of document.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Kind {
    /// A scenario (`slosh simulate`, `POST /v1/simulate`).
    Scenario,
    /// A compare document (`slosh compare`, `POST /v1/compare`).
    Compare,
    /// A danger-zone document (`slosh danger-zone`, `POST /v1/danger-zone`).
    DangerZone,
    /// A tank document (`slosh tank`, `POST /v1/tank`).
    Tank,
    /// A Monte Carlo campaign (`slosh monte-carlo`, `POST /v1/monte-carlo`).
    Campaign,
}

impl Kind {
    /// The OpenAPI component of the document.
    fn component(self) -> &'static str {
        match self {
            Kind::Scenario => "Scenario",
            Kind::Compare => "CompareDocument",
            Kind::DangerZone => "DangerZoneDocument",
            Kind::Tank => "TankDocument",
            Kind::Campaign => "CampaignDocument",
        }
    }

    /// A complete example of the document (what the tools run with no file).
    pub fn example(self) -> Value {
        let scenario: Value =
            serde_json::from_str(eom_core::bundled::LANDER_PITCHOVER).expect("bundled scenario");
        match self {
            Kind::Scenario => scenario,
            Kind::Compare => json!({
                "scenario": scenario,
                "variants": [
                    {"label": "full", "baseline": true},
                    {"label": "launch-vehicle", "model": {"variant": "launch-vehicle"}},
                    {"label": "no coriolis anywhere", "model": {"terms": {"coriolis": false, "coriolis_reaction": false}}},
                    {"label": "integrated", "formulation": "integrated"}
                ],
                "output": {"results": false}
            }),
            Kind::DangerZone => json!({
                "vehicle": {"mass": 15000, "inertia": 40000, "gimbal_distance": 2.0, "axial_acceleration": 1.625},
                "modes": [{"mass": 1503, "frequency": 1.722827, "station": 0.5, "damping_ratio": 0.0003, "damping_slope": 0.1}],
                "control": {"bandwidth": 1.0, "damping": 0.7},
                "sweep": {"points": 101}
            }),
            Kind::Tank => {
                serde_json::from_str(eom_core::bundled::TANK_SPHERE).expect("bundled tank")
            }
            Kind::Campaign => serde_json::from_str(eom_core::bundled::CAMPAIGN_CLOSED_LOOP)
                .expect("bundled campaign"),
        }
    }

    /// The document's JSON Schema (2020-12), every component it refers to under `$defs`.
    pub fn schema(self) -> Value {
        let openapi = crate::openapi::document();
        let components = openapi["components"]["schemas"].clone();
        let mut root = components[self.component()].clone();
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
        out.insert("title".into(), self.component().into());
        if let Value::Object(fields) = root {
            out.extend(fields);
        }
        out.insert("$defs".into(), defs);
        Value::Object(out)
    }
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
    let schema = kind.schema();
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
